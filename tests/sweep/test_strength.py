"""The attack-strength axis and the detection override of the sweep.

The default level leaves keys, seeds and rows as they were (the published
grid reproduces); another level enters the key and the seed, reaches the
attack schedule, is recorded in config.json and summary.csv; bad levels are
refused naming the argument; an old config.json without the field resumes.
"""

from __future__ import annotations

import argparse
import dataclasses
import hashlib
import json

import numpy as np
import pytest
from _sweep_toy import ToyTeam, toy_runner

from resilient import sweep
from resilient.cli import sweep as cli
from resilient.method.attacks.schedule import Deception, DoS
from resilient.sweep import batch, driver
from resilient.sweep import grid as sweep_grid
from resilient.sweep import strength as st
from resilient.sweep import table as sweep_table

SMALL = sweep_grid.SweepConfig(sizes=(4, 6), fractions=(0.5,), attacks=("deception", "dos"), runs=3, seed=5)
LEVELS = ("default", "mu0.8", "mu1", "mag0.8-1.2")


def _old_seed(root: int, n: int, fraction: float, attack: str, run: int) -> int:
    # The seed formula before the strength axis existed, spelled out.
    digest = hashlib.sha256(f"n{n}_f{fraction!r}_{attack}_r{run}".encode()).digest()
    words = [int.from_bytes(digest[i : i + 4], "little") for i in range(0, 16, 4)]
    state = np.random.SeedSequence(entropy=[root, *words]).generate_state(4, np.uint32)
    return sum(int(w) << (32 * i) for i, w in enumerate(state))


def _sweep(config, out, **kw):
    return driver.run_sweep(config, out, team=ToyTeam(), runner=toy_runner, workers=1, progress=False,
                           figures=False, **kw)


def test_default_level_keeps_keys_seeds_and_cells():
    default = sweep_grid.SweepConfig()
    assert default.strengths == ("default",)
    assert len(sweep_grid.cells(default)) == 5 * 3 * 3 * 3 and default.total_runs == 135_000
    cell = sweep_grid.Cell(8, 0.25, "dos", "switching")
    assert sweep_grid.run_key(cell, 17) == "n8_f0.25_dos_switching_r17"
    assert sweep_grid.scenario_key(8, 0.25, "dos", 17) == "n8_f0.25_dos_r17"
    for n, f, a, r in [(8, 0.25, "dos", 0), (24, 0.75, "hybrid", 999), (12, 0.5, "deception", 3)]:
        assert sweep_grid.run_seed(0, n, f, a, r) == _old_seed(0, n, f, a, r)
        assert sweep_grid.run_seed(0, n, f, a, r, "default") == _old_seed(0, n, f, a, r)
    task = sweep_grid.plan_tasks(SMALL, ToyTeam())[0]
    assert task.seeds[0] == _old_seed(5, task.cell.n, task.cell.fraction, task.cell.attack, task.runs[0])


def test_other_levels_enter_key_and_seed_and_pair_with_the_attacks_they_change():
    config = dataclasses.replace(SMALL, strengths=LEVELS)
    assert config.strengths == ("default", "mu0.8", "mu1.0", "mag0.8-1.2")  # canonical
    pairs = {(c.attack, c.strength) for c in sweep_grid.cells(config)}
    assert pairs == {("dos", "default"), ("dos", "mu0.8"), ("dos", "mu1.0"),
                     ("deception", "default"), ("deception", "mag0.8-1.2")}
    assert config.total_runs == 2 * 5 * 3 * 3
    cell = sweep_grid.Cell(8, 0.25, "dos", "none", "mu0.8")
    key = sweep_grid.run_key(cell, 4)
    assert key == "n8_f0.25_dos_mu0.8_none_r4" and sweep_grid.parse_key(key) == (cell, 4)
    assert sweep_grid.parse_key("n8_f0.25_deception_mag0.8-1.2_wmsr_r0")[0].strength == "mag0.8-1.2"
    assert sweep_grid.run_seed(0, 8, 0.25, "dos", 4, "mu0.8") != sweep_grid.run_seed(0, 8, 0.25, "dos", 4)
    with pytest.raises(ValueError, match="canonical"):
        sweep_grid.parse_key("n8_f0.25_dos_mu1_none_r4")


