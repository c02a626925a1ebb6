"""A script's teams with the host's compiled DoA rows log exactly what the numpy search logs.

``resilient run`` lends a script's teams numba's DoA rows with
``RESILIENT_KERNEL=numba`` (:func:`resilient.simulation.kernels.lend_to_teams`;
``auto`` keeps numpy in a dry run, where numba's load costs what it saves). A log is a
function of the script and its seed alone: the five experiments and the
golden team runs give the same bytes either way.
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


@needs_numba
def test_the_five_experiments_log_the_same_bytes_with_numba_lent(experiment_runs: dict, tmp_path: Path) -> None:
    # The session's runs searched on numpy (auto: a dry run does not lend numba); these lend it.
    assert {experiment_runs[name]["doa_kernel"] for name in SCENARIOS} == {"numpy"}

    def numba_run(name: str) -> dict:
        opts = runner.RunOptions(echo=False, figures=False, timeout_s=300.0,
                                 env=(("RESILIENT_DURATION_S", repr(TEST_DURATION_S)), ("RESILIENT_KERNEL", "numba")))
        return runner.summarize(runner.run_script(EXPERIMENTS_DIR / f"{name}.py", tmp_path / name, opts))

    with ThreadPoolExecutor(max_workers=2) as pool:
        lent = dict(zip(SCENARIOS, pool.map(numba_run, SCENARIOS), strict=True))
    for name in SCENARIOS:
        assert lent[name]["doa_kernel"] == "numba"
        numpy_log = log_reader.load_log(Path(experiment_runs[name]["out_dir"]) / experiment_runs[name]["log"])
        compiled = log_reader.load_log(Path(lent[name]["out_dir"]) / lent[name]["log"])
        assert log_reader.differing_entries(numpy_log, compiled) == [], name


def test_a_dry_run_lends_numba_only_when_asked(monkeypatch: pytest.MonkeyPatch) -> None:
    try:
        monkeypatch.delenv("RESILIENT_KERNEL", raising=False)
        assert kernels.lend_to_teams() == "numpy" and host_kernels.doa_rows() is None
        monkeypatch.setenv("RESILIENT_KERNEL", "auto")
        assert kernels.lend_to_teams() == "numpy" and host_kernels.doa_rows() is None
        monkeypatch.setenv("RESILIENT_KERNEL", "numpy")
        assert kernels.lend_to_teams() == "numpy" and host_kernels.doa_rows() is None
        if kernels.numba_available():
            monkeypatch.setenv("RESILIENT_KERNEL", "numba")
            assert kernels.lend_to_teams() == "numba" and host_kernels.doa_rows() is not None
    finally:
        host_kernels.install_doa_rows(None)


def _golden_run(defence: str, kind: str, seed: int) -> dict:
    # The cases of tests/method/test_team_golden.py.
    n = 8
    x0 = scenarios.random_initial_positions(n, np.random.default_rng(seed), connected=False)
    plan = scenarios.random_schedule(n, 0.5, kind, np.random.default_rng(seed)).compile(n, TIME_STEP)
    return run_model_loop(team_step.TeamConfig(defence=defence), x0, plan, np.random.default_rng(10_000 + seed), 150)


@needs_numba
@pytest.mark.parametrize(("defence", "kind", "seed"), [("switching", "hybrid", 3), ("wmsr", "deception", 4),
                                                       ("switching", "dos", 5)])
def test_golden_team_runs_are_the_same_bytes_with_lent_rows(defence: str, kind: str, seed: int) -> None:
    plain = _golden_run(defence, kind, seed)
    assert host_kernels.doa_rows() is None
    rows = kernels.doa_rows("numba")
    calls = []

    def counted(*args, **kwargs):
        calls.append(1)
        return rows(*args, **kwargs)

    try:
        assert kernels.lend_to_teams("numba") == "numba" and host_kernels.doa_rows() is rows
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
