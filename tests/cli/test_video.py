"""``resilient report LOG --video FILE``: the frames show the attacks, flags, protocols and time of the log.

The frames are read back from the GIF and looked at where the robots are
(:func:`resilient.report.video.pixel_position`): a ring of the attack's colour
only while a window is open on the robot, a pennant of the flag's colour only
while its flag is up, the protocol's fill, a clock that moves; a robot never
attacked nor flagged shows none of these colours (the negative control).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from resilient.cli.main import main
from resilient.method.constants import KIND_DECEPTION, KIND_DOS
from resilient.method.log_writer import LogRecorder
from resilient.method.supervisor import P0, P1, P2_FOLLOWER, P2_LEADER
from resilient.report import video
from resilient.report.log_reader import load_log

DT = 0.033
STEPS = 91  # 3 s
STRIDE = 3  # frames at t = 0.099 i s
#: Robots standing still far apart: 0 is never attacked nor flagged (the negative control).
X0 = np.array([[-1.0, 0.5], [0.0, -0.3], [1.0, 0.4]])
DECEPTION = (1, 1.0, 2.0)  # robot, start s, end s
DOS_START = 1.5  # robot 2, to the end
FLAG_1 = (1.2, 2.3)  # robot 1 flagged deception
FLAG_2 = 1.8  # robot 2 flagged DoS from here on


def _synthetic_log(path: Path) -> Path:
    rec = LogRecorder(3, DT)
    for k in range(STEPS):
        t = k * DT
        flag = np.zeros(3, np.int8)
        mode = np.full(3, P0, np.int8)
        if FLAG_1[0] <= t < FLAG_1[1]:
            flag[1], mode[1] = KIND_DECEPTION, P1
        if t >= FLAG_2:
            flag[2], mode[2], mode[0] = KIND_DOS, P2_FOLLOWER, P2_LEADER
        rec.record(poses=np.concatenate([X0, np.zeros((3, 1))], axis=1), x=X0, y=X0, x_hat=X0 + 0.01,
                   residual=np.zeros((3, 2)), u=np.zeros((3, 2)), stale=np.zeros(3, bool), cusum=np.zeros(3),
                   bernoulli=np.zeros(3), doa=np.zeros(3), alarm_deception=flag == KIND_DECEPTION,
                   alarm_dos=flag == KIND_DOS, flag=flag, mode=mode, phi=np.zeros(3))
    return rec.save(path, meta={"scenario": "video test", "seed": 0, "defence": "switching"},
                    config={}, schedule={"attacks": []}, thresholds={"cusum": 5.0, "bernoulli": 4.0, "doa": 3.0},
                    attack_windows=[(DECEPTION[0], KIND_DECEPTION, DECEPTION[1], DECEPTION[2]),
                                    (2, KIND_DOS, DOS_START, None)])


def _frames(path: Path) -> list[np.ndarray]:
    from PIL import Image, ImageSequence

    with Image.open(path) as gif:
        return [np.asarray(frame.convert("RGB")).astype(int) for frame in ImageSequence.Iterator(gif)]


def _red(rgb: np.ndarray) -> np.ndarray:
    return (rgb[..., 0] > 170) & (rgb[..., 1] < 90) & (rgb[..., 2] < 90)


def _blue(rgb: np.ndarray) -> np.ndarray:
    return (rgb[..., 2] > 140) & (rgb[..., 0] < 90) & (rgb[..., 1] > 90) & (rgb[..., 1] < 150)


def _yellow(rgb: np.ndarray) -> np.ndarray:  # P1's fill
    return (rgb[..., 0] > 230) & (rgb[..., 1] > 190) & (rgb[..., 2] < 90)


class _Geometry:
    """Pixel masks around a robot, from the video's own mapping of the arena to pixels."""

    def __init__(self, shape: tuple[int, ...]) -> None:
        origin, unit = video.pixel_position([[0.0, 0.0], [1.0, 0.0]])
        self.px_per_m = float(unit[0] - origin[0])
        rows, cols = np.mgrid[0 : shape[0], 0 : shape[1]]
        self.rows, self.cols = rows + 0.5, cols + 0.5

    def _distance_m(self, xy) -> tuple[np.ndarray, np.ndarray]:
        col, row = video.pixel_position(xy)
        return (self.cols - col) / self.px_per_m, (self.rows - row) / self.px_per_m

    def ring(self, xy) -> np.ndarray:
        """Where a ring (0.21 or 0.26 m across) is drawn, its left half (the pennant sits to the upper right)."""
        dx, dy = self._distance_m(xy)
        r = np.hypot(dx, dy)
        return (r > 0.08) & (r < 0.16) & (dx < 0)

    def pennant(self, xy) -> np.ndarray:
        dx, dy = self._distance_m(np.asarray(xy) + [0.115, 0.115])
        return np.hypot(dx, dy) < 0.015

    def body(self, xy) -> np.ndarray:
        dx, dy = self._distance_m(xy)
        return np.hypot(dx, dy) < 0.04


