"""`resilient run` and `resilient report`: the runner's contract and the summary/figures from a log."""

from __future__ import annotations

import json
import textwrap
from pathlib import Path

import numpy as np
import pytest
from _cli_helpers import make_log

from resilient.cli.main import main
from resilient.report import figures as report
from resilient.report import log_reader
from resilient.run import dry_run as runner


def _script(folder: Path, body: str, name: str = "plain.py") -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / name
    path.write_text(textwrap.dedent(body))
    return path


def _two_robot_script(folder: Path, steps: int, velocities: str, show_figure: bool = False) -> Path:
    """A testbed-style script: two robots, ``steps`` steps at the constant ``velocities`` (a 2 x 2 expression)."""
    return _script(
        folder,
        f"""\
        import numpy as np
        import rps.robotarium as robotarium
        r = robotarium.Robotarium(number_of_robots=2, show_figure={show_figure}, sim_in_real_time=True,
                                  skip_initialization=True,
                                  initial_conditions=np.array([[-0.5, 0.5], [0.0, 0.0], [0.0, 0.0]]))
        for _ in range({steps}):
            r.get_poses()
            r.set_velocities(np.arange(2), {velocities})
            r.step()
        r.debug()
        """,
    )


def test_runs_like_python_script_with_out_dir_as_cwd(tmp_path: Path) -> None:
    src = tmp_path / "src"
    _script(src, "VALUE = 41\n", "companion.py")
    script = _script(
        src,
        """\
        import os, sys
        import companion
        assert __name__ == "__main__"
        print("argv0", os.path.basename(sys.argv[0]), "path0", sys.path[0])
        e = os.environ
        print("seed", e.get("RESILIENT_SEED"), "headless", e.get("RPS_HEADLESS"), "realtime", e.get("RPS_REALTIME"))
        open("written.txt", "w").write(str(companion.VALUE + 1))
        """,
    )
    out = tmp_path / "out"
    result = runner.run_script(script, out, runner.RunOptions(seed=5, echo=False))
    assert result.returncode == 0 and not result.timed_out
    assert (out / "written.txt").read_text() == "42"
    text = (out / runner.STDOUT_FILE).read_text()
    assert f"argv0 plain.py path0 {src}" in text
    assert "seed 5 headless 1 realtime 0" in text
    s = runner.summarize(result)
    assert s["verdict"] is None and s["log"] is None and s["returncode"] == 0 and s["wall_time_s"] > 0


def test_exception_and_exit_status_are_reported(tmp_path: Path) -> None:
    script = _script(tmp_path, "x = 1\nraise ValueError('bad value')\n")
    s = runner.summarize(runner.run_script(script, tmp_path / "o1", runner.RunOptions(echo=False)))
    assert s["returncode"] == 1 and s["exception"] == "ValueError: bad value" and s["exception_line"] == 2
    script = _script(tmp_path, "import sys\nsys.exit(7)\n", "exit.py")
    assert runner.run_script(script, tmp_path / "o2", runner.RunOptions(echo=False)).returncode == 7


def test_wall_clock_timeout_kills_the_script(tmp_path: Path) -> None:
    script = _script(tmp_path, "import time\ntime.sleep(60)\n")
    result = runner.run_script(script, tmp_path / "o", runner.RunOptions(echo=False, timeout_s=1.5))
    assert result.timed_out and result.returncode != 0 and result.wall_time_s < 30


def test_default_out_dir_is_fresh(tmp_path: Path) -> None:
    a = runner.default_out_dir("experiments/deception.py", tmp_path)
    a.mkdir()
    b = runner.default_out_dir("experiments/deception.py", tmp_path)
    assert a.name.startswith("deception-") and b != a and not b.exists()


@pytest.mark.parametrize(
    "kwargs, name",
    [
        ({"seed": -1}, "seed"),
        ({"timeout_s": 0.0}, "timeout_s"),
        ({"realtime": 1}, "realtime"),
        ({"env": (("A", 1),)}, "env"),
    ],
)
def test_run_options_refuse_bad_values(kwargs: dict, name: str) -> None:
    with pytest.raises((TypeError, ValueError), match=rf"^{name}"):
        runner.RunOptions(**kwargs)


