"""The Robotarium figure: arena, robot patches, sensor rays, obstacles, video frames.

Two kinds of canvas:

- on screen (``show_figure=True``, not headless): a pyplot figure in
  interactive mode, redrawn each step (``draw_idle`` + ``flush_events``),
  like the official simulator;
- headless (``RPS_HEADLESS=1``, ``RPS_VIDEO``, or a script that reaches for
  ``r._axes_handle`` without a figure): a :class:`matplotlib.figure.Figure`
  on its own Agg canvas, *not* registered with pyplot, so no window can ever
  open and no global pyplot state changes. The canvas is only rendered when
  a video frame is taken or the script saves/draws the figure, and the robot
  patches are *lazy*: a step only records the poses, and a patch computes its
  outline when it is drawn or read (``get_xy``/``get_path``), so a headless
  run that never renders pays nothing per step for its figure. The
  Robotarium does not even build a headless figure until a script or a video
  asks for it (``r._fig``, ``r._axes_handle``).

Video (``RPS_VIDEO``): ``.mp4`` through matplotlib's ffmpeg writer, one frame
per step at 1/TIME_STEP frames per second (real speed); ``.gif`` through
matplotlib's pillow writer, one frame every third step at a third of that
rate, each frame reduced to a 64-colour palette so that long runs stay small
in memory. Without ffmpeg an ``.mp4`` request falls back to a ``.gif`` next to
it, with a warning.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from rps.errors import ArgumentError

__all__ = [
    "RobotFigure",
    "robot_colormap",
    "FIGURE_SIZE",
    "GTERNALPatchData",
    "gternal_patch",
    "GTERNALRobotPatch",
    "points_per_metre",
    "drop_idle_redraws",
]

_PAD = 0.05  # m of margin around BOUNDARIES
_SCALE = 2.5  # in per m of arena, as the official's figure
#: Figure size (in) of the official simulator: the padded arena at 2.5 in/m, (8.25, 5.25).
FIGURE_SIZE = ((3.2 + 2 * _PAD) * _SCALE, (2.0 + 2 * _PAD) * _SCALE)
_MP4_DPI = 100
_GIF_DPI = 60
_GIF_STRIDE = 3
_GIF_COLOURS = 64


def drop_idle_redraws() -> bool:
    """Headless mode: make ``draw_idle()`` of Agg canvases a no-op, if matplotlib is loaded on Agg.

    On the non-interactive Agg backend ``canvas.draw_idle()`` renders the whole
    figure at once, and nothing ever shows it; a script that asks for it every
    step (the official EKF example does, for three figures) spends most of a
    dry run in the renderer. ``savefig``, ``canvas.draw()`` and video frames
    still render the current state. Only done when pyplot's backend is Agg
    (no window can exist) and matplotlib is already imported (so a script that
    never draws does not pay for the import). Returns whether it is in effect.
    """
    import sys

    if "matplotlib" not in sys.modules:
        return False
    import matplotlib

    if matplotlib.get_backend().lower() != "agg":
        return False
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    if getattr(FigureCanvasAgg.draw_idle, "_rps_dropped", False):
        return True

    def draw_idle(self: Any, *args: Any, **kwargs: Any) -> None:
        """Dropped in ``rps``'s headless mode: the figure renders when saved or drawn."""

    draw_idle._rps_dropped = True  # type: ignore[attr-defined]
    FigureCanvasAgg.draw_idle = draw_idle  # type: ignore[method-assign]
    return True


def robot_colormap():
    """The colormap of the robots' patches (matplotlib's ``tab20``)."""
    import matplotlib

    return matplotlib.colormaps["tab20"]


class _Outlines:
    """The robots' outlines at the latest poses, computed once per pose update and only when asked for.

    Parameters
    ----------
    half : float
        Half the side of a robot's square (m).
    poses : numpy.ndarray
        ``3 x N`` initial poses (m, rad).
    """

    # Square chassis corners and front triangle in the body frame (units of the half side).
    SQUARE = np.array([[1, 1], [-1, 1], [-1, -1], [1, -1]], dtype=float)
    FRONT = np.array([[1.0, 0.45], [1.0, -0.45], [0.55, 0.0]])

    def __init__(self, half: float, poses: np.ndarray) -> None:
        self.half = float(half)
        self.version = 0
        self._computed = -1
        self._poses = np.array(poses[:3], dtype=float, copy=True)
        self._shapes: tuple = ()

    def set(self, poses: np.ndarray) -> None:
        """Record new ``3 x N`` poses (a copy: the simulator integrates its array in place)."""
        self._poses = np.array(poses[:3], dtype=float, copy=True)
        self.version += 1

    def shapes(self) -> tuple:
        """``(squares N x 4 x 2, fronts N x 3 x 2)`` world coordinates (m) at the latest poses."""
        if self._computed != self.version:
            p = self._poses
            c, s = np.cos(p[2])[:, None], np.sin(p[2])[:, None]
            out = []
            for body in (self.SQUARE, self.FRONT):
                bx, by = self.half * body[:, 0], self.half * body[:, 1]
                # Every robot's body-frame outline rotated at once: x' = c x - s y, y' = s x + c y.
                wx = p[0][:, None] + (c * bx - s * by)
                wy = p[1][:, None] + (s * bx + c * by)
                out.append(np.stack((wx, wy), -1))
            self._shapes = tuple(out)
            self._computed = self.version
        return self._shapes


