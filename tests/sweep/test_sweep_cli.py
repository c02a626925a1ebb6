"""``resilient sweep`` / ``resilient replay``: options parsed, bad ones refused with the option named."""

from __future__ import annotations

import argparse
from pathlib import Path

import pytest

from resilient.cli import sweep as cli


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="resilient")
    cli.register(parser.add_subparsers(dest="command"))
    return parser


def test_defaults_are_the_papers_grid():
    args = _parser().parse_args(["sweep"])
    assert args.sizes == (8, 12, 16, 20, 24)
    assert args.fractions == (0.25, 0.5, 0.75)
    assert args.attacks == ("deception", "dos", "hybrid")
    assert args.defences == ("none", "wmsr", "switching")
    assert args.runs == 1000 and args.seed == 0 and not args.resume and not args.barrier
    assert args.workers is None and args.dask is None and args.func is cli.run_sweep_command


def test_every_option_is_parsed():
    args = _parser().parse_args(
        "sweep --sizes 8,24 --fractions 0.5 --attacks dos --defences wmsr,switching --runs 10 --seed 7 "
        "--workers 3 --out /tmp/x --resume --barrier --batch-size 4 --max-duration 12.5".split()
    )
    assert args.sizes == (8, 24) and args.fractions == (0.5,) and args.attacks == ("dos",)
    assert args.defences == ("wmsr", "switching") and args.runs == 10 and args.seed == 7
    assert args.workers == 3 and args.out == Path("/tmp/x") and args.resume and args.barrier
    assert args.batch_size == 4 and args.max_duration == 12.5
    assert _parser().parse_args(["sweep", "--dask", "local"]).dask == "local"
    rep = _parser().parse_args(["replay", "runs/x", "n8_f0.25_dos_switching_r3"])
    assert rep.dir == Path("runs/x") and rep.key == "n8_f0.25_dos_switching_r3" and rep.func is cli.run_replay_command


@pytest.mark.parametrize(
    "argv, option, words",
    [
        (["--fractions", "0.25,1.5"], "--fractions", "1.5"),
        (["--fractions", "half"], "--fractions", "half"),
        (["--defences", "none,magic"], "--defences", "magic"),
        (["--attacks", "jamming"], "--attacks", "jamming"),
        (["--sizes", "1"], "--sizes", "N = 1"),
        (["--sizes", "8,,12"], "--sizes", "empty"),
        (["--sizes", "8,8"], "--sizes", "distinct"),
        (["--runs", "0"], "--runs", "0"),
        (["--seed", "-3"], "--seed", "-3"),
        (["--workers", "0"], "--workers", "0"),
        (["--batch-size", "0"], "--batch-size", "0"),
        (["--max-duration", "-1"], "--max-duration", "-1"),
        (["--max-duration", "inf"], "--max-duration", "inf"),
        (["--attack-start", "3,1"], "--attack-start", "3,1"),
        (["--workers", "2", "--dask", "local"], "--dask", "not allowed"),
    ],
)
def test_bad_options_are_refused_naming_the_option(argv, option, words, capsys):
    with pytest.raises(SystemExit) as info:
        _parser().parse_args(["sweep", *argv])
    assert info.value.code == 2
    err = capsys.readouterr().err
    assert option in err and words in err


def test_through_the_resilient_command(capsys):
    from resilient.cli import main

    parser = main.build_parser()
    with pytest.raises(SystemExit) as info:
        parser.parse_args(["sweep", "--fractions", "1.5"])
    assert info.value.code == 2 and "--fractions" in capsys.readouterr().err
    assert parser.parse_args(["replay", "d", "k"]).func is cli.run_replay_command


def test_used_directory_is_an_error_not_a_traceback(tmp_path, capsys):
    (tmp_path / "config.json").write_text("{}")
    args = _parser().parse_args(["sweep", "--runs", "1", "--sizes", "8", "--out", str(tmp_path), "--no-progress"])
    assert args.func(args) == 2
    err = capsys.readouterr().err
    assert "--resume" in err and str(tmp_path) in err


def test_replay_of_a_missing_directory_is_an_error(tmp_path, capsys):
    args = _parser().parse_args(["replay", str(tmp_path / "nope"), "n8_f0.25_dos_switching_r0"])
    assert args.func(args) == 2
    assert "not a sweep directory" in capsys.readouterr().err