def test_summarize_log_consensus_detections_false_alarms(synthetic_log: Path) -> None:
    s = report.summarize_log(log_reader.load_log(synthetic_log))
    assert s["consensus"] is True and s["consensus_criterion"] == "centroid"
    # Robots move linearly to the centroid in 5 s; the farthest starts d0 from it.
    x0 = np.array([[-0.5, 0.0], [0.5, 0.0], [0.0, 0.5]])
    d0 = np.linalg.norm(x0 - x0.mean(axis=0), axis=1).max()
    assert s["time_to_consensus_s"] == pytest.approx(np.ceil(5.0 * (1 - 0.4 / d0) / 0.033) * 0.033, abs=1e-6)
    assert s["attacked"] == [1, 2]
    (d1,) = s["detections"]["1"]
    assert d1 == {
        "type": "deception",
        "onset_s": 2.0,
        "detected_type": "deception",
        "correct": True,
        "delay_s": pytest.approx(1.0, abs=0.034),
    }
    (d2,) = s["detections"]["2"]
    # First flagged with the wrong type at 5 s, the right one at 6 s.
    assert (
        d2["detected_type"] == "deception" and d2["correct"] is False and d2["delay_s"] == pytest.approx(2.0, abs=0.034)
    )
    assert s["all_detected_correctly"] is False
    assert s["false_alarms"] == 1  # robot 0's DoS flag at 1 s


def test_summarize_log_without_consensus(tmp_path: Path) -> None:
    s = report.summarize_log(log_reader.load_log(make_log(tmp_path / "apart.npz", converge=False)))
    assert s["consensus"] is False and s["time_to_consensus_s"] is None
    x0 = np.array([[-0.5, 0.0], [0.5, 0.0], [0.0, 0.5]])
    assert s["max_centroid_distance_final_m"] == pytest.approx(
        np.linalg.norm(x0 - x0.mean(axis=0), axis=1).max(), abs=1e-4
    )


def test_report_cli_draws_png_and_pdf(tmp_path: Path, synthetic_log: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["report", str(synthetic_log.parent), "-o", str(tmp_path / "figs"), "--json"]) == 0
    (entry,) = json.loads(capsys.readouterr().out)
    figs = [Path(f) for f in entry["figures"]]
    names = {f.name for f in figs}
    for panel in ("a_trajectories", "b_detection", "c_phi", "d_modes"):
        assert {f"synthetic_log_{panel}.png", f"synthetic_log_{panel}.pdf"} <= names
    for f in figs:
        head = f.read_bytes()[:8]
        assert head.startswith(b"\x89PNG") or head.startswith(b"%PDF")
    assert entry["summary"]["consensus"] is True