@dataclass
class GTERNALPatchData:
    """Outline of one robot in its body frame.

    ``vertices`` ``V x 2`` (m, +x forward), ``faces`` (index arrays into
    them), ``colors`` ``F x 3`` RGB in [0, 1].
    """

    vertices: np.ndarray
    faces: list
    colors: np.ndarray


def gternal_patch() -> GTERNALPatchData:
    """Our drawing of a robot under the official's name: a square body, a front triangle and an LED square.

    The official draws the GTernal's outline; ours is the simpler figure the
    simulator draws, with the same parts (body, marks, LED last).
    """
    half = 0.055  # m: half the ROBOT_DIAMETER
    body = half * _Outlines.SQUARE
    front = half * _Outlines.FRONT
    led = half * np.array([[-0.2, 0.2], [-0.6, 0.2], [-0.6, -0.2], [-0.2, -0.2]])
    vertices = np.vstack((body, front, led))
    faces = [np.arange(0, 4), np.arange(4, 7), np.arange(7, 11)]
    colors = np.array([[0.70, 0.64, 0.42], [0.25, 0.25, 0.25], [1.0, 1.0, 1.0]])
    return GTERNALPatchData(vertices=vertices, faces=faces, colors=colors)


class GTERNALRobotPatch:
    """The patches of one robot on ``axes``, at ``pose`` ``[x, y, theta]`` (m, rad); the LED is the last face.

    Parameters
    ----------
    axes : matplotlib.axes.Axes
        Where to draw.
    pose : array_like
        ``(3,)`` pose.
    patch_data : GTERNALPatchData, optional
        The outline (default :func:`gternal_patch`).
    """

    def __init__(self, axes: Any, pose: Any, patch_data: GTERNALPatchData | None = None) -> None:
        from matplotlib.patches import Polygon

        self._data = gternal_patch() if patch_data is None else patch_data
        self._patches = []
        for face, colour in zip(self._data.faces, self._data.colors, strict=True):
            patch = Polygon(self._world(self._data.vertices[face], pose), closed=True, facecolor=colour, zorder=2)
            axes.add_patch(patch)
            self._patches.append(patch)

    @staticmethod
    def _world(verts: np.ndarray, pose: Any) -> np.ndarray:
        x, y, th = (float(v) for v in np.asarray(pose, dtype=float)[:3])
        c, s = np.cos(th), np.sin(th)
        return np.column_stack((x + c * verts[:, 0] - s * verts[:, 1], y + s * verts[:, 0] + c * verts[:, 1]))

    def set_pose(self, pose: Any) -> None:
        """Move every part to ``pose``."""
        for face, patch in zip(self._data.faces, self._patches, strict=True):
            patch.set_xy(self._world(self._data.vertices[face], pose))

    def set_led(self, rgb: Any) -> None:
        """LED colour, ``(3,)`` RGB in ``[0, 255]``."""
        r, g, b = (float(c) / 255.0 for c in np.asarray(rgb, dtype=float)[:3])
        self._patches[-1].set_facecolor((r, g, b))

    def set_zorder(self, zorder: int) -> None:
        """Draw order of every part."""
        for patch in self._patches:
            patch.set_zorder(zorder)


_FOLLOWING_POLYGON: Any = None


def _following_polygon_class():
    """The lazy robot patch class (built on first use: ``import rps`` must not import matplotlib)."""
    global _FOLLOWING_POLYGON
    if _FOLLOWING_POLYGON is None:
        from matplotlib.patches import Polygon

        class FollowingPolygon(Polygon):
            """A polygon that takes its vertices from an :class:`_Outlines` when drawn or read."""

            def __init__(self, outlines: _Outlines, index: int, part: int, **kwargs: Any) -> None:
                self._outlines, self._index, self._part = outlines, index, part
                self._synced = outlines.version
                super().__init__(outlines.shapes()[part][index], closed=True, **kwargs)

            def _sync(self) -> None:
                if self._synced != self._outlines.version:
                    self._synced = self._outlines.version  # first: set_xy reads the path back
                    Polygon.set_xy(self, self._outlines.shapes()[self._part][self._index])

            def get_path(self):
                self._sync()
                return super().get_path()

            def get_xy(self):
                self._sync()
                return super().get_xy()

            def set_xy(self, xy) -> None:
                # A script that moves a patch itself keeps its vertices until the next step.
                self._synced = self._outlines.version
                super().set_xy(xy)

        _FOLLOWING_POLYGON = FollowingPolygon
    return _FOLLOWING_POLYGON