@pytest.mark.parametrize(
    "levels, words",
    [
        (("mu0",), "(0, 1]"),
        (("mu1.5",), "(0, 1]"),
        (("mag0.5-0.2",), "low <= high"),
        (("strong",), "expected 'default'"),
        (("mu0.8", "mu0.80"), "distinct"),
        (("magnan-1",), "strengths"),
        ((), "at least one"),
    ],
)
def test_bad_levels_are_refused_naming_the_argument(levels, words):
    with pytest.raises(ValueError, match="strengths") as info:
        sweep_grid.SweepConfig(strengths=levels)
    assert words in str(info.value)


def test_a_level_that_changes_no_attack_is_refused():
    with pytest.raises(ValueError, match="strengths: the level 'mu0.8' changes none"):
        sweep_grid.SweepConfig(attacks=("deception",), strengths=("mu0.8",))


def test_levels_reach_the_schedule():
    config = dataclasses.replace(SMALL, strengths=LEVELS)
    by_level = {}
    for task in sweep_grid.plan_tasks(config, ToyTeam()):
        _, schedule, _ = batch.run_scenario(task, task.seeds[0])
        by_level[(task.cell.attack, task.cell.strength)] = schedule.attacks
    assert all(isinstance(a, DoS) and a.mu == 0.8 for a in by_level[("dos", "mu0.8")])
    assert all(a.mu == 1.0 for a in by_level[("dos", "mu1.0")])
    assert all(a.mu == DoS((0,), 1.0).mu for a in by_level[("dos", "default")])
    assert all(isinstance(a, Deception) and a.magnitude == (0.8, 1.2) for a in by_level[("deception", "mag0.8-1.2")])
    assert all(a.magnitude == Deception((0,), 1.0).magnitude for a in by_level[("deception", "default")])


def test_hybrid_takes_each_kinds_parameter():
    s = st.parse_strength("mu0.95+mag0.8-1.2")
    assert (s.mu, s.magnitude, s.token) == (0.95, (0.8, 1.2), "mu0.95+mag0.8-1.2")
    assert st.applies("mu0.95", "hybrid") and st.applies("mag0.1-0.2", "hybrid")
    assert not st.applies("mu0.95", "deception") and not st.applies("mag0.1-0.2", "dos")


def test_adding_levels_leaves_the_default_rows_unchanged(tmp_path):
    _sweep(SMALL, tmp_path / "a")
    _sweep(dataclasses.replace(SMALL, strengths=LEVELS), tmp_path / "b")
    a = sweep_table.read_runs(tmp_path / "a")
    b = {r["key"]: r for r in sweep_table.read_runs(tmp_path / "b")}
    assert a and all(b[r["key"]] == r for r in a)
    summary = sweep.io.read_table(tmp_path / "b" / "summary.csv", sweep_grid.SUMMARY_COLUMNS)
    assert {r["strength"] for r in summary} == {"default", "mu0.8", "mu1.0", "mag0.8-1.2"}
    saved = json.loads((tmp_path / "b" / "config.json").read_text())
    assert saved["sweep"]["strengths"] == ["default", "mu0.8", "mu1.0", "mag0.8-1.2"]
    assert driver.load_config(tmp_path / "b")[0].strengths == ("default", "mu0.8", "mu1.0", "mag0.8-1.2")


def test_a_config_json_without_strengths_still_resumes(tmp_path):
    out = tmp_path / "old"
    _sweep(SMALL, out)
    doc = json.loads((out / "config.json").read_text())
    del doc["sweep"]["strengths"]  # as written before the axis existed
    (out / "config.json").write_text(json.dumps(doc))
    before = (out / "runs.csv").read_bytes()
    result = _sweep(SMALL, out, resume=True)
    assert result.new_runs == 0 and (out / "runs.csv").read_bytes() == before
    assert driver.load_config(out)[0] == SMALL
    with pytest.raises(sweep_grid.ConfigMismatchError, match="sweep.strengths"):
        _sweep(dataclasses.replace(SMALL, strengths=LEVELS), out, resume=True)


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="resilient")
    cli.register(parser.add_subparsers(dest="command"))
    return parser


