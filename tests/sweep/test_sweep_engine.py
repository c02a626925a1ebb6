"""The sweep engine's promises, checked with a fast deterministic runner (tests/sweep/_sweep_toy.py).

Same rows whatever the batch size or worker count (the Dask engine is
checked with the real simulation in test_sweep_real.py); resume after a
kill gives the files of an uninterrupted sweep; crash-safe appends; refusal
of a different configuration, of a busy or already-used directory.
"""

from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from _sweep_toy import ToyTeam, toy_runner

from resilient.sweep import driver, grid, io, table
from resilient.sweep.io import DirectoryLock, read_table

HERE = Path(__file__).resolve().parent

SMALL = grid.SweepConfig(
    sizes=(4, 6), fractions=(0.25, 0.5), attacks=("deception", "hybrid"), defences=("none", "switching"), runs=7, seed=3
)


def _run(out: Path, config: grid.SweepConfig = SMALL, **kw) -> driver.SweepResult:
    kw.setdefault("workers", 1)
    kw.setdefault("figures", False)
    return driver.run_sweep(config, out, team=ToyTeam(), runner=toy_runner, progress=False, **kw)


def _files(out: Path) -> dict[str, bytes]:
    return {name: (out / name).read_bytes() for name in ("runs.csv", "summary.csv", "config.json")}


@pytest.fixture(scope="module")
def reference(tmp_path_factory) -> dict[str, bytes]:
    out = tmp_path_factory.mktemp("reference")
    result = _run(out, batch_size=3)
    assert result.new_runs == SMALL.total_runs == 2 * 2 * 2 * 2 * 7
    return _files(out)


# --------------------------------------------------------------------------- keys and seeds


def test_keys_round_trip_and_seeds_are_per_scenario():
    cell = grid.Cell(12, 0.25, "hybrid", "wmsr")
    key = grid.run_key(cell, 17)
    assert key == "n12_f0.25_hybrid_wmsr_r17"
    assert grid.parse_key(key) == (cell, 17)
    seeds = {grid.run_seed(0, 12, 0.25, "hybrid", r) for r in range(200)}
    assert len(seeds) == 200  # distinct runs, distinct seeds
    # Common random numbers: the seed does not depend on the defence, and
    # depends on every other part of the key and on the root seed.
    s = grid.run_seed(0, 12, 0.25, "hybrid", 3)
    assert s not in {
        grid.run_seed(1, 12, 0.25, "hybrid", 3),
        grid.run_seed(0, 16, 0.25, "hybrid", 3),
        grid.run_seed(0, 12, 0.5, "hybrid", 3),
        grid.run_seed(0, 12, 0.25, "dos", 3),
    }
    assert 0 <= s < 2**128
    with pytest.raises(ValueError, match="key"):
        grid.parse_key("n12-f0.25-hybrid")


def test_run_generators_replay_from_the_seed_alone():
    seed = grid.run_seed(5, 8, 0.5, "dos", 2)
    a, b = grid.run_generators(seed), grid.run_generators(seed)
    for name in ("init", "schedule", "simulation"):
        assert np.array_equal(a[name].random(5), b[name].random(5))
    # The named children are independent streams, not copies of one another.
    c = grid.run_generators(seed)
    draws = [c[name].random(3) for name in ("init", "schedule", "simulation")]
    assert not np.allclose(draws[0], draws[1]) and not np.allclose(draws[1], draws[2])


# --------------------------------------------------------------------------- configuration


@pytest.mark.parametrize(
    "kwargs, name",
    [
        (dict(fractions=(0.25, 1.5)), "fractions[1]"),
        (dict(defences=("none", "magic")), "defences[1]"),
        (dict(attacks=("jamming",)), "attacks[0]"),
        (dict(sizes=(1, 8)), "sizes[0]"),
        (dict(runs=0), "runs"),
        (dict(seed=-1), "seed"),
        (dict(max_duration_s=0.0), "max_duration_s"),
        (dict(sizes=()), "sizes"),
        (dict(sizes=(8, 8)), "sizes"),
    ],
)
def test_bad_config_is_refused_naming_the_field(kwargs, name):
    with pytest.raises(ValueError) as info:
        grid.SweepConfig(**kwargs)
    assert str(info.value).startswith(name)


def test_config_types_are_checked():
    with pytest.raises(TypeError, match="runs"):
        grid.SweepConfig(runs=10.0)
    with pytest.raises(TypeError, match="sizes"):
        grid.SweepConfig(sizes="8,12")
    with pytest.raises(TypeError, match="barrier"):
        grid.SweepConfig(barrier="yes")


