"""The new attacks in sweeps: names, key tokens, cells and seeds; ``resilient sweep --attacks`` with them and with
a user-defined attack written to a file (by path and by module name); errors that name ``--attacks``."""

from __future__ import annotations

import argparse
import csv
import sys
import textwrap
from pathlib import Path

import pytest

from resilient.cli import sweep as cli
from resilient.method import scenarios
from resilient.sweep import grid, replay, table

SMALL = ["--sizes", "5", "--fractions", "0.5", "--defences", "switching", "--runs", "2", "--seed", "3",
         "--max-duration", "3", "--attack-start", "0.5,1.0", "--workers", "1", "--no-progress"]

USER_ATTACK = '''
"""A user-defined attack for the sweep test: positions pulled towards the origin, commands unchanged."""

import dataclasses

import numpy as np

from resilient.method.attacks.custom import LinkAttack


@dataclasses.dataclass(frozen=True)
class Shrink(LinkAttack):
    factor: float = 0.8

    def measurements(self, k, y, stale, active, state, streams):
        out = np.array(y, copy=True)
        out[..., :2] *= self.factor
        return out, stale, state


class NotAnAttack:
    pass


@dataclasses.dataclass(frozen=True)
class NeedsArgument(LinkAttack):
    factor: float
'''


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="resilient")
    cli.register(parser.add_subparsers(dest="command"))
    return parser


def _sweep(argv: list[str]) -> int:
    args = _parser().parse_args(["sweep", *argv])
    return args.func(args)


def _rows(out: Path) -> list[dict[str, str]]:
    with open(out / "runs.csv", newline="") as fh:
        return list(csv.DictReader(fh))


def test_new_names_cells_keys_and_seeds():
    config = grid.SweepConfig(sizes=(8,), fractions=(0.5,), attacks=("delay", "replay", "stealthy", "coordinated"),
                              defences=("switching",), runs=2)
    assert [c.attack for c in grid.cells(config)] == ["delay", "replay", "stealthy", "coordinated"]
    for cell in grid.cells(config):
        key = grid.run_key(cell, 1)
        assert grid.parse_key(key) == (cell, 1)
    # Every attack name of the method is a sweep attack, and the paper's three stay the default grid.
    assert grid.ATTACK_NAMES == scenarios.ATTACK_KINDS and grid.SweepConfig().attacks == grid.ATTACKS
    # The strength levels pair with the attacks they change: mag with coordinated, nothing with delay.
    levels = grid.SweepConfig(attacks=("coordinated", "delay"), strengths=("default", "mag0.1-0.2"))
    assert {(c.attack, c.strength) for c in grid.cells(levels)} == {
        ("coordinated", "default"), ("coordinated", "mag0.1-0.2"), ("delay", "default")}
    with pytest.raises(ValueError, match="strengths"):
        grid.SweepConfig(attacks=("delay",), strengths=("mu0.8",))
    with pytest.raises(ValueError, match="attacks"):
        grid.SweepConfig(attacks=("jamming",))


def test_user_specs_become_key_tokens():
    config = grid.SweepConfig(attacks=("deception", "my_attacks.lib:Shrink_V2"), runs=1)
    assert config.attacks == ("deception", "user-shrink-v2")
    assert config.user_attacks == (("user-shrink-v2", "my_attacks.lib:Shrink_V2"),)
    assert config.user_spec("user-shrink-v2") == "my_attacks.lib:Shrink_V2" and config.user_spec("deception") is None
    assert grid.SweepConfig(attacks=config.attacks, user_attacks=config.user_attacks, runs=1) == config
    cell = grid.Cell(8, 0.5, "user-shrink-v2", "switching")
    assert grid.parse_key(grid.run_key(cell, 3)) == (cell, 3)
    assert grid.user_attack_token("some/dir/x.py:Freeze") == "user-freeze"
    with pytest.raises(ValueError, match="share the key token"):
        grid.SweepConfig(attacks=("a:Freeze", "b.py:Freeze"))
    with pytest.raises(ValueError, match="attacks"):
        grid.SweepConfig(attacks=("user-nothing",))