def test_cli_parses_strengths_and_detection_overrides():
    args = _parser().parse_args(
        ["sweep", "--strengths", "default,mu1,mag0.1-0.2", "--detection", "cusum_threshold=40",
         "--detection", "glr_window=20", "--detection", "use_range=false"]
    )
    assert args.strengths == ("default", "mu1.0", "mag0.1-0.2")
    assert dict(args.detection) == {"cusum_threshold": 40.0, "glr_window": 20, "use_range": False}
    team = cli.detection_team(dict(args.detection))
    assert team.detection.cusum_threshold == 40.0 and team.detection.glr_window == 20
    assert _parser().parse_args(["sweep"]).strengths is None


@pytest.mark.parametrize(
    "argv, option, words",
    [
        (["--strengths", "mu2"], "--strengths", "(0, 1]"),
        (["--strengths", "loud"], "--strengths", "loud"),
        (["--strengths", "mu1,mu1.0"], "--strengths", "distinct"),
        (["--detection", "tau=3"], "--detection", "cusum_threshold"),
        (["--detection", "glr_window=2.5"], "--detection", "glr_window"),
        (["--detection", "cusum_threshold"], "--detection", "FIELD=VALUE"),
    ],
)
def test_cli_refuses_bad_strengths_and_overrides(argv, option, words, capsys):
    with pytest.raises(SystemExit) as info:
        _parser().parse_args(["sweep", *argv])
    assert info.value.code == 2
    err = capsys.readouterr().err
    assert option in err and words in err


def test_cli_refuses_a_value_the_detector_config_refuses(tmp_path, capsys):
    from resilient.cli import main

    status = main.main(["sweep", "--detection", "cusum_threshold=-1", "--out", str(tmp_path / "x")])
    assert status == 2
    err = capsys.readouterr().err
    assert "--detection" in err and "cusum_threshold" in err
    status = main.main(["sweep", "--attacks", "deception", "--strengths", "mu0.8", "--out", str(tmp_path / "y")])
    assert status == 2 and "strengths" in capsys.readouterr().err


def test_detection_override_enters_config_json_but_not_keys(tmp_path):
    from resilient.method.team_step import TeamConfig

    team = cli.detection_team({"cusum_threshold": 40.0})
    assert team.detection == dataclasses.replace(TeamConfig().detection, cusum_threshold=40.0)
    assert team.model == TeamConfig().model and team.defence == TeamConfig().defence
    doc = sweep.driver.config_document(SMALL, team)
    assert doc["team"]["detection"]["cusum_threshold"] == 40.0
    assert sweep.driver.config_document(SMALL, TeamConfig())["team"]["detection"]["cusum_threshold"] == 25.0
    tasks = sweep_grid.plan_tasks(SMALL, team)
    assert [t.seeds for t in tasks] == [t.seeds for t in sweep_grid.plan_tasks(SMALL, TeamConfig())]


def test_strength_figures_and_table(tmp_path, monkeypatch):
    from resilient.sweep import plot

    config = dataclasses.replace(SMALL, sizes=(4,), strengths=LEVELS, defences=("none", "switching"))
    result = driver.run_sweep(config, tmp_path / "s", team=ToyTeam(), runner=toy_runner, workers=1, progress=False)
    names = {p.name for p in result.figures}
    assert {"consensus_vs_strength_f0.5.png", "consensus_vs_strength_f0.5.pdf", "consensus_rate_f0.5.png"} <= names
    summary = sweep_table.summarise(sweep_table.read_runs(tmp_path / "s"), config)
    table = sweep.table.strength_table(summary, ("none", "switching"))
    lines = table.splitlines()
    assert len(lines) == 2 + 5  # header, rule, one line per (attack, level)
    assert "| 4 | 50 % | dos | mu1.0 |" in table and "| 4 | 50 % | deception | mag0.8-1.2 |" in table
    # With one level no strength figure is drawn.
    monkeypatch.setattr(plot, "plot_consensus_vs_strength", lambda *a: pytest.fail("drawn for one level"))
    monkeypatch.setattr(plot, "_save", lambda fig, stem: [stem])
    plot.plot_consensus_rates(summary, dataclasses.replace(config, strengths=("default",)), tmp_path / "p")