def test_max_steps_and_total_runs():
    cfg = grid.SweepConfig(max_duration_s=33.0)
    assert cfg.max_steps(0.033) == 1000 and cfg.max_steps(0.1) == 330
    assert cfg.total_runs == 5 * 3 * 3 * 3 * 1000
    assert cfg.criterion == "pairwise" and grid.SweepConfig(barrier=True).criterion == "centroid"


def test_plan_tasks_cover_every_run_once_and_respect_done():
    tasks = grid.plan_tasks(SMALL, ToyTeam(), batch_size=3)
    keys = [grid.run_key(t.cell, r) for t in tasks for r in t.runs]
    assert len(keys) == len(set(keys)) == SMALL.total_runs
    assert all(len(t.runs) <= 3 for t in tasks)
    assert [t.cell.n for t in tasks] == sorted((t.cell.n for t in tasks), reverse=True)
    done = set(keys[:10])
    rest = grid.plan_tasks(SMALL, ToyTeam(), done=done, batch_size=3)
    assert {grid.run_key(t.cell, r) for t in rest for r in t.runs} == set(keys) - done


def test_default_batch_size_bounds_memory():
    assert grid.default_batch_size(8, 1000) == 1000
    assert grid.default_batch_size(8, 10) == 10
    assert grid.default_batch_size(24, 1000) * 24 * 24 <= 400_000
    assert grid.default_batch_size(200, 1000) >= 1


# --------------------------------------------------------------------------- identical results


def test_rows_do_not_depend_on_batch_size(tmp_path, reference):
    for b in (1, 1000):
        out = tmp_path / f"b{b}"
        _run(out, batch_size=b)
        assert _files(out) == reference


def test_rows_do_not_depend_on_worker_count(tmp_path, reference):
    out = tmp_path / "w2"
    _run(out, workers=2, batch_size=5)
    assert _files(out) == reference


def test_runs_csv_has_the_documented_columns_and_one_row_per_run(tmp_path, reference):
    text = reference["runs.csv"].decode()
    lines = text.splitlines()
    assert lines[0].split(",") == list(grid.RUN_COLUMNS)
    assert len(lines) == 1 + SMALL.total_runs
    summary = reference["summary.csv"].decode().splitlines()
    assert summary[0].split(",") == list(grid.SUMMARY_COLUMNS)
    assert len(summary) == 1 + len(grid.cells(SMALL))


def test_summary_matches_the_rows(tmp_path, reference):
    out = tmp_path / "s"
    out.mkdir()
    (out / "runs.csv").write_bytes(reference["runs.csv"])
    (out / "summary.csv").write_bytes(reference["summary.csv"])
    rows = table.read_runs(out)
    summary = read_table(out / "summary.csv", grid.SUMMARY_COLUMNS)
    from resilient.method.metrics import wilson_interval

    for srow in summary:
        group = [
            r for r in rows
            if int(r["n"]) == int(srow["n"]) and r["fraction"] == srow["fraction"]
            and r["attack"] == srow["attack"] and r["defence"] == srow["defence"]
        ]
        k = sum(int(r["consensus"]) for r in group)
        assert int(srow["runs"]) == len(group) == SMALL.runs
        assert float(srow["consensus_rate"]) == pytest.approx(k / len(group))
        lo, hi = wilson_interval(k, len(group))
        assert float(srow["ci_low"]) == pytest.approx(lo) and float(srow["ci_high"]) == pytest.approx(hi)
        assert float(srow["ci_low"]) <= float(srow["consensus_rate"]) <= float(srow["ci_high"])
        delays = [float(d) for r in group for d in r["detection_delays_s"].split()]
        finite = sorted(d for d in delays if math.isfinite(d))
        if finite:
            assert float(srow["detection_delay_median_s"]) == pytest.approx(float(np.median(finite)))
        alarms = sum(float(r["false_alarms"]) for r in group)
        exposure = sum(float(r["observed_robot_min"]) for r in group)
        assert float(srow["false_alarms_per_robot_min"]) == pytest.approx(alarms / exposure)


# --------------------------------------------------------------------------- resume and crash safety