@pytest.fixture(scope="module")
def gif(tmp_path_factory) -> tuple[Path, list[np.ndarray], np.ndarray]:
    folder = tmp_path_factory.mktemp("video")
    log_path = _synthetic_log(folder / "short_log.npz")
    info = video.write_video(load_log(log_path), folder / "short.gif", stride=STRIDE)
    times = video.frame_steps(STEPS, STRIDE) * DT
    assert info.frames == times.size and info.size_px == (960, 500)
    assert info.duration_s == pytest.approx(times.size / video.DEFAULT_FPS)
    return folder / "short.gif", _frames(folder / "short.gif"), times


def test_one_frame_per_stride_at_the_given_rate(gif):
    from PIL import Image

    path, frames, times = gif
    assert len(frames) == times.size == 31 and frames[0].shape == (500, 960, 3)
    assert list(video.frame_steps(10, 4)) == [0, 4, 8, 9] and list(video.frame_steps(9, 4)) == [0, 4, 8]
    with Image.open(path) as im:
        assert im.info["duration"] == 100 and im.info["loop"] == 0  # 10 fps, looping


def test_attack_rings_show_only_while_the_attack_is_open(gif):
    _, frames, times = gif
    geo = _Geometry(frames[0].shape)
    deceived, jammed = geo.ring(X0[1]), geo.ring(X0[2])
    for frame, t in zip(frames, times, strict=True):
        red, blue = _red(frame), _blue(frame)
        in_deception = DECEPTION[1] <= t < DECEPTION[2]
        assert (red[deceived].sum() > 30) == in_deception, t
        assert (blue[jammed].sum() > 30) == (t >= DOS_START), t
        assert not blue[deceived].any() and not red[jammed].any(), t  # the colour says the kind


def test_flag_pennants_show_only_while_the_flag_is_up(gif):
    _, frames, times = gif
    geo = _Geometry(frames[0].shape)
    pennant_1, pennant_2 = geo.pennant(X0[1]), geo.pennant(X0[2])
    for frame, t in zip(frames, times, strict=True):
        assert (_red(frame)[pennant_1].mean() > 0.5) == (FLAG_1[0] <= t < FLAG_1[1]), t
        assert (_blue(frame)[pennant_2].mean() > 0.5) == (t >= FLAG_2), t


def test_the_protocol_shows_in_the_robots_fill(gif):
    _, frames, times = gif
    geo = _Geometry(frames[0].shape)
    body = geo.body(X0[1])
    for frame, t in zip(frames, times, strict=True):
        assert (_yellow(frame)[body].sum() > 20) == (FLAG_1[0] <= t < FLAG_1[1]), t  # P1 while flagged