def _gif_writer_class():
    from matplotlib.animation import PillowWriter

    class PaletteGifWriter(PillowWriter):
        """Pillow GIF writer that keeps frames as 64-colour palette images (a quarter of RGB's memory)."""

        def grab_frame(self, **savefig_kwargs: Any) -> None:
            super().grab_frame(**savefig_kwargs)
            self._frames[-1] = self._frames[-1].convert("RGB").quantize(_GIF_COLOURS)  # type: ignore[attr-defined]

    return PaletteGifWriter


class _Recorder:
    """One video file being written; frames come from :meth:`RobotFigure.frame`."""

    def __init__(self, fig: Any, path: Path, time_step: float) -> None:
        from matplotlib import animation

        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        self.stride = 1
        if path.suffix.lower() == ".mp4":
            if animation.writers.is_available("ffmpeg"):
                self.writer = animation.FFMpegWriter(fps=1.0 / time_step)  # type: ignore[arg-type]
                dpi = _MP4_DPI
            else:
                gif = path.with_suffix(".gif")
                warnings.warn(
                    f"RPS_VIDEO: ffmpeg is not available, recording a GIF to {gif} instead of {path}",
                    RuntimeWarning,
                    stacklevel=6,  # the script's Robotarium(...) line
                )
                path = gif
        if path.suffix.lower() == ".gif":
            self.stride = _GIF_STRIDE
            self.writer = _gif_writer_class()(fps=1.0 / (time_step * _GIF_STRIDE))
            dpi = _GIF_DPI
        self.path = path
        self.writer.setup(fig, str(path), dpi=dpi)
        self.frames = 0
        self._calls = 0
        self.closed = False

    def grab(self) -> None:
        if self.closed:
            return
        if self._calls % self.stride == 0:
            self.writer.grab_frame()
            self.frames += 1
        self._calls += 1

    def finish(self) -> None:
        if self.closed:
            return
        self.closed = True
        if self.frames:
            self.writer.finish()
        else:
            # No frame: leave no half-written file behind.
            try:
                self.writer.cleanup()  # type: ignore[attr-defined]
            except Exception:  # noqa: BLE001 - best effort on an empty recording
                pass


