"""The five experiment scripts dry-run on our rps with the outcomes of the paper."""

from __future__ import annotations

import ast
from pathlib import Path

import numpy as np
import pytest
from _experiment_helpers import EXPERIMENTS_DIR, SCENARIOS, TEST_DURATION_S

from resilient.check.static import static_findings
from resilient.method import constants, scenarios
from resilient.report import log_reader


@pytest.mark.parametrize("name", SCENARIOS)
def test_dry_run_is_valid_for_the_testbed(experiment_runs: dict, name: str) -> None:
    s = experiment_runs[name]
    assert s["returncode"] == 0, s.get("exception")
    assert s["verdict"] == "ok", s["errors"]
    assert s["n_robots"] == 8 and s["debug_called"]
    assert s["sim_time_s"] == pytest.approx(TEST_DURATION_S, abs=0.05)
    assert s["step_compute_s"]["max"] < 0.25  # far from the testbed's 0.5 s stop limit
    assert s["log"] == f"{name}_log.npz" and s["consensus_criterion"] == "centroid"


@pytest.mark.parametrize("name", ["deception", "dos", "hybrid"])
def test_defended_attacks_are_detected_with_their_type_and_consensus_is_reached(
    experiment_runs: dict, name: str
) -> None:
    s = experiment_runs[name]
    assert s["consensus"] is True and s["time_to_consensus_s"] is not None
    assert s["max_centroid_distance_final_m"] <= 0.4
    expected = {"deception": [0, 1, 3, 7], "dos": [0, 1, 3, 4], "hybrid": [0, 2, 5, 6]}[name]
    assert s["attacked"] == expected
    kinds = {"deception": ["deception"], "dos": ["dos"], "hybrid": ["deception", "dos"]}[name]
    for robot in map(str, expected):
        entries = s["detections"][robot]
        assert [e["type"] for e in entries] == kinds
        for e in entries:
            assert e["correct"] and e["detected_type"] == e["type"], (robot, e)
            assert 0.0 <= e["delay_s"] < 3.0


def test_no_attack_reaches_consensus_and_never_flags_dos(experiment_runs: dict) -> None:
    s = experiment_runs["no_attack"]
    assert s["consensus"] is True and s["attacked"] == [] and s["detections"] == {}
    log = log_reader.load_log(Path(s["out_dir"]) / "no_attack_log.npz")
    # No stale sample without an attack (no nominal loss configured): the DoS detector stays silent.
    assert not log["stale"].any() and not (log["flag"] == constants.KIND_DOS).any()
    assert s["false_alarms"] == int(
        np.count_nonzero((log["flag"][1:] != 0) & (log["flag"][:-1] == 0)) + np.count_nonzero(log["flag"][0])
    )


def test_undefended_deception_prevents_consensus(experiment_runs: dict) -> None:
    s = experiment_runs["undefended"]
    assert s["consensus"] is False
    assert s["defence"] == "none" and s["attacked"] == [1, 3, 4, 7]
    assert s["max_centroid_distance_final_m"] > 0.4


@pytest.mark.parametrize("name", SCENARIOS)
def test_log_holds_the_schedule_and_configuration(experiment_runs: dict, name: str) -> None:
    out = Path(experiment_runs[name]["out_dir"])
    log = log_reader.load_log(out / f"{name}_log.npz")
    assert log.n_robots == 8 and log.n_steps == round(TEST_DURATION_S / 0.033)
    assert log.meta["scenario"] == name and log.meta["defence"] == scenarios.experiment_defence(name)
    # The script's literal schedule is the paper's (resilient.method.scenarios holds the same table).
    expected = scenarios.experiment_schedule(name)
    windows = sorted((int(r), int(k), s, e) for r, k, s, e in log["attack_windows"])
    want = sorted(
        (
            t,
            constants.KIND_DECEPTION if type(a).__name__ == "Deception" else constants.KIND_DOS,
            a.start_s,
            np.inf if a.end_s is None else a.end_s,
        )
        for a in expected.attacks
        for t in a.targets
    )
    assert windows == want
    assert log.config["defence"] == scenarios.experiment_defence(name)
    for key in (
        "poses",
        "x_hat",
        "residual",
        "cusum",
        "bernoulli",
        "doa",
        "alarm_deception",
        "alarm_dos",
        "flag",
        "mode",
        "phi",
    ):
        assert log[key].shape[:2] == (log.n_steps, 8)


def _literal_initial_conditions(path: Path) -> np.ndarray:
    tree = ast.parse(path.read_text())
    for node in tree.body:
        if isinstance(node, ast.Assign) and getattr(node.targets[0], "id", "") == "INITIAL_CONDITIONS":
            return np.array(ast.literal_eval(node.value.args[0]))
    raise AssertionError(f"{path.name}: no INITIAL_CONDITIONS literal")


def test_initial_conditions_are_the_stated_seeded_draw() -> None:
    ic = _literal_initial_conditions(EXPERIMENTS_DIR / "_common.py")
    assert ic.shape == (3, 8)
    np.testing.assert_allclose(ic[:2].T, scenarios.experiment_initial_positions(seed=2021), atol=5e-4)
    xy = ic[:2].T
    d = np.linalg.norm(xy[:, None] - xy[None], axis=-1) + np.eye(8) * 9
    assert (d.min(axis=1) <= 0.8).all() and d.min() >= 0.3 - 1e-3
    assert (np.abs(xy[:, 0]) <= 1.6 - 0.3 + 1e-3).all() and (np.abs(xy[:, 1]) <= 1.0 - 0.3 + 1e-3).all()


@pytest.mark.parametrize("name", SCENARIOS)
def test_static_check_finds_only_the_need_to_bundle(name: str) -> None:
    errors = [f for f in static_findings(EXPERIMENTS_DIR / f"{name}.py") if f.severity == "error"]
    assert errors and all(f.code == "needs-bundle" for f in errors), [f.format() for f in errors]


def test_seed_parameter_changes_the_noise_not_the_setup(tmp_path: Path) -> None:
    from concurrent.futures import ThreadPoolExecutor

    from _experiment_helpers import dry_run

    with ThreadPoolExecutor(max_workers=2) as pool:
        fa = pool.submit(dry_run, "deception", tmp_path / "a", 2.0, 1)
        fb = pool.submit(dry_run, "deception", tmp_path / "b", 2.0, 2)
        a, b = fa.result(), fb.result()
    la = log_reader.load_log(Path(a["out_dir"]) / "deception_log.npz")
    lb = log_reader.load_log(Path(b["out_dir"]) / "deception_log.npz")
    assert la.meta["seed"] == 1 and lb.meta["seed"] == 2
    assert not np.array_equal(la["y"], lb["y"])  # different measurement noise
    np.testing.assert_array_equal(la["attack_windows"], lb["attack_windows"])
    assert la.meta["initial_conditions"] == lb.meta["initial_conditions"]


def test_a_run_stopped_early_still_leaves_its_log(tmp_path: Path) -> None:
    from resilient.run import dry_run as runner

    # The launcher stops the script after 1 s of simulated time, as the testbed stops overlong runs.
    opts = runner.RunOptions(echo=False, figures=False, timeout_s=300.0, max_sim_time_s=1.0)
    s = runner.summarize(runner.run_script(EXPERIMENTS_DIR / "dos.py", tmp_path, opts))
    assert s["step_limit_hit"] and s["returncode"] != 0
    log = log_reader.load_log(tmp_path / "dos_log.npz")
    assert log.meta["complete"] is False and 0 < log.n_steps <= s["steps"]
