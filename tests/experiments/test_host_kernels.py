"""A script's teams with the host's compiled DoA rows log exactly what the numpy search logs.

``resilient run`` lends a script's teams compiled DoA rows
(:func:`resilient.simulation.kernels.lend_to_teams`): by default, with numba
installed, the rows built ahead of time (:mod:`resilient.simulation.doa_ahead`;
the session's experiment runs use them), or numba's just-in-time rows where
those cannot be built and ``RESILIENT_KERNEL=numba`` asks. A log is a function
of the script and its seed alone: the five experiments and the golden team
runs give the same bytes whichever rows ran.
"""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import pytest
from _experiment_helpers import EXPERIMENTS_DIR, SCENARIOS, TEST_DURATION_S

from resilient.method import host_kernels, scenarios, team_step
from resilient.method.constants import TIME_STEP
from resilient.report import log_reader
from resilient.run import dry_run as runner
from resilient.simulation import kernels
from resilient.simulation.plant import run_model_loop

needs_numba = pytest.mark.skipif(not kernels.numba_available(), reason="numba (the fast extra) not installed")
#: Experiments also run with numba's just-in-time rows (the built rows run in all five; the
#: golden team runs below check the just-in-time rows on three more cases).
JIT_SCENARIOS = ("deception",)


def _run(name: str, out: Path, env: tuple[tuple[str, str], ...]) -> dict:
    opts = runner.RunOptions(echo=False, figures=False, timeout_s=300.0,
                             env=(("RESILIENT_DURATION_S", repr(TEST_DURATION_S)), *env))
    return runner.summarize(runner.run_script(EXPERIMENTS_DIR / f"{name}.py", out, opts))


def _same_log(a: dict, b: dict) -> list[str]:
    return log_reader.differing_entries(log_reader.load_log(Path(a["out_dir"]) / a["log"]),
                                        log_reader.load_log(Path(b["out_dir"]) / b["log"]))


@needs_numba
def test_the_five_experiments_log_the_same_bytes_whichever_rows_ran(experiment_runs: dict, tmp_path: Path) -> None:
    # The session's runs (auto): the built rows, or numpy in a run that found another one building them.
    used = {experiment_runs[name]["doa_kernel"] for name in SCENARIOS}
    assert "numba-aot" in used and used <= {"numba-aot", "numpy"}
    blocked = tmp_path / "a-file"
    blocked.write_text("")
    jobs = [(name, "numpy", (("RESILIENT_KERNEL", "numpy"),)) for name in SCENARIOS]
    # No folder to build in: "numba" falls back to the just-in-time rows.
    jobs += [(name, "numba", (("RESILIENT_KERNEL", "numba"), ("RESILIENT_CACHE_DIR", str(blocked / "c"))))
             for name in JIT_SCENARIOS]
    # These runs restore the start-up drive (the five share one; the session's runs computed theirs), so the
    # comparison also holds the start-up cache to the computed drive's logs.
    startup = (("RPS_STARTUP_CACHE", "1"), ("RPS_CACHE_DIR", str(tmp_path / "startup")))
    with ThreadPoolExecutor(max_workers=2) as pool:
        runs = list(pool.map(lambda job: _run(job[0], tmp_path / f"{job[0]}-{job[1]}", job[2] + startup), jobs))
    for (name, kernel, _), summary in zip(jobs, runs, strict=True):
        assert summary["doa_kernel"] == kernel, name
        assert _same_log(experiment_runs[name], summary) == [], (name, kernel)
    restored = [s["startup"]["source"] for s in runs].count("restored")
    assert restored >= len(runs) - 2  # the two threads' first runs compute it


def test_a_dry_run_lends_what_is_asked(monkeypatch: pytest.MonkeyPatch) -> None:
    try:
        monkeypatch.setenv("RESILIENT_KERNEL", "numpy")
        assert kernels.lend_to_teams() == "numpy" and host_kernels.doa_rows() is None
        monkeypatch.setattr(kernels, "numba_available", lambda: False)
        monkeypatch.delenv("RESILIENT_KERNEL", raising=False)
        assert kernels.lend_to_teams() == "numpy" and host_kernels.doa_rows() is None  # auto, no numba
        with pytest.raises(ValueError, match="RESILIENT_KERNEL"):
            monkeypatch.setenv("RESILIENT_KERNEL", "numba")
            kernels.lend_to_teams()
    finally:
        host_kernels.install_doa_rows(None)


def _golden_run(defence: str, kind: str, seed: int) -> dict:
    # The cases of tests/method/test_team_golden.py.
    n = 8
    x0 = scenarios.random_initial_positions(n, np.random.default_rng(seed), connected=False)
    plan = scenarios.random_schedule(n, 0.5, kind, np.random.default_rng(seed)).compile(n, TIME_STEP)
    return run_model_loop(team_step.TeamConfig(defence=defence), x0, plan, np.random.default_rng(10_000 + seed), 150)


@needs_numba
@pytest.mark.parametrize("form", ["jit", "ahead"])
@pytest.mark.parametrize(("defence", "kind", "seed"), [("switching", "hybrid", 3), ("wmsr", "deception", 4),
                                                       ("switching", "dos", 5)])
def test_golden_team_runs_are_the_same_bytes_with_lent_rows(
    defence: str, kind: str, seed: int, form: str, request: pytest.FixtureRequest
) -> None:
    plain = _golden_run(defence, kind, seed)
    assert host_kernels.doa_rows() is None
    if form == "jit":
        rows = kernels.doa_rows("numba")
    else:
        request.getfixturevalue("ahead_folder")
        rows = kernels.ahead_rows()
        assert rows is not None
    calls = []

    def counted(*args, **kwargs):
        calls.append(1)
        return rows(*args, **kwargs)

    try:
        host_kernels.install_doa_rows(counted)
        compiled = _golden_run(defence, kind, seed)
    finally:
        host_kernels.install_doa_rows(None)
    assert len(calls) > 100  # the team searched its rows compiled (not every step has rows to search)
    assert plain.keys() == compiled.keys()
    assert [k for k in plain if np.asarray(plain[k]).tobytes() != np.asarray(compiled[k]).tobytes()] == []


def test_only_a_callable_is_lent() -> None:
    with pytest.raises(TypeError, match="rows"):
        host_kernels.install_doa_rows("numba")  # type: ignore[arg-type]
    assert host_kernels.doa_rows() is None


def test_a_bad_kernel_name_stops_the_run_with_its_variable_named(tmp_path: Path) -> None:
    opts = runner.RunOptions(echo=False, figures=False, timeout_s=120.0, env=(("RESILIENT_KERNEL", "cuda"),))
    result = runner.run_script(EXPERIMENTS_DIR / "no_attack.py", tmp_path / "out", opts)
    assert result.returncode == 2
    assert "RESILIENT_KERNEL" in (tmp_path / "out" / "stdout.txt").read_text()
