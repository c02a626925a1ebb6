"""The sweep with the real batched team simulation, end to end on tiny grids.

Same runs.csv from local processes, a Dask LocalCluster and any batch size;
the command killed with SIGKILL and resumed (``--resume --out DIR`` alone)
gives the files of an uninterrupted run; a replay reproduces its row; the Wilson interval against
published values.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from resilient.method.metrics import wilson_interval
from resilient.sweep import batch, driver, grid, plot, replay, table

TINY = grid.SweepConfig(
    sizes=(5,), fractions=(0.5,), attacks=("deception", "dos"), defences=("none", "switching"),
    runs=3, seed=11, max_duration_s=4.0, attack_start_s=(0.5, 1.5),
)
ARGS = ["--sizes", "5", "--fractions", "0.5", "--attacks", "deception,dos", "--defences", "none,switching",
        "--runs", "3", "--seed", "11", "--max-duration", "4", "--attack-start", "0.5,1.5", "--no-progress"]


def _files(out: Path) -> dict[str, bytes]:
    return {name: (out / name).read_bytes() for name in ("runs.csv", "summary.csv", "config.json")}


@pytest.fixture(scope="module")
def reference(tmp_path_factory) -> tuple[Path, dict[str, bytes]]:
    out = tmp_path_factory.mktemp("real") / "ref"
    driver.run_sweep(TINY, out, workers=1, batch_size=3, progress=False, figures=False)
    return out, _files(out)


def test_rows_are_plausible(reference):
    out, _ = reference
    rows = table.read_runs(out)
    assert len(rows) == TINY.total_runs
    for r in rows:
        assert r["n_attacked"] == "2" or r["n_attacked"] == "3"  # round(0.5 * 5) robots compromised
        assert 0.0 < float(r["duration_s"]) <= 4.0 + 0.033
        assert len(r["detection_delays_s"].split()) == int(r["n_attacked"])
        assert r["consensus"] in ("0", "1") and r["criterion"] == "pairwise"
    # Common random numbers: both defences of a scenario start from the same draw (same seed).
    seeds = {}
    for r in rows:
        seeds.setdefault((r["attack"], r["run"]), set()).add(r["seed"])
    assert all(len(s) == 1 for s in seeds.values())


def test_processes_dask_and_batch_sizes_give_the_same_rows(tmp_path, reference):
    _, ref = reference
    driver.run_sweep(TINY, tmp_path / "p", workers=2, batch_size=1, progress=False, figures=False)
    assert _files(tmp_path / "p") == ref
    pytest.importorskip("dask.distributed")
    driver.run_sweep(TINY, tmp_path / "d", workers=2, dask="local", batch_size=2, progress=False, figures=False)
    assert _files(tmp_path / "d") == ref


def test_barrier_rows_do_not_depend_on_the_batch(tmp_path):
    # rps's QP warm-starts from its previous call: each run needs its own certificate, or a
    # run's numbers depend on the runs that share its batch (found at 1e9333c).
    cfg = grid.SweepConfig(
        sizes=(8,), fractions=(0.25,), attacks=("dos",), defences=("none",), runs=4, seed=0,
        max_duration_s=12.0, attack_start_s=(0.3, 0.6), barrier=True,
    )
    driver.run_sweep(cfg, tmp_path / "b4", workers=1, batch_size=4, progress=False, figures=False)
    driver.run_sweep(cfg, tmp_path / "b1", workers=1, batch_size=1, progress=False, figures=False)
    assert (tmp_path / "b4" / "runs.csv").read_bytes() == (tmp_path / "b1" / "runs.csv").read_bytes()


def test_cli_killed_then_resumed_gives_the_uninterrupted_files(tmp_path, reference):
    _, ref = reference
    out = tmp_path / "killed"
    cmd = [sys.executable, "-m", "resilient.cli.main", "sweep", *ARGS, "--out", str(out), "--workers", "1",
           "--batch-size", "1"]
    proc = subprocess.Popen(cmd, start_new_session=True, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    runs = out / "runs.csv"
    deadline = time.monotonic() + 120
    try:
        while time.monotonic() < deadline and proc.poll() is None:
            if runs.exists() and runs.read_bytes().count(b"\n") >= 1 + 3:
                break
            time.sleep(0.01)
        os.kill(proc.pid, signal.SIGKILL)
    finally:
        proc.wait(timeout=30)
    assert proc.returncode == -signal.SIGKILL, proc.stderr.read().decode()
    kept = len(table.read_runs(out))
    assert 3 <= kept < TINY.total_runs
    # Resumed with no option of the grid: they come from DIR/config.json.
    resume = [sys.executable, "-m", "resilient.cli.main", "sweep", "--resume", "--out", str(out), "--workers", "1"]
    done = subprocess.run(resume, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    assert f"{TINY.total_runs - kept} now, {kept} resumed" in done.stdout
    assert _files(out) == ref
    assert (out / "figures" / "consensus_rate_f0.5.png").stat().st_size > 1000


def test_cli_resume_with_other_options_names_the_key(tmp_path, reference):
    out, _ = reference
    cmd = [sys.executable, "-m", "resilient.cli.main", "sweep", *ARGS, "--out", str(out), "--resume"]
    cmd[cmd.index("--runs") + 1] = "4"
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    assert done.returncode == 2
    assert "sweep.runs" in done.stderr and "saved 3, given 4" in done.stderr


def test_replay_reproduces_the_row_and_draws_the_run(tmp_path, reference):
    out, _ = reference
    key = grid.run_key(grid.Cell(5, 0.5, "deception", "switching"), 1)
    result = replay.replay(out, key, out=tmp_path / "replay")
    assert result.matches, result.mismatch
    assert result.rerun == result.row
    # The per-script path (Team + filterpy) follows the batched run.
    assert result.script_deviation_m < 1e-9
    names = {p.name for p in result.files}
    assert f"{key}.npz" in names and any(n.endswith("trajectories.png") for n in names)
    from resilient.report.log_reader import load_log

    log = load_log(result.log)
    assert log.n_robots == 5 and log.meta["defence"] == "switching"
    assert log.attacked.size == int(result.row["n_attacked"])
    with pytest.raises(ValueError, match="key"):
        replay.replay(out, "n9_f0.5_dos_none_r0")


@pytest.mark.parametrize(
    "k, n, low, high",
    [
        # Newcombe (1998), Stat. Med. 17:857, Table I, method 3 (Wilson score, no continuity correction).
        (81, 263, 0.2553, 0.3662),
        (15, 148, 0.0624, 0.1605),
        (0, 20, 0.0, 0.1611),
        (1, 29, 0.0061, 0.1718),
    ],
)
def test_wilson_interval_against_published_values(k, n, low, high):
    lo, hi = wilson_interval(k, n, confidence=0.95)
    assert lo == pytest.approx(low, abs=6e-5) and hi == pytest.approx(high, abs=6e-5)


def test_wilson_interval_properties():
    k = np.arange(0, 51)
    lo, hi = wilson_interval(k, np.full_like(k, 50))
    assert np.all(lo <= k / 50) and np.all(k / 50 <= hi) and np.all((0 <= lo) & (hi <= 1))
    np.testing.assert_allclose(lo, 1 - hi[::-1], atol=1e-12)  # symmetric in k <-> n - k


def test_readme_table_script_reads_the_summary(reference):
    """``scripts/sweep_table.py``: one markdown row per cell, the defences side by side, ours in bold."""
    import importlib.util

    out, _ = reference
    path = Path(__file__).resolve().parents[2] / "scripts" / "sweep_table.py"
    spec = importlib.util.spec_from_file_location("sweep_table", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    summary = module.read_summary(out)
    lines = module.markdown_table(summary).splitlines()
    assert len(lines) == 2 + 2  # header, rule, one row per (N, fraction, attack)
    for attack, line in zip(("deception", "dos"), lines[2:], strict=False):
        cells = [c.strip() for c in line.strip("|").split("|")]
        assert cells[:3] == ["5", "50 %", attack] and len(cells) == 9
        ours = summary[(5, 0.5, attack, "switching")]
        rate, low, high = (float(ours[k]) for k in ("consensus_rate", "ci_low", "ci_high"))
        assert cells[5] == f"**{rate:.2f} [{low:.2f}, {high:.2f}]**"
        assert cells[4] == "-"  # W-MSR was not in this sweep
    with pytest.raises(FileNotFoundError, match="directory"):
        module.read_summary(out / "missing")


def test_claim_uncertainty_removes_the_dense_dos_false_alarms():
    """The DoA check's uncertainty model on real sweep runs (N = 20, 25 % DoS, 16 runs, same seeds).

    Collapsed single integrators put honest robots centimetres from each other and from DoS'd
    ones, the source of the grid's false alarms at N >= 20 (docs/detection.md, "Limits"). The
    legacy check counted a robot's own claim error once per neighbour; ``doa_model="isolation"``
    (the default) counts it once, as the honest hypothesis' prior, and weighs each claim by its
    filter's variance. Measured: false alarms 84 (legacy), 19 (legacy, ``doa_min_separation_m =
    0.1``), 0 (isolation); consensus and every detection unchanged.
    """
    import dataclasses

    from resilient.method import team_step

    base = team_step.TeamConfig()
    cfg = grid.SweepConfig(sizes=(20,), fractions=(0.25,), attacks=("dos",), defences=("switching",), runs=16, seed=3)
    results = {}
    for name, kw in (("legacy", {"doa_model": "legacy"}), ("sep", {"doa_model": "legacy", "doa_min_separation_m": 0.1}),
                     ("isolation", {})):
        tc = dataclasses.replace(base, detection=dataclasses.replace(base.detection, **kw))
        results[name] = batch.simulate_batch(grid.plan_tasks(cfg, tc)[0])
    legacy, separated, default = results["legacy"], results["sep"], results["isolation"]
    assert separated.false_alarms.sum() * 3 <= legacy.false_alarms.sum()
    assert default.false_alarms.sum() * 10 <= legacy.false_alarms.sum()
    np.testing.assert_array_equal(default.consensus, legacy.consensus)
    np.testing.assert_array_equal(default.n_detected, legacy.n_detected)
    assert default.n_detected.sum() == default.n_attacked.sum()  # every DoS'd robot flagged
    assert default.wrong_type.sum() <= legacy.wrong_type.sum()


def test_barrier_replay_matches_its_row_and_draws_the_radius_of_its_n(tmp_path, monkeypatch):
    cfg = grid.SweepConfig(
        sizes=(12,), fractions=(0.25,), attacks=("deception",), defences=("switching",), runs=1, seed=0,
        max_duration_s=4.0, attack_start_s=(0.3, 0.6), barrier=True,
    )
    driver.run_sweep(cfg, tmp_path / "b", workers=1, progress=False, figures=False)
    drawn = []
    real_save = plot._save

    def keep(fig, stem):
        drawn.append(fig)
        return real_save(fig, stem)

    monkeypatch.setattr(plot, "_save", keep)
    key = grid.run_key(grid.Cell(12, 0.25, "deception", "switching"), 0)
    result = replay.replay(tmp_path / "b", key, out=tmp_path / "replay")
    assert result.matches, result.mismatch
    (fig,) = drawn
    radius = {tuple(line.get_ydata()) for line in fig.axes[1].lines if len(set(line.get_ydata())) == 1}
    assert radius == {(0.52, 0.52)}  # the reachable radius at N = 12 (resilient.method.consensus_radius)