def test_resume_after_sigkill_gives_the_files_of_an_uninterrupted_sweep(tmp_path, reference):
    out = tmp_path / "killed"
    script = (
        f"import sys; sys.path.insert(0, {str(HERE)!r})\n"
        "from resilient.sweep import driver, grid\n"
        "from _sweep_toy import ToyTeam, toy_runner\n"
        "cfg = grid.SweepConfig(sizes=(4, 6), fractions=(0.25, 0.5), attacks=('deception', 'hybrid'),"
        " defences=('none', 'switching'), runs=7, seed=3)\n"
        f"driver.run_sweep(cfg, {str(out)!r}, team=ToyTeam(), runner=toy_runner, workers=1, batch_size=2,"
        " progress=False, figures=False)\n"
    )
    env = dict(os.environ, TOY_SLEEP_S="0.05")
    proc = subprocess.Popen([sys.executable, "-c", script], env=env, start_new_session=True)
    runs = out / "runs.csv"
    deadline = time.monotonic() + 60
    try:
        while time.monotonic() < deadline:
            if runs.exists() and runs.read_bytes().count(b"\n") > 1 + 10:
                break
            time.sleep(0.01)
        os.kill(proc.pid, signal.SIGKILL)
    finally:
        proc.wait(timeout=30)
    assert proc.returncode == -signal.SIGKILL
    kept = read_table(runs, grid.RUN_COLUMNS)
    assert 10 <= len(kept) < SMALL.total_runs  # killed mid-sweep, finished runs on disk
    assert not (out / "summary.csv").exists()
    result = _run(out, resume=True, batch_size=5)
    assert result.skipped_runs == len(kept)
    assert result.new_runs == SMALL.total_runs - len(kept)
    assert _files(out) == reference


def test_partial_last_line_is_dropped_on_resume(tmp_path, reference):
    out = tmp_path / "partial"
    _run(out)
    # Simulate a kill in the middle of an append: keep 20 rows and half of the 21st.
    lines = reference["runs.csv"].split(b"\n")
    (out / "runs.csv").write_bytes(b"\n".join(lines[:21]) + b"\n" + lines[21][: len(lines[21]) // 2])
    (out / "summary.csv").unlink()
    assert len(table.read_runs(out)) == 20  # readers ignore the cut line
    with pytest.warns(RuntimeWarning, match="dropped an unfinished line"):
        result = _run(out, resume=True)
    assert result.skipped_runs == 20
    assert _files(out) == reference


def test_resume_of_a_complete_sweep_does_nothing_new(tmp_path, reference):
    out = tmp_path / "again"
    _run(out)
    result = _run(out, resume=True)
    assert result.new_runs == 0 and result.skipped_runs == SMALL.total_runs
    assert _files(out) == reference


def test_resume_with_another_config_is_refused_naming_the_key(tmp_path):
    out = tmp_path / "cfg"
    _run(out)
    other = grid.SweepConfig(**{**SMALL.__dict__, "runs": 8})
    with pytest.raises(grid.ConfigMismatchError, match=r"sweep\.runs") as info:
        _run(out, other, resume=True)
    assert "saved 7" in str(info.value) and "given 8" in str(info.value)
    with pytest.raises(grid.ConfigMismatchError, match=r"team\.skill"):
        driver.run_sweep(SMALL, out, team=ToyTeam(skill=0.9), runner=toy_runner, resume=True,
                        workers=1, progress=False, figures=False)


def test_existing_sweep_without_resume_is_refused(tmp_path):
    out = tmp_path / "used"
    _run(out)
    before = _files(out)
    with pytest.raises(FileExistsError, match="--resume"):
        _run(out)
    assert _files(out) == before


def test_a_busy_directory_is_refused(tmp_path):
    out = tmp_path / "busy"
    with DirectoryLock(out):
        with pytest.raises(io.SweepLockedError, match="another running sweep"):
            _run(out)
    _run(out)  # the lock is gone with its holder


def test_config_json_round_trips(tmp_path):
    out = tmp_path / "cfgjson"
    _run(out)
    loaded, team = driver.load_config(out)
    assert loaded == SMALL
    assert team["skill"] == 0.5 and team["__type__"] == "ToyTeam"
    doc = json.loads((out / "config.json").read_text())
    assert doc["format"] == "resilient.sweep/1"


def test_runner_rows_are_checked(tmp_path):
    def short(task):
        return toy_runner(task)[:-1]

    with pytest.raises(RuntimeError, match="runner"):
        driver.run_sweep(SMALL, tmp_path / "short", team=ToyTeam(), runner=short, workers=1,
                        progress=False, figures=False, batch_size=2)


def test_figures_are_written(tmp_path):
    pytest.importorskip("matplotlib")
    out = tmp_path / "fig"
    result = _run(out, figures=True)
    names = sorted(p.name for p in result.figures)
    assert "consensus_rate.png" in names and "consensus_rate.pdf" in names
    assert "consensus_rate_f0.25.png" in names and "consensus_rate_f0.5.pdf" in names
    assert all(p.stat().st_size > 1000 for p in result.figures)
