"""``resilient sweep --resume --out DIR``: the options of the grid come from DIR/config.json.

Options not given take the saved values (``--detection`` overrides included);
options given as well must match them, or the resume is refused naming the
option and the saved key; a folder without a sweep is refused. The resumed
files are those of an uninterrupted sweep. (A SIGKILLed sweep resumed this way:
``test_sweep_real.py``.)
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

from resilient.cli import sweep as cli
from resilient.cli.main import main

#: A tiny grid with options away from their defaults (a --detection override, --connected, the strengths axis).
GRID = ["--sizes", "4", "--fractions", "0.5", "--attacks", "dos,deception", "--defences", "none", "--runs", "2",
        "--seed", "5", "--max-duration", "1", "--attack-start", "0.2,0.5", "--connected",
        "--strengths", "default,mu0.9", "--detection", "cusum_threshold=40"]
EXEC = ["--workers", "1", "--no-progress"]
FILES = ("runs.csv", "summary.csv", "config.json")


def _invoke(argv: list[str], capsys) -> tuple[int, str, str]:
    try:
        status = main(argv)
    except SystemExit as exc:
        status = int(exc.code or 0)
    out, err = capsys.readouterr()
    return status, out, err


@pytest.fixture(scope="module")
def reference(tmp_path_factory) -> tuple[Path, dict[str, bytes]]:
    out = tmp_path_factory.mktemp("resume") / "ref"
    assert main(["sweep", *GRID, *EXEC, "--out", str(out)]) == 0
    return out, {name: (out / name).read_bytes() for name in FILES}


def _partial(reference: tuple[Path, dict[str, bytes]], folder: Path, rows: int) -> Path:
    """A sweep folder as a kill leaves it: config.json, the header and ``rows`` finished rows, half a line."""
    src, files = reference
    folder.mkdir()
    shutil.copy(src / "config.json", folder / "config.json")
    lines = files["runs.csv"].split(b"\n")
    (folder / "runs.csv").write_bytes(b"\n".join(lines[: 1 + rows]) + b"\n" + lines[1 + rows][:10])
    return folder


def test_resume_alone_completes_the_sweep_with_the_saved_options(tmp_path, reference, capsys):
    _, files = reference
    total = files["runs.csv"].count(b"\n") - 1
    assert total == 3 * 2  # cells: dos at default and mu0.9, deception at default; 2 runs each
    folder = _partial(reference, tmp_path / "partial", rows=3)
    with pytest.warns(RuntimeWarning, match="dropped an unfinished line"):
        status, out, err = _invoke(["sweep", "--resume", "--out", str(folder)], capsys)
    assert status == 0, err
    assert f"{total} runs ({total - 3} now, 3 resumed)" in out
    for name in FILES:
        assert (folder / name).read_bytes() == files[name], name
    saved = json.loads(files["config.json"])
    assert saved["team"]["detection"]["cusum_threshold"] == 40.0 and saved["sweep"]["require_connected"] is True


def test_resume_with_matching_options_passes(tmp_path, reference, capsys):
    _, files = reference
    folder = _partial(reference, tmp_path / "partial", rows=5)
    # Some of the options, typed as the saved ones (a fraction written otherwise, a strength not canonical).
    argv = ["sweep", "--resume", "--out", str(folder), "--runs", "2", "--fractions", "0.50", "--strengths",
            "default,mu0.90", "--detection", "cusum_threshold=40.0", "--connected", *EXEC]
    with pytest.warns(RuntimeWarning, match="dropped an unfinished line"):
        status, out, err = _invoke(argv, capsys)
    assert status == 0, err
    assert "(1 now, 5 resumed)" in out
    assert (folder / "runs.csv").read_bytes() == files["runs.csv"]
    # Every option given again, as before this resume logic existed.
    status, out, err = _invoke(["sweep", *GRID, *EXEC, "--resume", "--out", str(folder)], capsys)
    assert status == 0 and "(0 now, 6 resumed)" in out, err


@pytest.mark.parametrize(
    "extra, words",
    [
        (["--runs", "3"], ["--runs", "sweep.runs: saved 2, given 3"]),
        (["--sizes", "4,5"], ["--sizes", "sweep.sizes: saved 4, given 4,5"]),
        (["--seed", "0"], ["--seed", "sweep.seed: saved 5, given 0"]),  # the default, typed: still a conflict
        (["--barrier"], ["--barrier", "sweep.barrier: saved false, given true"]),
        (["--max-duration", "0.4"], ["--max-duration", "sweep.max_duration_s: saved 1.0, given 0.4"]),
        (["--detection", "cusum_threshold=41"],
         ["--detection cusum_threshold", "team.detection.cusum_threshold: saved 40.0, given 41.0"]),
        (["--detection", "glr_window=7"], ["--detection glr_window", "team.detection.glr_window"]),
    ],
)
def test_resume_with_a_conflicting_option_fails_naming_it(reference, capsys, extra, words):
    out, files = reference
    status, stdout, err = _invoke(["sweep", "--resume", "--out", str(out), *EXEC, *extra], capsys)
    assert status == 2 and not stdout
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("resilient sweep: error: --resume: "), err
    for w in [*words, str(out / "config.json"), "leave", "out to resume with the saved value"]:
        assert w in lines[0], (w, lines[0])
    assert all((out / name).read_bytes() == files[name] for name in FILES)  # nothing touched


def test_resume_of_a_folder_without_a_sweep_fails_clearly(tmp_path, capsys):
    (tmp_path / "runs.csv").write_text("key\n")
    status, _, err = _invoke(["sweep", "--resume", "--out", str(tmp_path)], capsys)
    assert status == 2
    assert err.startswith(f"resilient sweep: error: --resume --out {tmp_path}: holds no sweep (no config.json)")
    status, _, err = _invoke(["sweep", "--resume", "--out", str(tmp_path / "missing")], capsys)
    assert status == 2 and "no such folder" in err and not (tmp_path / "missing").exists()


def test_resume_of_a_damaged_config_is_a_failure_naming_the_file(tmp_path, reference, capsys):
    src, _ = reference
    folder = tmp_path / "damaged"
    shutil.copytree(src, folder)
    doc = json.loads((folder / "config.json").read_text())
    doc["team"]["no_such_field"] = 1
    (folder / "config.json").write_text(json.dumps(doc))
    status, _, err = _invoke(["sweep", "--resume", "--out", str(folder)], capsys)
    assert status == 1
    assert str(folder / "config.json") in err and "no_such_field" in err and "Traceback" not in err


def test_the_parser_records_the_options_typed():
    import argparse

    parser = argparse.ArgumentParser(prog="resilient")
    cli.register(parser.add_subparsers(dest="command"))
    args = parser.parse_args(["sweep", "--runs", "1000", "--barrier", "--detection", "glr_window=20", "--workers", "2"])
    assert args.given == {"runs", "barrier", "detection", "workers"}
    assert args.runs == 1000 and args.barrier and args.detection == [("glr_window", 20)]
    plain = parser.parse_args(["sweep"])
    assert plain.given == frozenset() and plain.detection == [] and plain.sizes == (8, 12, 16, 20, 24)
    again = parser.parse_args(["sweep", "--detection", "glr_window=30"])
    assert again.detection == [("glr_window", 30)] and plain.detection == []  # the default list is not shared