def test_strength_labels_order_levels_weakest_first():
    from resilient.sweep.plot import _level_order, strength_label

    assert sorted(["mu1.0", "default", "mu0.8"], key=_level_order) == ["default", "mu0.8", "mu1.0"]
    assert sorted(["mag0.8-1.2", "default", "mag0.1-0.2"], key=_level_order) == ["mag0.1-0.2", "default", "mag0.8-1.2"]
    assert strength_label("mu0.95", "dos") == "mu 0.95"
    assert strength_label("default", "deception").startswith("0.3-0.6 m")


def test_a_strength_run_keeps_its_seed_through_key_and_config(tmp_path):
    # What a replay does (resilient.sweep.replay): key -> cell -> seed, config.json -> schedule. The full replay of
    # a strength run was checked by hand on the study's directory (`resilient replay DIR n8_f0.25_dos_mu0.8_...`).
    config = dataclasses.replace(SMALL, attacks=("dos",), strengths=("mu0.95",))
    _sweep(config, tmp_path / "s")
    loaded, _ = driver.load_config(tmp_path / "s")
    for row in sweep_table.read_runs(tmp_path / "s"):
        cell, run = sweep_grid.parse_key(row["key"])
        assert cell in sweep_grid.cells(loaded) and cell.strength == "mu0.95"
        seed = sweep_grid.run_seed(loaded.seed, cell.n, cell.fraction, cell.attack, run, cell.strength)
        assert str(seed) == row["seed"]
        task = sweep_grid.Task(loaded, ToyTeam(), cell, (run,), (int(row["seed"]),))
        assert all(a.mu == 0.95 for a in batch.run_scenario(task, int(row["seed"]))[1].attacks)


def test_strength_study_script_merges_sweeps_of_other_sizes(tmp_path):
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parents[2] / "scripts" / "strength_study.py"
    spec = importlib.util.spec_from_file_location("strength_study", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    grid = dataclasses.replace(SMALL, strengths=LEVELS, defences=("none",))
    _sweep(dataclasses.replace(grid, sizes=(6,)), tmp_path / "b")
    _sweep(dataclasses.replace(grid, sizes=(4,)), tmp_path / "a")
    config, summary = module.merge([tmp_path / "b", tmp_path / "a"])
    assert config.sizes == (4, 6) and [r["n"] for r in summary] == [4] * 5 + [6] * 5
    _sweep(dataclasses.replace(grid, sizes=(8,), runs=2), tmp_path / "c")
    with pytest.raises(ValueError, match="more than its sizes"):
        module.merge([tmp_path / "a", tmp_path / "c"])
    assert module.main([str(tmp_path / "a"), "--out", str(tmp_path / "m")]) == 0
    assert (tmp_path / "m" / "table.md").read_text().count("\n") == 2 + 5
    assert (tmp_path / "m" / "consensus_vs_strength_f0.5.png").is_file()


def test_delay_levels_fix_d_and_pair_with_the_delay_attack_only():
    from resilient.method.attacks.link import Delay

    s = st.parse_strength("d20")
    assert (s.delay_steps, s.token, st.canonical_strength("d05")) == (20, "d20", "d5")
    assert st.applies("d20", "delay") and not st.applies("d20", "dos") and not st.applies("d20", "hybrid")
    with pytest.raises(ValueError, match="strengths: expected the delay"):
        st.parse_strength("d0")
    config = sweep_grid.SweepConfig(sizes=(4,), fractions=(0.5,), attacks=("delay", "dos"), runs=2, seed=5,
                                    strengths=("default", "d1", "d40"))
    cells = {(c.attack, c.strength) for c in sweep_grid.cells(config)}
    assert cells == {("delay", "default"), ("delay", "d1"), ("delay", "d40"), ("dos", "default")}
    for task in sweep_grid.plan_tasks(config, ToyTeam()):
        _, schedule, _ = batch.run_scenario(task, task.seeds[0])
        if task.cell.attack == "delay" and task.cell.strength != "default":
            d = int(task.cell.strength[1:])
            assert schedule.attacks
            assert all(isinstance(a, Delay) and a.steps_range == (d, d) for a in schedule.attacks)