class RobotFigure:
    """The arena figure of one Robotarium and the artists that follow the robots.

    Parameters
    ----------
    poses : numpy.ndarray
        ``3 x N`` initial poses (m, rad).
    boundaries : numpy.ndarray
        ``[x_min, x_max, y_min, y_max]`` (m).
    robot_diameter : float
        Side of the square drawn for each robot (m).
    headless : bool
        Agg canvas not known to pyplot (no window) instead of an interactive pyplot figure.
    obstacles : numpy.ndarray
        ``M x 2 x 2`` segments to draw (m).
    show_arena_boundaries, show_robot_patches, show_distance_endpoints, show_distance_rays, show_obstacles : bool
        What to draw (the Robotarium's keyword arguments).
    use_distance_sensors : bool
        Draw the sensor rays/end points at all.
    video : pathlib.Path, optional
        File to record frames to (``.mp4`` or ``.gif``).
    time_step : float
        Simulation step (s); sets the video frame rate.
    """

    def __init__(
        self,
        poses: np.ndarray,
        boundaries: np.ndarray,
        robot_diameter: float,
        *,
        headless: bool,
        obstacles: np.ndarray,
        show_arena_boundaries: bool = True,
        show_robot_patches: bool = True,
        show_distance_endpoints: bool = True,
        show_distance_rays: bool = False,
        show_obstacles: bool = True,
        use_distance_sensors: bool = False,
        video: Path | None = None,
        time_step: float = 0.033,
    ) -> None:
        from matplotlib import patches
        from matplotlib.collections import LineCollection

        self.headless = headless
        if headless:
            from matplotlib.backends.backend_agg import FigureCanvasAgg
            from matplotlib.figure import Figure

            self.fig = Figure(figsize=FIGURE_SIZE)
            FigureCanvasAgg(self.fig)
            self.ax = self.fig.add_subplot()
        else:
            import matplotlib.pyplot as plt

            self.fig, self.ax = plt.subplots(figsize=FIGURE_SIZE)
        self.fig.subplots_adjust(left=0.01, right=0.99, bottom=0.01, top=0.99)
        b = np.asarray(boundaries, dtype=float)
        ax = self.ax
        ax.set_axis_off()
        ax.set_aspect("equal")
        ax.set_xlim(b[0] - _PAD, b[1] + _PAD)
        ax.set_ylim(b[2] - _PAD, b[3] + _PAD)
        if show_arena_boundaries:
            ax.add_patch(
                patches.Rectangle((b[0], b[2]), b[1] - b[0], b[3] - b[2], linewidth=2, edgecolor="k", facecolor="none")
            )
        if show_obstacles and obstacles.shape[0]:
            ax.add_collection(LineCollection(list(obstacles), colors="0.5", linewidths=4))
        self._outlines = _Outlines(robot_diameter / 2, poses)
        n = poses.shape[1]
        cmap = robot_colormap()
        self.chassis: list = []
        self.fronts: list = []
        if show_robot_patches:
            polygon = _following_polygon_class()
            for i in range(n):
                self.chassis.append(
                    ax.add_patch(polygon(self._outlines, i, 0, facecolor=cmap(i % cmap.N), edgecolor="k", zorder=2))
                )
                self.fronts.append(ax.add_patch(polygon(self._outlines, i, 1, facecolor="k", zorder=3)))
        self.rays = None
        self.endpoints = None
        if use_distance_sensors and show_distance_rays:
            self.rays = ax.add_collection(LineCollection([], colors="tab:red", linewidths=0.5, alpha=0.6, zorder=1))
        if use_distance_sensors and show_distance_endpoints:
            (self.endpoints,) = ax.plot([], [], linestyle="none", marker=".", markersize=3, color="tab:red", zorder=4)
        self.recorder: _Recorder | None = None
        self.update(poses)
        if video is not None:
            self.recorder = _Recorder(self.fig, video, time_step)
        if not headless:
            import matplotlib.pyplot as plt

            plt.ion()
            plt.show(block=False)

    def update(
        self,
        poses: np.ndarray,
        endpoints: np.ndarray | None = None,
        origins: np.ndarray | None = None,
    ) -> None:
        """Move the artists to ``poses`` (``3 x N``); sensor end points ``2 x K x N`` and ray origins alike.

        The robot patches only record the poses here; they compute their
        vertices when drawn or read. An on-screen figure, drawn every step
        anyway, updates them at once (so no draw marks them stale midway).
        """
        self._outlines.set(poses)
        if not self.headless:
            for patch in self.chassis + self.fronts:
                patch._sync()
        if endpoints is not None:
            ex, ey = endpoints[0].ravel(), endpoints[1].ravel()
            if self.endpoints is not None:
                self.endpoints.set_data(ex, ey)
            if self.rays is not None and origins is not None:
                ok = np.isfinite(ex)
                segs = np.stack(
                    (np.stack((origins[0].ravel(), origins[1].ravel()), -1), np.stack((ex, ey), -1)), 1
                )[ok]
                self.rays.set_segments(list(segs))  # type: ignore[attr-defined]

    def refresh(self, record: bool = True) -> None:
        """Show the new state: redraw an on-screen figure, take a video frame if recording (and ``record``)."""
        if not self.headless:
            self.fig.canvas.draw_idle()
            self.fig.canvas.flush_events()
        if record and self.recorder is not None:
            self.recorder.grab()

    def startup_label(self) -> Any:
        """The blue "...INITIALIZING..." text the official shows during the start-up (0.1 m high); remove() it after."""
        self.fig.canvas.draw()
        size = self.fig.get_size_inches()[1] * self.fig.dpi * (0.1 / 2.0)
        return self.ax.text(
            0, -0.5, "...INITIALIZING...", fontsize=size, color="b", fontweight="bold",
            horizontalalignment="center", verticalalignment="center", zorder=999,
        )

    def close_video(self) -> Path | None:
        """Finish the video file (idempotent); return its path, or None when not recording."""
        if self.recorder is None:
            return None
        self.recorder.finish()
        return self.recorder.path


def points_per_metre(robotarium_instance: Any, axis: str = "y") -> float:
    """Typographic points per metre of the Robotarium axes (after the equal-aspect adjustment)."""
    ax = getattr(robotarium_instance, "_axes_handle", None)
    fig = getattr(robotarium_instance, "_fig", None)
    if ax is None or fig is None:
        raise ArgumentError(
            f"robotarium_instance: expected a Robotarium with a figure (_fig, _axes_handle), got "
            f"{type(robotarium_instance).__name__}"
        )
    ax.apply_aspect()
    pos = ax.get_position()
    if axis == "y":
        lo, hi = ax.get_ylim()
        length_pt = pos.height * fig.get_figheight() * 72.0
    else:
        lo, hi = ax.get_xlim()
        length_pt = pos.width * fig.get_figwidth() * 72.0
    return length_pt / abs(hi - lo)
