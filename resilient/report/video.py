"""A video drawn from an experiment's log: ``resilient report LOG --video FILE``.

rps's own video (``resilient run --video``) shows the arena as the testbed
does, robots only. This one is drawn from the log (:mod:`resilient.method.log_writer`),
so a log brought back from the testbed gets one too, and each frame shows what
a viewer needs to follow the run:

- the time, and how many robots are within the consensus distance of the centroid;
- the arena boundary and a 0.5 m scale bar;
- each robot's true position (the single-integrator point ``x``), its index,
  and the protocol it runs by marker shape and fill (P0 circle, P1 diamond,
  P2 leader triangle up, P2 follower triangle down, W-MSR square);
- its Kalman estimate ``x_hat`` (a grey cross joined to the robot; optional);
- a ring on each robot under attack at that time (red deception, blue DoS:
  the attack windows of the log, as :func:`resilient.method.metrics.open_kinds_from_windows`
  turns them into steps);
- a pennant beside each robot whose own detector flags it (red deception,
  blue DoS);
- the criterion's circle around the centroid of the true positions (0.4 m
  up to N = 8, the reachable radius of larger teams), and a short
  trail of each robot's last seconds;
- a legend and, up to 12 robots, a status table (robot, protocol, attack, flag).

Frames are every ``stride``-th control step (and the last one), played at
``fps`` frames per second: the defaults (:data:`DEFAULT_STRIDE` = 6 steps,
0.198 s of the run per frame, at :data:`DEFAULT_FPS` = 10) play a run at
about twice real time, so a 60 s log makes a 30 s video of 304 frames. A log
longer than 2 minutes gets the stride that keeps it within
:data:`MAX_DEFAULT_FRAMES` frames (:func:`default_stride`; the testbed's
longest run, 900 s, plays in 60 s), unless a stride is given.

The writer follows the file's suffix (:data:`VIDEO_SUFFIXES`): ``.gif`` through
Pillow, each frame mapped without dithering onto one fixed palette (the
drawing's colours and their blends), so files are small and the same log
always gives the same bytes; ``.mp4`` through matplotlib's ffmpeg writer
(H.264, yuv420p) when ffmpeg is available. Drawing is headless (an Agg
canvas, no pyplot state) and matplotlib is imported only when a video is
made.
"""

from __future__ import annotations

import dataclasses
import math
import os
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from resilient.method.constants import KIND_DECEPTION, KIND_DOS
from resilient.method.supervisor import MODE_NAMES, P0, P1, P2_FOLLOWER, P2_LEADER, WMSR
from resilient.method.validation import check_int, check_real

from .figures import ARENA_BOUNDARIES, KIND_COLORS, consensus_distance_of
from .log_reader import Log

if TYPE_CHECKING:  # pragma: no cover
    from matplotlib.figure import Figure

__all__ = [
    "VIDEO_SUFFIXES",
    "DEFAULT_FPS",
    "DEFAULT_STRIDE",
    "MAX_DEFAULT_FRAMES",
    "DEFAULT_DPI",
    "VideoInfo",
    "check_video_path",
    "default_stride",
    "frame_steps",
    "pixel_position",
    "write_video",
]

#: Video file suffixes and what writes them.
VIDEO_SUFFIXES = {".gif": "Pillow (always available)", ".mp4": "matplotlib's ffmpeg writer (needs ffmpeg)"}
#: Frames per second of the video.
DEFAULT_FPS = 10.0
#: Control steps of the log per frame (6 x 0.033 s: about twice real time at 10 fps).
DEFAULT_STRIDE = 6
#: Frames at most with the default stride (a longer log gets a longer stride: :func:`default_stride`).
MAX_DEFAULT_FRAMES = 600
#: Resolution: 100 dpi gives 960 x 500 pixel frames.
DEFAULT_DPI = 100