def test_a_robot_never_attacked_nor_flagged_shows_no_attack_colour(gif):
    _, frames, _ = gif
    geo = _Geometry(frames[0].shape)
    around = geo.ring(X0[0]) | geo.pennant(X0[0]) | geo.body(X0[0])
    for frame in frames:
        assert not (_red(frame) | _blue(frame))[around].any()
    # ... while the frames do hold both colours elsewhere (the masks look where the marks are drawn)
    assert _red(frames[15]).sum() > 100 and _blue(frames[-1]).sum() > 100


def test_the_clock_moves(gif):
    _, frames, _ = gif
    clock = (slice(20, 48), slice(0, 200))  # "t =  0.00 s" under the title, top left
    for before, after in zip(frames, frames[1:], strict=False):
        assert (before[clock] != after[clock]).any()
    assert (frames[0][clock] < 100).any()  # dark text is there


def test_the_same_log_gives_the_same_bytes(tmp_path, gif):
    path, _, _ = gif
    log = load_log(path.with_name("short_log.npz"))
    again = video.write_video(log, tmp_path / "again.gif", stride=STRIDE)
    assert again.path.read_bytes() == path.read_bytes()
    plain = video.write_video(log, tmp_path / "plain.gif", stride=30, fps=2.5, estimates=False)
    assert plain.frames == 4 and len(_frames(plain.path)) == 4  # steps 0, 30, 60 and the last, 90


def test_bad_arguments_are_refused_naming_them(tmp_path, gif):
    path, _, _ = gif
    log = load_log(path.with_name("short_log.npz"))
    with pytest.raises(ValueError, match=r"'\.avi'"):
        video.write_video(log, tmp_path / "x.avi")
    with pytest.raises(ValueError, match="no suffix"):
        video.check_video_path(tmp_path / "x")
    for kwargs, name in (({"fps": 0}, "fps"), ({"fps": 60}, "fps"), ({"stride": 0}, "stride"), ({"dpi": 5}, "dpi")):
        with pytest.raises(ValueError, match=name):
            video.write_video(log, tmp_path / "x.gif", **kwargs)
    with pytest.raises(TypeError, match="log"):
        video.write_video(str(path), tmp_path / "x.gif")
    assert not (tmp_path / "x.gif").exists()


def test_mp4_without_ffmpeg_fails_naming_the_suffix(tmp_path, monkeypatch):
    from matplotlib import animation

    monkeypatch.setattr(animation.writers, "is_available", lambda name: False)
    with pytest.raises(ValueError, match=r"'\.mp4'.*ffmpeg"):
        video.check_video_path(tmp_path / "x.mp4")


def test_mp4_with_ffmpeg(tmp_path, gif):
    from matplotlib import animation

    if not animation.writers.is_available("ffmpeg"):
        pytest.skip("no ffmpeg on this machine")
    path, _, _ = gif
    info = video.write_video(load_log(path.with_name("short_log.npz")), tmp_path / "short.mp4", stride=STRIDE)
    assert info.path.stat().st_size > 1000 and info.frames == 31


# --------------------------------------------------------------------------- the command line


def test_report_cli_writes_the_video_of_a_dry_run_log(tmp_path, capsys):
    """A short dry run of the deception experiment: its robot 0 is ringed red after the 3 s onset, not before."""
    from resilient.run import dry_run as runner

    script = Path(__file__).resolve().parents[2] / "experiments" / "deception.py"
    opts = runner.RunOptions(echo=False, figures=False, timeout_s=300.0, env=(("RESILIENT_DURATION_S", "4"),))
    result = runner.run_script(script, tmp_path / "run", opts)
    assert result.returncode == 0
    log_path = tmp_path / "run" / "deception_log.npz"
    target = tmp_path / "videos" / "deception.gif"
    assert main(["report", str(log_path), "-o", str(tmp_path / "figs"), "--format", "png", "--video", str(target),
                 "--stride", "10", "--fps", "5"]) == 0
    out = capsys.readouterr().out
    log = load_log(log_path)
    steps = video.frame_steps(log.n_steps, 10)
    assert f"video: {target} ({steps.size} frames, {steps.size / 5:.1f} s at 5 fps, 960 x 500 px)" in out
    frames = _frames(target)
    assert len(frames) == steps.size
    geo = _Geometry(frames[0].shape)
    onset = log.windows_of(0)[0, 1]
    x = np.asarray(log["x"])
    for frame, k in zip(frames, steps, strict=True):
        t = k * log.dt
        if t < onset - 0.05 or t > onset + 0.05:
            assert (_red(frame)[geo.ring(x[k, 0])].sum() > 30) == (t > onset), t


