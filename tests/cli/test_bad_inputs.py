"""Every subcommand, fed bad inputs, ends in one line naming the input and what was expected.

Exit status 2 for usage (the command line names something unusable), 1 for a
failure (a file's content, or the work), 130/143 when interrupted; never a
traceback, except the user's own script's, after our one-line summary.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from _cli_helpers import make_log

from resilient.cli.main import main

TINY_SWEEP = ["--sizes", "4", "--fractions", "0.5", "--attacks", "dos", "--defences", "none", "--workers", "1",
              "--max-duration", "1", "--attack-start", "0.2,0.5", "--no-progress"]


def _invoke(argv: list[str], capsys) -> tuple[int, str, str]:
    try:
        status = main(argv)
    except SystemExit as exc:  # argparse's refusals
        status = int(exc.code or 0)
    out, err = capsys.readouterr()
    return status, out, err


def _one_line(err: str, command: str, *words: str) -> str:
    lines = err.strip().splitlines()
    assert "Traceback" not in err, err
    assert len(lines) == 1, err
    assert lines[0].startswith(f"resilient {command}: error: "), lines[0]
    for w in words:
        assert w in lines[0], (w, lines[0])
    return lines[0]


@pytest.fixture()
def files(tmp_path: Path) -> dict[str, Path]:
    """Inputs good and bad, all tiny."""
    d = tmp_path / "in"
    d.mkdir()
    good_log = make_log(d / "good_log.npz", steps=40)
    (d / "empty.npz").write_bytes(b"")
    (d / "truncated.npz").write_bytes(good_log.read_bytes()[:500])
    np.savez(d / "foreign.npz", weights=np.arange(3))
    (d / "text.npz").write_text("hello, not an archive\n")
    np.save(d / "objects.npy", np.array([{"a": 1}], dtype=object))
    (d / "binary.py").write_bytes(bytes(range(128, 256)))
    (d / "script.py").write_text("print('hello')\n")
    (d / "a_file").write_text("x")
    (d / "empty_dir").mkdir()
    return {p.name: p for p in d.iterdir()} | {"dir": d, "missing": d / "missing.py"}


def _unwritable(files: dict[str, Path]) -> list[str]:
    """Output folders that cannot be made: under a file (everywhere) and in /proc (Linux)."""
    out = [str(files["a_file"] / "sub")]
    if Path("/proc/self").exists():
        out.append("/proc/x")
    return out


# (argv built from the inputs, exit status, words the one line must hold)
CASES = {
    # run
    "run missing script": (lambda f: ["run", str(f["missing"])], 2, ["missing.py", "no such file", "Python script"]),
    "run folder as script": (lambda f: ["run", str(f["dir"])], 2, ["is a folder", "Python script"]),
    "run --out is a file": (lambda f: ["run", str(f["script.py"]), "--out", str(f["a_file"])], 2,
                            ["--out", "a_file", "is a file", "folder"]),
    "run --timeout -1": (lambda f: ["run", str(f["script.py"]), "--timeout", "-1"], 2, ["--timeout", "-1"]),
    "run --timeout abc": (lambda f: ["run", str(f["script.py"]), "--timeout", "abc"], 2, ["--timeout", "'abc'"]),
    "run --seed x": (lambda f: ["run", str(f["script.py"]), "--seed", "x"], 2, ["--seed", "'x'"]),
    "run --video folder": (lambda f: ["run", str(f["script.py"]), "--video", str(f["dir"])], 2,
                           ["--video", "is a folder", "video file"]),
    # check
    "check missing script": (lambda f: ["check", str(f["missing"])], 2, ["missing.py", "no such file"]),
    "check folder as script": (lambda f: ["check", str(f["dir"])], 2, ["is a folder"]),
    "check --timeout 0": (lambda f: ["check", str(f["script.py"]), "--timeout", "0"], 2, ["--timeout", "0"]),
    # bundle
    "bundle missing script": (lambda f: ["bundle", str(f["missing"]), "-o", str(f["dir"] / "b")], 2, ["missing.py"]),
    "bundle folder as script": (lambda f: ["bundle", str(f["dir"]), "-o", str(f["dir"] / "b")], 2, ["is a folder"]),
    "bundle no -o": (lambda f: ["bundle", str(f["script.py"])], 2, ["-o/--out", "required"]),
    "bundle -o is a file": (lambda f: ["bundle", str(f["script.py"]), "-o", str(f["a_file"])], 2,
                            ["--out", "is a file"]),
    "bundle binary script": (lambda f: ["bundle", str(f["binary.py"]), "-o", str(f["dir"] / "b")], 1,
                             ["binary.py", "Python script"]),
    "bundle --name with a folder": (lambda f: ["bundle", str(f["script.py"]), "-o", str(f["dir"] / "b"), "--name",
                                               "x/y.py"], 2, ["--name", "plain file name"]),
    # report
    "report missing log": (lambda f: ["report", str(f["missing"])], 2, ["missing.py", "no such file", "resilient-log"]),
    "report empty file": (lambda f: ["report", str(f["empty.npz"])], 1, ["empty.npz", "empty", "resilient-log"]),
    "report truncated file": (lambda f: ["report", str(f["truncated.npz"])], 1, ["truncated.npz", "resilient-log"]),
    "report foreign npz": (lambda f: ["report", str(f["foreign.npz"])], 1,
                           ["foreign.npz", "other data", "weights", "resilient-log"]),
    "report text file": (lambda f: ["report", str(f["text.npz"])], 1, ["text.npz", "not an npz archive"]),
    "report pickled array": (lambda f: ["report", str(f["objects.npy"])], 1, ["objects.npy", "resilient-log"]),
    "report folder without logs": (lambda f: ["report", str(f["empty_dir"])], 1, ["empty_dir", "no resilient log"]),
    "report -o is a file": (lambda f: ["report", str(f["good_log.npz"]), "-o", str(f["a_file"])], 2,
                            ["--out", "is a file"]),
    "report --format jpg": (lambda f: ["report", str(f["good_log.npz"]), "--format", "jpg"], 2, ["--format", "jpg"]),
    # sweep
    "sweep --runs 0": (lambda f: ["sweep", "--runs", "0"], 2, ["--runs", "0"]),
    "sweep --sizes 1": (lambda f: ["sweep", "--sizes", "1"], 2, ["--sizes", "N >= 2"]),
    "sweep --attacks bogus": (lambda f: ["sweep", "--attacks", "bogus"], 2, ["--attacks", "bogus"]),
    "sweep --out is a file": (lambda f: ["sweep", *TINY_SWEEP, "--runs", "1", "--out", str(f["a_file"])], 2,
                              ["--out", "is a file"]),
    "sweep --resume, empty folder": (lambda f: ["sweep", *TINY_SWEEP, "--resume", "--out", str(f["empty_dir"])], 2,
                                     ["--resume", "empty_dir", "holds no sweep", "--start-if-missing"]),
    "sweep --resume, no folder": (lambda f: ["sweep", *TINY_SWEEP, "--resume", "--out", str(f["dir"] / "none")], 2,
                                  ["--resume", "none", "no such folder", "--start-if-missing"]),
    "sweep --start-if-missing alone": (lambda f: ["sweep", "--start-if-missing"], 2,
                                       ["--start-if-missing", "--resume"]),
    # replay
    "replay missing folder": (lambda f: ["replay", str(f["dir"] / "none"), "n4_f0.5_dos_none_r0"], 2,
                              ["none", "no such folder", "not a sweep directory"]),
    "replay file as folder": (lambda f: ["replay", str(f["a_file"]), "n4_f0.5_dos_none_r0"], 2,
                              ["a_file", "is a file", "sweep folder"]),
    "replay folder without sweep": (lambda f: ["replay", str(f["empty_dir"]), "n4_f0.5_dos_none_r0"], 2,
                                    ["empty_dir", "not a sweep directory"]),
}


@pytest.mark.parametrize("case", list(CASES))
def test_bad_input_ends_in_one_line(case, files, capsys):
    build, status, words = CASES[case]
    argv = build(files)
    got, _, err = _invoke(argv, capsys)
    assert got == status, err
    _one_line(err, argv[0], *words)


@pytest.mark.parametrize("command", ["run", "bundle", "report", "sweep", "replay"])
def test_unwritable_output_folder_is_named(command, files, tmp_path, capsys):
    for out in _unwritable(files):
        argv = {
            "run": ["run", str(files["script.py"]), "--out", out],
            "bundle": ["bundle", str(files["script.py"]), "-o", out],
            "report": ["report", str(files["good_log.npz"]), "-o", out],
            "sweep": ["sweep", *TINY_SWEEP, "--runs", "1", "--out", out],
            "replay": None,
        }[command]
        if argv is None:  # replay's --out needs a sweep folder first: a config.json is enough to get there
            sweep_dir = tmp_path / "sw"
            sweep_dir.mkdir(exist_ok=True)
            (sweep_dir / "config.json").write_text("{}")
            argv = ["replay", str(sweep_dir), "n4_f0.5_dos_none_r0", "--out", out]
        got, _, err = _invoke(argv, capsys)
        assert got == 2, err
        _one_line(err, command, "--out", out, "cannot create this folder", "writable folder")


def test_damaged_sweep_files_are_a_failure_naming_the_file(tmp_path, capsys):
    d = tmp_path / "sw"
    d.mkdir()
    (d / "config.json").write_text('{"format": "something else"}')
    got, _, err = _invoke(["replay", str(d), "n4_f0.5_dos_none_r0"], capsys)
    assert got == 1
    _one_line(err, "replay", "config.json", "sweep configuration")
    (d / "config.json").write_text("{not json")
    got, _, err = _invoke(["sweep", *TINY_SWEEP, "--runs", "1", "--resume", "--out", str(d)], capsys)
    assert got == 1
    _one_line(err, "sweep", "expected the files of a sweep")


def test_an_unforeseen_error_is_one_line_and_says_how_to_see_the_traceback(monkeypatch, files, capsys):
    import resilient.report.figures

    def broken(*args, **kwargs):
        raise ZeroDivisionError("a bug")

    monkeypatch.setattr(resilient.report.figures, "report", broken)
    monkeypatch.delenv("RESILIENT_TRACEBACK", raising=False)
    got, _, err = _invoke(["report", str(files["good_log.npz"])], capsys)
    assert got == 1
    _one_line(err, "report", "internal error ZeroDivisionError: a bug", "RESILIENT_TRACEBACK=1")
    monkeypatch.setenv("RESILIENT_TRACEBACK", "1")
    with pytest.raises(ZeroDivisionError):
        main(["report", str(files["good_log.npz"])])


# ----------------------------------------------------------------------------- the user's script


_ROBOTARIUM = (
    "import numpy as np\n"
    "import rps.robotarium as robotarium\n"
    "r = robotarium.Robotarium(number_of_robots=2, show_figure=False,\n"
    "                          initial_conditions=np.array([[0.0, 0.5], [0.0, 0.0], [0.0, 0.0]]))\n"
)


def test_users_script_raising_gives_our_line_then_their_traceback(tmp_path, capsys):
    script = tmp_path / "boom.py"
    loop = "for _ in range(3):\n    r.get_poses()\n    r.step()\n"
    script.write_text(_ROBOTARIUM + loop + "raise ValueError('their bug')\n")
    got, _, err = _invoke(["run", str(script), "--out", str(tmp_path / "o"), "--quiet"], capsys)
    assert got == 1
    lines = err.strip().splitlines()
    assert lines[0].startswith("resilient run: failed: boom.py raised ValueError: their bug at line 8 after 3 steps")
    assert lines[1] == "Traceback (most recent call last):" and lines[-1] == "ValueError: their bug"
    assert "boom.py" in lines[2] and "dry_run.py" not in err  # their frames, not our launcher's
    assert "None" not in lines[0]


_TWO_STEPS = "for _ in range(2):\n    r.get_poses()\n    r.step()\n"


@pytest.mark.parametrize(
    ("body", "words"),
    [
        ("print('no robots here')\n", "ran to its end without creating a Robotarium"),
        (_ROBOTARIUM, "created a Robotarium but never called step()"),
        (_ROBOTARIUM + _TWO_STEPS, "ran 2 steps (0.1 s simulated); rps verdict: ok; debug() was never called"),
    ],
    ids=["no Robotarium", "never stepped", "no debug()"],
)
def test_run_and_check_summaries_are_words(body, words, tmp_path, capsys):
    script = tmp_path / "s.py"
    script.write_text(body)
    got, out, err = _invoke(["run", str(script), "--out", str(tmp_path / "o"), "--quiet", "--no-figures"], capsys)
    assert got == 0, err
    line = out.splitlines()[0]
    assert line.startswith("resilient run: s.py ") and words in line and "None" not in line, line
    got, out, _ = _invoke(["check", str(script), "--timeout", "60"], capsys)
    dry = [ln for ln in out.splitlines() if ln.startswith("dry run: ")]
    assert len(dry) == 1 and words in dry[0] and "None" not in dry[0], out


# ----------------------------------------------------------------------------- interrupted


def test_interrupted_run_names_the_script_and_its_output(monkeypatch, files, tmp_path, capsys):
    from resilient.run import dry_run as runner

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(runner, "run_script", interrupted)
    got, _, err = _invoke(["run", str(files["script.py"]), "--out", str(tmp_path / "o")], capsys)
    assert got == 130
    _one_line(err, "run", "interrupted", "script.py", "stdout.txt")


@pytest.mark.parametrize(("sig", "status", "words"), [(signal.SIGINT, 130, "interrupted"),
                                                       (signal.SIGTERM, 143, "terminated")])
def test_interrupted_sweep_keeps_its_finished_runs(sig, status, words, tmp_path):
    out = tmp_path / "sweep"
    cmd = [sys.executable, "-m", "resilient.cli.main", "sweep", *TINY_SWEEP, "--runs", "5000", "--batch-size", "1",
           "--out", str(out)]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    runs = out / "runs.csv"
    deadline = time.monotonic() + 120
    try:
        while time.monotonic() < deadline and proc.poll() is None:
            if runs.exists() and runs.read_bytes().count(b"\n") >= 1 + 2:
                break
            time.sleep(0.02)
        os.kill(proc.pid, sig)
        _, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == status, err
    kept = runs.read_bytes().count(b"\n") - 1
    assert kept >= 2
    _one_line(err, "sweep", words, f"the {kept} finished runs are kept", str(runs), "--resume")
    assert json.loads((out / "config.json").read_text())["sweep"]["runs"] == 5000  # what --resume continues from


def test_warnings_print_as_one_line():
    code = (
        "import argparse, warnings\n"
        "from resilient.cli._errors import guarded\n"
        "@guarded('sweep')\n"
        "def run(args):\n"
        "    warnings.warn('resume: dropped an unfinished line', RuntimeWarning)\n"
        "    return 0\n"
        "raise SystemExit(run(argparse.Namespace()))\n"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0
    assert proc.stderr == "resilient sweep: warning: resume: dropped an unfinished line\n"


def test_resume_starts_a_sweep_only_when_asked(tmp_path, capsys):
    out = tmp_path / "new"
    got, _, err = _invoke(["sweep", *TINY_SWEEP, "--runs", "1", "--resume", "--out", str(out)], capsys)
    assert got == 2 and not out.exists()
    _one_line(err, "sweep", str(out), "--start-if-missing")
    got, stdout, err = _invoke(["sweep", *TINY_SWEEP, "--runs", "1", "--resume", "--start-if-missing", "--out",
                                str(out)], capsys)
    assert got == 0, err
    assert "1 runs (1 now, 0 resumed)" in stdout and (out / "config.json").is_file()
    got, stdout, err = _invoke(["sweep", *TINY_SWEEP, "--runs", "1", "--resume", "--out", str(out)], capsys)
    assert got == 0 and "(0 now, 1 resumed)" in stdout, err