#: Protocol -> (marker, fill colour). Light fills: the robot's index stays readable, and no
#: fill is near the red and blue of the attacks and flags.
_MODE_STYLE = {
    P0: ("o", "#e0e0e0"),
    P1: ("D", "#ffd92f"),
    P2_LEADER: ("^", "#a6d854"),
    P2_FOLLOWER: ("v", "#8dd3c7"),
    WMSR: ("s", "#bebada"),
}
_KIND_SHORT = {0: "-", KIND_DECEPTION: "deception", KIND_DOS: "DoS", KIND_DECEPTION | KIND_DOS: "both"}
_ROBOT_M = 0.12  # marker size of a robot (m), about the robot's 0.11 m
_RING_M = {KIND_DECEPTION: 0.21, KIND_DOS: 0.26}  # ring diameters (m): both show if both kinds are open
_FLAG_OFFSET_M = np.array([0.115, 0.115])  # the pennant sits up and to the right of its robot
_FLAG_M = 0.085
_TRAIL_S = 3.0
_ESTIMATE_GREY, _TRAIL_GREY, _ARENA_GREY = "0.35", "0.8", "0.55"
_MARGIN_M = 0.1
_FIG_IN = (9.6, 5.0)  # the frame, inches
_AXES_IN = (0.1, 0.16, 6.8, 4.4)  # the arena's axes: left, bottom, width, height (inches, from the bottom left)
_TABLE_ROBOTS = 12  # the status table is drawn up to this many robots


@dataclasses.dataclass(frozen=True)
class VideoInfo:
    """A video written by :func:`write_video`.

    Attributes
    ----------
    path : pathlib.Path
        The file.
    frames : int
        Frames drawn.
    fps : float
        Frames per second.
    stride : int
        Control steps of the log per frame.
    duration_s : float
        Playing time, ``frames / fps`` (s).
    size_px : (int, int)
        Frame width and height (pixels).
    """

    path: Path
    frames: int
    fps: float
    stride: int
    duration_s: float
    size_px: tuple[int, int]


def check_video_path(path: str | os.PathLike[str]) -> Path:
    """Check that a video can be written to ``path`` by its suffix; return it as a Path.

    Parameters
    ----------
    path : path-like
        The video file to write (``.gif``, or ``.mp4`` with ffmpeg; any case).

    Returns
    -------
    pathlib.Path

    Raises
    ------
    ValueError
        The suffix is not one of :data:`VIDEO_SUFFIXES` (the suffix named), or it is
        ``.mp4`` and matplotlib finds no ffmpeg.
    """
    out = Path(path)
    suffix = out.suffix.lower()
    if suffix not in VIDEO_SUFFIXES:
        got = repr(out.suffix) if out.suffix else "no suffix"
        raise ValueError(
            f"path: {out}: a video file name ends in {' or '.join(VIDEO_SUFFIXES)} (the writer follows the suffix), "
            f"got {got}"
        )
    if suffix == ".mp4":
        from matplotlib import animation

        if not animation.writers.is_available("ffmpeg"):
            raise ValueError(
                f"path: {out}: an '.mp4' video needs ffmpeg, which matplotlib does not find (install ffmpeg or set "
                "rcParams['animation.ffmpeg_path']); a '.gif' needs nothing more"
            )
    return out


def default_stride(n_steps: int) -> int:
    """The default stride for a log of ``n_steps`` steps: :data:`DEFAULT_STRIDE`, or more for a long log.

    Parameters
    ----------
    n_steps : int
        Control steps of the log (>= 1).

    Returns
    -------
    int
        Steps per frame: 6 up to 3,594 steps (118.6 s), then the least stride that keeps the
        video within :data:`MAX_DEFAULT_FRAMES` frames (46 for the 27,273 steps of a 900 s run).
    """
    n_steps = check_int("n_steps", n_steps, low=1)
    return max(DEFAULT_STRIDE, math.ceil(n_steps / (MAX_DEFAULT_FRAMES - 1)))


def frame_steps(n_steps: int, stride: int = DEFAULT_STRIDE) -> np.ndarray:
    """Steps of a log of ``n_steps`` steps that become frames: every ``stride``-th from 0, and the last.

    Parameters
    ----------
    n_steps : int
        Control steps of the log (>= 1).
    stride : int
        Steps per frame (>= 1).

    Returns
    -------
    numpy.ndarray of int, shape (F,)
    """
    n_steps = check_int("n_steps", n_steps, low=1)
    stride = check_int("stride", stride, low=1)
    steps = np.arange(0, n_steps, stride)
    return steps if steps[-1] == n_steps - 1 else np.append(steps, n_steps - 1)