def test_cli_sweeps_the_four_new_attacks(tmp_path):
    out = tmp_path / "new"
    assert _sweep([*SMALL, "--attacks", "delay,replay,stealthy,coordinated", "--out", str(out)]) == 0
    rows = _rows(out)
    assert sorted({r["attack"] for r in rows}) == ["coordinated", "delay", "replay", "stealthy"]
    assert len(rows) == 8 and all(int(r["n_attacked"]) == 2 or int(r["n_attacked"]) == 3 for r in rows)
    delay = [r for r in rows if r["attack"] == "delay"]
    # Both links delayed: every sample stale, so the Bernoulli CUSUM flags DoS (the right type) within 0.3 s.
    assert all(int(r["n_detected"]) == int(r["n_attacked"]) and int(r["wrong_type"]) == 0 for r in delay)
    summary = table.summarise(table.read_runs(out), grid.SweepConfig(
        sizes=(5,), fractions=(0.5,), attacks=("delay", "replay", "stealthy", "coordinated"),
        defences=("switching",), runs=2, seed=3, max_duration_s=3.0, attack_start_s=(0.5, 1.0)))
    assert [s["attack"] for s in summary] == ["delay", "replay", "stealthy", "coordinated"]
    assert (out / "summary.csv").read_text().count("\n") == 5


@pytest.fixture()
def user_module(tmp_path, monkeypatch):
    folder = tmp_path / "lib"
    folder.mkdir()
    path = folder / "shrink_attacks.py"
    path.write_text(textwrap.dedent(USER_ATTACK))
    monkeypatch.syspath_prepend(str(folder))
    yield path
    sys.modules.pop("shrink_attacks", None)


def test_cli_sweeps_a_user_attack_by_path_and_by_module(tmp_path, user_module):
    by_path, by_module = tmp_path / "path", tmp_path / "module"
    assert _sweep([*SMALL, "--attacks", f"dos,{user_module}:Shrink", "--out", str(by_path)]) == 0
    assert _sweep([*SMALL, "--attacks", "dos,shrink_attacks:Shrink", "--out", str(by_module)]) == 0
    rows_path, rows_module = _rows(by_path), _rows(by_module)
    user = [r for r in rows_path if r["attack"] == "user-shrink"]
    assert len(user) == 2 and all(r["key"].startswith("n5_f0.5_user-shrink_switching_r") for r in user)
    # The key token (not the spec) makes the seed: the same runs whichever way the attack was named.
    assert [(r["key"], r["seed"], r["consensus"], r["n_detected"]) for r in rows_path] == [
        (r["key"], r["seed"], r["consensus"], r["n_detected"]) for r in rows_module]
    config_text = (by_path / "config.json").read_text()
    assert "user-shrink" in config_text and str(user_module) in config_text
    # A run of the sweep replays from its key (the spec is read back from config.json).
    result = replay.replay(by_path, user[0]["key"], out=tmp_path / "replay")
    assert result.matches, result.mismatch


@pytest.mark.parametrize(
    "spec, words",
    [
        ("no_such_module_xyz:Shrink", "cannot import the module"),
        ("shrink_attacks:Missing", "has no attribute 'Missing'"),
        ("shrink_attacks:NotAnAttack", "not a subclass"),
        ("shrink_attacks:NeedsArgument", "NeedsArgument()"),
        ("/no/such/file.py:Shrink", "no such file"),
        ("shrink", "unknown attack"),
    ],
)
def test_a_user_attack_that_cannot_be_used_is_refused_naming_the_option(spec, words, user_module, capsys):
    with pytest.raises(SystemExit) as info:
        _parser().parse_args(["sweep", "--attacks", f"deception,{spec}"])
    assert info.value.code == 2
    err = capsys.readouterr().err
    assert "--attacks" in err and words in err