def test_every_format_of_a_panel_has_one_layout_with_nothing_outside_the_figure(
    tmp_path: Path, synthetic_log: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    seen: dict[int, list] = {}
    real = Figure.savefig

    def recording(self, fname, *args, **kwargs):  # type: ignore[no-untyped-def]
        out = real(self, fname, *args, **kwargs)
        renderer = FigureCanvasAgg(self).get_renderer()
        fig_box = self.bbox
        for artist in [*self.axes, *self.legends]:
            box = artist.get_tightbbox(renderer)
            assert box.x0 >= fig_box.x0 - 1 and box.y0 >= fig_box.y0 - 1, (Path(fname).name, artist)
            assert box.x1 <= fig_box.x1 + 1 and box.y1 <= fig_box.y1 + 1, (Path(fname).name, artist)
        seen.setdefault(id(self), []).append((Path(fname).suffix, [a.get_position().bounds for a in self.axes]))
        return out

    monkeypatch.setattr(Figure, "savefig", recording)
    paths = report.draw_all(log_reader.load_log(synthetic_log), tmp_path)
    assert len(paths) == 8 and len(seen) == 4
    for saves in seen.values():
        assert [suffix for suffix, _ in saves] == [".png", ".pdf"]
        assert saves[0][1] == saves[1][1]  # the PDF is laid out as the PNG was


def test_report_cli_refuses_a_folder_without_logs(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["report", str(tmp_path)]) == 1
    assert "no resilient log" in capsys.readouterr().err


def test_run_cli_writes_summary_for_a_rps_script(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    script = _two_robot_script(tmp_path / "src", steps=30, velocities="np.zeros((2, 2))", show_figure=True)
    out = tmp_path / "run"
    assert main(["run", str(script), "--out", str(out), "--quiet"]) == 0
    s = json.loads((out / runner.SUMMARY_FILE).read_text())
    for key in ("script", "n_robots", "steps", "sim_time_s", "wall_time_s", "verdict", "errors"):
        assert key in s
    assert s["n_robots"] == 2 and s["steps"] == 30 and s["verdict"] == "ok" and s["log"] is None
    assert s["sim_time_s"] == pytest.approx(30 * 0.033)
    assert set(s["errors"]) == {"robots_too_close", "robots_outside_boundaries", "exceeded_actuator_limits"}
    assert "summary:" in capsys.readouterr().out


@pytest.mark.parametrize("name", ["clip.gif", "clip.mp4"])
def test_run_cli_records_a_video(tmp_path: Path, name: str) -> None:
    """``--video`` records the run headless; without ffmpeg an ``.mp4`` request becomes a GIF (rps warns)."""
    from matplotlib import animation
    from PIL import Image

    script = _two_robot_script(tmp_path / "src", steps=40, velocities="np.array([[0.1, 0.1], [0.5, -0.5]])")
    out, video = tmp_path / "run", tmp_path / "videos" / name
    assert main(["run", str(script), "--out", str(out), "--quiet", "--video", str(video)]) == 0
    s = json.loads((out / runner.SUMMARY_FILE).read_text())
    expected = (
        video if video.suffix == ".gif" or animation.writers.is_available("ffmpeg") else video.with_suffix(".gif")
    )
    assert s["video"] == str(expected.resolve()) and s["verdict"] == "ok"
    if expected.suffix == ".gif":
        with Image.open(expected) as gif:
            assert gif.n_frames > 1  # the robots move: several distinct frames
    else:
        assert expected.stat().st_size > 1000


def test_run_cli_honours_rps_video_around_it(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                            capsys: pytest.CaptureFixture[str]) -> None:
    """``RPS_VIDEO=clip.gif resilient run ...``: recorded, relative to the user's folder (not --out), and named."""
    from PIL import Image

    script = _two_robot_script(tmp_path / "src", steps=40, velocities="np.array([[0.1, 0.1], [0.5, -0.5]])")
    user = tmp_path / "user"
    user.mkdir()
    monkeypatch.chdir(user)
    monkeypatch.setenv("RPS_VIDEO", "videos/clip.gif")
    assert main(["run", str(script), "--out", str(tmp_path / "run"), "--quiet"]) == 0
    video = user / "videos" / "clip.gif"
    s = json.loads((tmp_path / "run" / runner.SUMMARY_FILE).read_text())
    assert s["video"] == str(video.resolve()) and f"video: {video.resolve()}" in capsys.readouterr().out
    with Image.open(video) as gif:
        assert gif.n_frames > 1
    assert not list((tmp_path / "run").glob("**/*.gif"))  # not beside the script's files in --out


def test_run_cli_video_option_wins_over_rps_video(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    script = _two_robot_script(tmp_path / "src", steps=10, velocities="np.zeros((2, 2))")
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("RPS_VIDEO", "from_env.gif")
    assert main(["run", str(script), "--out", "run", "--quiet", "--video", "from_option.gif"]) == 0
    assert (tmp_path / "from_option.gif").is_file() and not (tmp_path / "from_env.gif").exists()
    s = json.loads((tmp_path / "run" / runner.SUMMARY_FILE).read_text())
    assert s["video"] == str((tmp_path / "from_option.gif").resolve())


@pytest.mark.parametrize("source", ["env", "option"])
def test_run_cli_refuses_a_video_suffix_naming_its_source(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                                         capsys: pytest.CaptureFixture[str], source: str) -> None:
    script = _script(tmp_path / "src", "print('never run')\n")
    argv = ["run", str(script), "--out", str(tmp_path / "run"), "--quiet"]
    if source == "env":
        monkeypatch.setenv("RPS_VIDEO", "clip.avi")
    else:
        argv += ["--video", "clip.avi"]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert ("RPS_VIDEO=clip.avi" if source == "env" else "--video clip.avi") in err
    assert "'.avi'" in err and ".mp4 or .gif" in err and not (tmp_path / "run").exists()


def test_run_script_leaves_the_callers_rps_video_alone(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """The library records only what ``RunOptions.video`` asks (``resilient check``'s dry run records nothing)."""
    script = _two_robot_script(tmp_path / "src", steps=10, velocities="np.zeros((2, 2))")
    monkeypatch.setenv("RPS_VIDEO", str(tmp_path / "unwanted.gif"))
    result = runner.run_script(script, tmp_path / "run", runner.RunOptions(echo=False))
    assert result.returncode == 0 and result.video is None and not (tmp_path / "unwanted.gif").exists()


def test_run_summary_has_no_video_unless_asked(tmp_path: Path) -> None:
    script = _script(tmp_path / "src", "print('no robots')\n")
    result = runner.run_script(script, tmp_path / "run", runner.RunOptions(echo=False))
    assert result.video is None and runner.summarize(result)["video"] is None


def test_run_survives_a_closed_stdout(tmp_path: Path) -> None:
    """``resilient run ... | head``: the script still runs to the end, the summary is written, no traceback."""
    import subprocess
    import sys

    script = _script(
        tmp_path / "src", "for i in range(20000):\n    print('line', i)\nopen('done.txt', 'w').write('yes')\n"
    )
    out = tmp_path / "run"
    proc = subprocess.Popen(
        [sys.executable, "-m", "resilient.cli.main", "run", str(script), "--out", str(out)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
    )
    proc.stdout.read(10)
    proc.stdout.close()
    with proc.stderr:
        err = proc.stderr.read().decode()
    assert proc.wait(timeout=120) == 141
    assert "Traceback" not in err
    assert (out / "done.txt").read_text() == "yes"
    assert json.loads((out / runner.SUMMARY_FILE).read_text())["returncode"] == 0


def test_run_summary_says_whether_the_start_up_was_computed_or_restored(tmp_path: Path) -> None:
    """rps's start-up cache on (a folder of this test): the first run drives, the second restores; both say so."""
    from resilient.run.words import run_in_words

    script = _script(
        tmp_path / "src",
        """\
        import random
        import numpy as np
        import rps.robotarium as robotarium
        np.random.seed(4); random.seed(4)
        r = robotarium.Robotarium(number_of_robots=1, show_figure=False, sim_in_real_time=True,
                                  initial_conditions=np.array([[0.2], [0.1], [0.5]]))
        for _ in range(5):
            r.get_poses()
            r.step()
        r.debug()
        """,
    )
    env = (("RPS_STARTUP_CACHE", "1"), ("RPS_CACHE_DIR", str(tmp_path / "cache")))
    summaries = [
        runner.summarize(runner.run_script(script, tmp_path / f"run{i}", runner.RunOptions(echo=False, env=env)))
        for i in range(2)
    ]
    assert [s["startup"]["source"] for s in summaries] == ["computed", "restored"]
    assert summaries[0]["startup"]["steps"] == summaries[1]["startup"]["steps"] > 100
    assert summaries[0]["verdict"] == summaries[1]["verdict"] == "ok"
    words = [run_in_words(s) for s in summaries]
    assert "start-up drive computed (" in words[0] and "start-up drive restored from the start-up cache (" in words[1]
    assert all("None" not in w for w in words)


def test_start_up_in_words_without_a_drive_or_a_report() -> None:
    from resilient.run.words import run_in_words, startup_in_words

    assert startup_in_words({"startup": {"source": "skipped", "steps": 0}}) == "no start-up drive (skip_initialization)"
    assert startup_in_words({"startup": None}) == startup_in_words({}) == ""
    assert startup_in_words({"startup": {"source": "computed", "steps": None, "wall_time_s": None}}) == (
        "start-up drive computed"
    )
    assert "start-up" not in run_in_words({"script": "s.py", "returncode": 0, "startup": None})