def _pixels(dpi: int) -> tuple[int, int]:
    """Frame width and height (pixels), even (as H.264's yuv420p needs)."""
    return 2 * math.ceil(_FIG_IN[0] * dpi / 2), 2 * math.ceil(_FIG_IN[1] * dpi / 2)


def _layout(dpi: int) -> tuple[Figure, Any]:
    """A frame's figure on its Agg canvas and the arena's axes (limits and position fixed, so pixels are known)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    width, height = _pixels(dpi)
    fig = Figure(figsize=(width / dpi, height / dpi), dpi=dpi, facecolor="white")
    FigureCanvasAgg(fig)
    w_in, h_in = width / dpi, height / dpi
    left, bottom, w, h = _AXES_IN
    ax = fig.add_axes((left / w_in, bottom / h_in, w / w_in, h / h_in))
    xmin, xmax, ymin, ymax = ARENA_BOUNDARIES
    ax.set_xlim(xmin - _MARGIN_M, xmax + _MARGIN_M)
    ax.set_ylim(ymin - _MARGIN_M, ymax + _MARGIN_M)
    ax.set_axis_off()
    return fig, ax


def pixel_position(xy: Any, *, dpi: int = DEFAULT_DPI) -> np.ndarray:
    """Where arena points land in a frame: pixel ``(column, row)``, row 0 at the top.

    Parameters
    ----------
    xy : array_like, shape (..., 2)
        Points in the arena (m).
    dpi : int
        The video's resolution (as given to :func:`write_video`).

    Returns
    -------
    numpy.ndarray of float, shape (..., 2)
    """
    dpi = check_int("dpi", dpi, low=20, high=600)
    pts = np.asarray(xy, dtype=np.float64)
    if pts.shape[-1:] != (2,):
        raise ValueError(f"xy: expected points of shape (..., 2) (m), got shape {pts.shape}")
    fig, ax = _layout(dpi)
    disp = ax.transData.transform(pts.reshape(-1, 2))
    height = _pixels(dpi)[1]
    return np.stack([disp[:, 0], height - disp[:, 1]], axis=-1).reshape(pts.shape)


def _points(metres: float) -> float:
    """A length in the arena (m) as a marker size (points; the axes' scale is fixed)."""
    ymin, ymax = ARENA_BOUNDARIES[2:]
    return metres * _AXES_IN[3] * 72.0 / (ymax - ymin + 2 * _MARGIN_M)


def _legend_handles(radius: float) -> list[Any]:
    from matplotlib.lines import Line2D

    def marker(label: str, shape: str, face: str, edge: str = "k", size: float = 8.0, mew: float = 0.8) -> Any:
        return Line2D([], [], ls="none", marker=shape, mfc=face, mec=edge, ms=size, mew=mew, label=label)

    handles = [marker(f"runs {MODE_NAMES[m]}", shape, face) for m, (shape, face) in _MODE_STYLE.items()]
    handles += [
        marker("attacked: deception", "o", "none", KIND_COLORS[KIND_DECEPTION], 11, 2.0),
        marker("attacked: DoS", "o", "none", KIND_COLORS[KIND_DOS], 11, 2.0),
        marker("flagged deception", ">", KIND_COLORS[KIND_DECEPTION], "k", 7, 0.5),
        marker("flagged DoS", ">", KIND_COLORS[KIND_DOS], "k", 7, 0.5),
        Line2D([], [], color=_ESTIMATE_GREY, lw=0.8, marker="x", ms=5, label="estimate $\\hat{x}$"),
        Line2D([], [], color="0.3", ls=":", lw=1.0, label=f"{radius:.2f} m around the centroid"),
        Line2D([], [], color=_TRAIL_GREY, lw=1.5, label=f"trail (last {_TRAIL_S:g} s)"),
    ]
    return handles


def _background_artist() -> Any:
    """An artist that paints a pre-drawn frame-sized RGBA image as it is (no resampling), under everything."""
    from matplotlib.artist import Artist

    class Background(Artist):
        def __init__(self) -> None:
            super().__init__()
            self.rgba = np.zeros((0, 0, 4), np.uint8)
            self.set_zorder(-10)

        def draw(self, renderer: Any) -> None:
            if not self.get_visible() or not self.rgba.size:
                return
            gc = renderer.new_gc()
            renderer.draw_image(gc, 0, 0, self.rgba[::-1])  # draw_image's rows run from the bottom
            gc.restore()

    return Background()


class _Frames:
    """The figure of a log's video and its moving artists; :meth:`show` puts them at one step.

    The still parts (arena, scale bar, title, legend, status table) are drawn once into
    one background image (again only when the table changes), so a frame renders only
    what moves: text is most of a full drawing's cost.
    """

    def __init__(self, log: Log, dpi: int, estimates: bool) -> None:
        from matplotlib.collections import LineCollection
        from matplotlib.patches import Circle, Rectangle

        from resilient.method.metrics import open_kinds_from_windows

        self.log, self.estimates = log, estimates
        self.x = np.asarray(log["x"], dtype=np.float64)
        self.x_hat = np.asarray(log["x_hat"], dtype=np.float64)
        self.mode = np.asarray(log["mode"], dtype=np.int64)
        self.flag = np.asarray(log["flag"], dtype=np.int64)
        self.open = open_kinds_from_windows(log["attack_windows"], log.n_robots, log.n_steps, log.dt).astype(np.int64)
        self.fig, ax = _layout(dpi)
        xmin, xmax, ymin, ymax = ARENA_BOUNDARIES
        self.still: list[Any] = [
            ax.add_patch(Rectangle((xmin, ymin), xmax - xmin, ymax - ymin, fill=False, ec=_ARENA_GREY, lw=1.5)),
            *ax.plot([xmin + 0.1, xmin + 0.6], [ymin + 0.08] * 2, color="0.3", lw=2, solid_capstyle="butt"),
            ax.text(xmin + 0.35, ymin + 0.11, "0.5 m", ha="center", va="bottom", fontsize=7, color="0.3"),
        ]
        self.trails = ax.add_collection(LineCollection([], colors=_TRAIL_GREY, linewidths=1.5, zorder=1))
        self.radius = consensus_distance_of(log)  # the criterion's distance for this log's N
        self.circle = ax.add_patch(Circle((0.0, 0.0), self.radius, fill=False, ls=":", ec="0.3", lw=1.0, zorder=1))
        (self.centre,) = ax.plot([], [], "+", color="0.3", ms=8, zorder=1)
        self.links = ax.add_collection(LineCollection([], colors=_ESTIMATE_GREY, linewidths=0.8, zorder=2))
        self.hats = ax.scatter([], [], marker="x", c=_ESTIMATE_GREY, s=16, linewidths=0.8, zorder=2)
        self.rings = {kind: ax.scatter([], [], s=_points(d) ** 2, marker="o", facecolors="none",
                                       edgecolors=KIND_COLORS[kind], linewidths=2.2, zorder=3)
                      for kind, d in _RING_M.items()}
        self.robots = {m: ax.scatter([], [], s=_points(_ROBOT_M) ** 2, marker=shape, c=face, edgecolors="k",
                                     linewidths=0.8, zorder=4) for m, (shape, face) in _MODE_STYLE.items()}
        self.flags = {kind: ax.scatter([], [], s=_points(_FLAG_M) ** 2, marker=">", c=KIND_COLORS[kind],
                                       edgecolors="k", linewidths=0.5, zorder=5) for kind in (KIND_DECEPTION, KIND_DOS)}
        self.ids = [ax.text(0.0, 0.0, str(i), ha="center", va="center", fontsize=6.5, zorder=6)
                    for i in range(log.n_robots)]
        self._text_and_legend(log)
        self.background = _background_artist()
        self.fig.add_artist(self.background)
        self.table_text: str | None = None

    def _text_and_legend(self, log: Log) -> None:
        fig = self.fig
        w_in, h_in = fig.get_size_inches()
        top = 1.0 - 0.1 / h_in
        meta = log.meta
        name = meta.get("scenario") or (log.path.stem if log.path is not None else "log")
        title = f"{name}: {log.n_robots} robots, defence {meta.get('defence', '?')}"
        self.still.append(fig.text(0.1 / w_in, top, title, ha="left", va="top", fontsize=9, color="0.3"))
        self.clock = fig.text(0.1 / w_in, top - 0.2 / h_in, "", ha="left", va="top", fontsize=12, family="monospace")
        panel = (_AXES_IN[0] + _AXES_IN[2] + 0.1) / w_in
        legend = fig.legend(handles=_legend_handles(self.radius), loc="upper left", bbox_to_anchor=(panel, top),
                            fontsize=7, frameon=False, borderaxespad=0.0, handletextpad=0.4, labelspacing=0.45)
        self.still.append(legend)
        self.table = None
        if log.n_robots <= _TABLE_ROBOTS:
            self.table = fig.text(panel, 0.16 / h_in, "", ha="left", va="bottom", fontsize=7, family="monospace",
                                  linespacing=1.25)
            self.still.append(self.table)

    def _moving(self) -> list[Any]:
        return [self.trails, self.circle, self.centre, self.links, self.hats, *self.rings.values(),
                *self.robots.values(), *self.flags.values(), *self.ids, self.clock]

    def _draw_background(self) -> None:
        """Draw the still parts alone, keep them as the background image, and hide them."""
        moving = self._moving()
        for a in moving:
            a.set_visible(False)
        self.background.set_visible(False)
        for a in self.still:
            a.set_visible(True)
        self.fig.canvas.draw()
        self.background.rgba = np.asarray(self.fig.canvas.buffer_rgba()).copy()  # type: ignore[attr-defined]
        for a in self.still:
            a.set_visible(False)
        self.background.set_visible(True)
        for a in moving:
            a.set_visible(True)

    def _status(self, k: int) -> str:
        rows = [f"{'robot':<6}{'protocol':<12}{'attack':<10}flag"]
        rows += [f"{i:<6}{MODE_NAMES.get(int(self.mode[k, i]), '?'):<12}"
                 f"{_KIND_SHORT.get(int(self.open[k, i]), '?'):<10}{_KIND_SHORT.get(int(self.flag[k, i]), '?')}"
                 for i in range(self.log.n_robots)]
        return "\n".join(rows)

    def show(self, k: int) -> None:
        """Put every moving artist at step ``k`` (and redraw the background if the status table changed)."""
        table = self._status(k) if self.table is not None else ""
        if table != self.table_text:
            if self.table is not None:
                self.table.set_text(table)
            self.table_text = table
            self._draw_background()
        x, n = self.x[k], self.log.n_robots
        first = max(0, k - int(round(_TRAIL_S / self.log.dt)))
        self.trails.set_segments([self.x[first : k + 1, i] for i in range(n)])
        centroid = x.mean(axis=0)
        self.circle.set_center((float(centroid[0]), float(centroid[1])))
        self.centre.set_data([centroid[0]], [centroid[1]])
        if self.estimates:
            self.hats.set_offsets(self.x_hat[k])
            self.links.set_segments(np.stack([x, self.x_hat[k]], axis=1))
        for kind, ring in self.rings.items():
            ring.set_offsets(x[(self.open[k] & kind) != 0].reshape(-1, 2))
        for m, robots in self.robots.items():
            robots.set_offsets(x[self.mode[k] == m].reshape(-1, 2))
        for kind, flags in self.flags.items():
            flags.set_offsets((x[self.flag[k] == kind] + _FLAG_OFFSET_M).reshape(-1, 2))
        for i, label in enumerate(self.ids):
            label.set_position((float(x[i, 0]), float(x[i, 1])))
        within = int(np.sum(np.linalg.norm(x - centroid, axis=1) <= self.radius))
        self.clock.set_text(f"t = {float(self.log.t[k]):5.2f} s   {within} of {n} robots within "
                            f"{self.radius:.2f} m of the centroid")


def _palette() -> Any:
    """The GIF palette: the drawing's colours, their blends with white and black, and a grey ramp."""
    from matplotlib.colors import to_rgb
    from PIL import Image

    base = [KIND_COLORS[KIND_DECEPTION], KIND_COLORS[KIND_DOS], *(face for _, face in _MODE_STYLE.values())]
    colours = {tuple(int(round(255 * v)) for v in (g, g, g)) for g in np.linspace(0.0, 1.0, 32)}
    for c in base:
        rgb = np.array(to_rgb(c))
        for w in (0.0, 0.25, 0.5, 0.75):
            colours.add(tuple(int(round(255 * v)) for v in rgb * (1 - w) + w))  # towards white
        colours.add(tuple(int(round(255 * v)) for v in rgb * 0.5))  # towards black (edges)
    pal = Image.new("P", (1, 1))
    pal.putpalette([v for rgb in sorted(colours) for v in rgb])
    return pal


def _gif_writer(fps: float) -> Any:
    """A matplotlib movie writer that maps each frame onto :func:`_palette` and saves the GIF with Pillow."""
    from matplotlib import animation
    from PIL import Image

    class PaletteGifWriter(animation.AbstractMovieWriter):
        def setup(self, fig: Any, outfile: Any, dpi: float | None = None) -> None:
            super().setup(fig, outfile, dpi)
            self.frames: list[Any] = []
            self.palette = _palette()

        def grab_frame(self, **savefig_kwargs: Any) -> None:
            self.fig.canvas.draw()
            rgb = np.asarray(self.fig.canvas.buffer_rgba())[..., :3]  # type: ignore[attr-defined]
            self.frames.append(Image.fromarray(rgb).quantize(palette=self.palette, dither=Image.Dither.NONE))

        def finish(self) -> None:
            frames, self.frames = self.frames[::-1], []

            def rest() -> Any:  # hands each frame over once: Pillow keeps its own copy until the file is written
                while frames:
                    yield frames.pop()

            first = frames.pop()
            first.save(self.outfile, format="GIF", save_all=True, append_images=rest(), loop=0, optimize=False,
                       duration=int(round(1000.0 / self.fps)))

    return PaletteGifWriter(fps=fps)  # type: ignore[arg-type]  # a float fps works; the stub says int


def write_video(
    log: Log,
    path: str | os.PathLike[str],
    *,
    fps: float = DEFAULT_FPS,
    stride: int | None = None,
    dpi: int = DEFAULT_DPI,
    estimates: bool = True,
) -> VideoInfo:
    """Draw ``log`` as a video into ``path`` (the writer follows the suffix: ``.gif``, ``.mp4``).

    Parameters
    ----------
    log : Log
        A loaded log (:func:`resilient.report.log_reader.load_log`).
    path : path-like
        The video file (its folder is created); see :func:`check_video_path`.
    fps : float
        Frames per second, in (0, 50] (a GIF stores frame times in 1/100 s).
    stride : int, optional
        Control steps per frame (>= 1): frames are the steps of :func:`frame_steps`.
        Default :func:`default_stride` (6, more for logs over 2 minutes).
    dpi : int
        Resolution, in [20, 600]; frames are ``9.6 x 5`` inches (960 x 500 pixels at 100).
    estimates : bool
        Draw each robot's Kalman estimate.

    Returns
    -------
    VideoInfo

    Raises
    ------
    ValueError
        A bad argument (named), an unsupported suffix, or ``.mp4`` without ffmpeg.
    """
    if not isinstance(log, Log):
        raise TypeError(f"log: expected a Log (resilient.report.log_reader.load_log), got {type(log).__name__}")
    out = check_video_path(path)
    fps = check_real("fps", fps, low=0.0, high=50.0, low_open=True)
    stride = default_stride(log.n_steps) if stride is None else stride
    steps = frame_steps(log.n_steps, stride)
    dpi = check_int("dpi", dpi, low=20, high=600)
    if not isinstance(estimates, bool):
        raise TypeError(f"estimates: expected a bool, got {type(estimates).__name__}")
    frames = _Frames(log, dpi, estimates)
    out.parent.mkdir(parents=True, exist_ok=True)
    if out.suffix.lower() == ".gif":
        writer = _gif_writer(fps)
    else:
        from matplotlib import animation

        writer = animation.FFMpegWriter(fps=fps, codec="libx264",  # type: ignore[arg-type]  # float fps works
                                        extra_args=["-pix_fmt", "yuv420p"])
    with writer.saving(frames.fig, str(out), dpi):
        for k in steps:
            frames.show(int(k))
            writer.grab_frame()
    return VideoInfo(path=out, frames=int(steps.size), fps=fps, stride=int(stride),
                     duration_s=float(steps.size / fps), size_px=_pixels(dpi))