def test_report_cli_json_names_the_video(tmp_path, capsys, gif):
    path, _, _ = gif
    target = tmp_path / "clip.gif"
    argv = ["report", str(path.with_name("short_log.npz")), "-o", str(tmp_path), "--format", "png", "--json",
            "--video", str(target), "--stride", "45", "--no-estimates"]
    assert main(argv) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc[0]["video"] == str(target) and len(_frames(target)) == 3  # steps 0, 45, 90


@pytest.mark.parametrize(
    "extra, words",
    [
        (["--video", "{d}/clip.avi"], ["--video", "clip.avi", "'.avi'", ".gif or .mp4"]),
        (["--video", "{d}/clip"], ["--video", "no suffix"]),
        (["--video", "{d}"], ["--video", "is a folder"]),
        (["--fps", "5"], ["--fps", "only", "--video"]),
        (["--stride", "2"], ["--stride", "only", "--video"]),
        (["--video", "{d}/clip.gif", "--stride", "0"], ["--stride", ">= 1"]),
        (["--video", "{d}/clip.gif", "--fps", "fast"], ["--fps", "'fast'"]),
    ],
)
def test_report_cli_refuses_bad_video_options_naming_them(tmp_path, capsys, gif, extra, words):
    path, _, _ = gif
    argv = ["report", str(path.with_name("short_log.npz")), "-o", str(tmp_path / "figs")]
    argv += [w.format(d=tmp_path) for w in extra]
    try:
        status = main(argv)
    except SystemExit as exc:
        status = int(exc.code or 0)
    err = capsys.readouterr().err
    assert status == 2 and "Traceback" not in err
    for w in words:
        assert w in err, (w, err)
    assert not (tmp_path / "figs").exists()  # refused before drawing anything


def test_report_cli_mp4_without_ffmpeg_and_folders_of_several_logs(tmp_path, capsys, monkeypatch, gif):
    import shutil

    from matplotlib import animation

    path, _, _ = gif
    monkeypatch.setattr(animation.writers, "is_available", lambda name: False)
    assert main(["report", str(path.with_name("short_log.npz")), "--video", str(tmp_path / "clip.mp4")]) == 2
    assert "'.mp4'" in capsys.readouterr().err
    for name in ("a_log.npz", "b_log.npz"):
        shutil.copy(path.with_name("short_log.npz"), tmp_path / name)
    assert main(["report", str(tmp_path), "--video", str(tmp_path / "clip.gif")]) == 2
    assert "holds 2 logs" in capsys.readouterr().err


def test_report_help_states_the_video_defaults(capsys):
    with pytest.raises(SystemExit):
        main(["report", "--help"])
    help_text = " ".join(capsys.readouterr().out.split())
    assert f"(default {video.DEFAULT_FPS:g})" in help_text and f"(default {video.DEFAULT_STRIDE}:" in help_text
    assert f"within {video.MAX_DEFAULT_FRAMES} frames" in help_text


def test_long_logs_get_a_longer_default_stride():
    assert video.default_stride(1818) == video.DEFAULT_STRIDE  # 60 s: 304 frames
    for steps in (3637, 27273):  # 2 min and 15 min (the testbed's longest run)
        n = video.frame_steps(steps, video.default_stride(steps)).size
        assert 0.8 * video.MAX_DEFAULT_FRAMES < n <= video.MAX_DEFAULT_FRAMES, (steps, n)
    assert video.default_stride(27273) == 46
