"""The Robotarium figure: arena, robot patches, sensor rays, obstacles, video frames.

Two kinds of canvas:

- on screen (``show_figure=True``, not headless): a pyplot figure in
  interactive mode, redrawn each step (``draw_idle`` + ``flush_events``),
  like the official simulator;
- headless (``RPS_HEADLESS=1``, ``RPS_VIDEO``, or a script that reaches for
  ``r._axes_handle`` without a figure): a :class:`matplotlib.figure.Figure`
  on its own Agg canvas, *not* registered with pyplot, so no window can ever
  open and no global pyplot state changes. Artists are updated each step
  (cheap); the canvas is only rendered when a video frame is taken.

Video (``RPS_VIDEO``): ``.mp4`` through matplotlib's ffmpeg writer, one frame
per step at 1/TIME_STEP frames per second (real speed); ``.gif`` through
matplotlib's pillow writer, one frame every third step at a third of that
rate, each frame reduced to a 64-colour palette so that long runs stay small
in memory. Without ffmpeg an ``.mp4`` request falls back to a ``.gif`` next to
it, with a warning.
"""

from __future__ import annotations

import warnings
from pathlib import Path
from typing import Any, Optional

import numpy as np

__all__ = ["RobotFigure", "robot_colormap", "FIGURE_SIZE"]

#: Figure size (in) of the official simulator's default ``plt.subplots()``.
FIGURE_SIZE = (6.4, 4.8)
_PAD = 0.05  # m of margin around BOUNDARIES
_MP4_DPI = 100
_GIF_DPI = 60
_GIF_STRIDE = 3
_GIF_COLOURS = 64


def robot_colormap():
    """The colormap of the robots' patches (matplotlib's ``tab20``)."""
    import matplotlib

    return matplotlib.colormaps["tab20"]


def _gif_writer_class():
    from matplotlib.animation import PillowWriter

    class PaletteGifWriter(PillowWriter):
        """Pillow GIF writer that keeps frames as 64-colour palette images (a quarter of RGB's memory)."""

        def grab_frame(self, **savefig_kwargs: Any) -> None:
            super().grab_frame(**savefig_kwargs)
            self._frames[-1] = self._frames[-1].convert("RGB").quantize(_GIF_COLOURS)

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
                self.writer = animation.FFMpegWriter(fps=1.0 / time_step)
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
                self.writer.cleanup()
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
        video: Optional[Path] = None,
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
        self.fig.subplots_adjust(left=-0.03, right=1.03, bottom=-0.03, top=1.03, wspace=0, hspace=0)
        b = np.asarray(boundaries, dtype=float)
        ax = self.ax
        ax.set_axis_off()
        ax.set_aspect("equal")
        ax.set_xlim(b[0] - _PAD, b[1] + _PAD)
        ax.set_ylim(b[2] - _PAD, b[3] + _PAD)
        if show_arena_boundaries:
            ax.add_patch(
                patches.Rectangle((b[0], b[2]), b[1] - b[0], b[3] - b[2], fill=False, edgecolor="k", linewidth=1.5)
            )
        if show_obstacles and obstacles.shape[0]:
            ax.add_collection(LineCollection(list(obstacles), colors="k", linewidths=3, zorder=1))
        self._half = robot_diameter / 2
        n = poses.shape[1]
        cmap = robot_colormap()
        self.chassis: list = []
        self.fronts: list = []
        if show_robot_patches:
            for i in range(n):
                self.chassis.append(
                    ax.add_patch(
                        patches.Polygon(np.zeros((4, 2)), closed=True, facecolor=cmap(i % cmap.N), edgecolor="k", zorder=2)
                    )
                )
                self.fronts.append(ax.add_patch(patches.Polygon(np.zeros((3, 2)), closed=True, facecolor="k", zorder=3)))
        self.rays = None
        self.endpoints = None
        if use_distance_sensors and show_distance_rays:
            self.rays = ax.add_collection(LineCollection([], colors="tab:red", linewidths=0.5, alpha=0.6, zorder=1))
        if use_distance_sensors and show_distance_endpoints:
            (self.endpoints,) = ax.plot([], [], linestyle="none", marker=".", markersize=3, color="tab:red", zorder=4)
        self.recorder: Optional[_Recorder] = None
        self.update(poses)
        if video is not None:
            self.recorder = _Recorder(self.fig, video, time_step)
        if not headless:
            import matplotlib.pyplot as plt

            plt.ion()
            plt.show(block=False)

    # Square chassis corners and front triangle in the body frame (units of the half side).
    _SQUARE = np.array([[1, 1], [-1, 1], [-1, -1], [1, -1]], dtype=float)
    _FRONT = np.array([[1.0, 0.45], [1.0, -0.45], [0.55, 0.0]])

    def update(
        self,
        poses: np.ndarray,
        endpoints: Optional[np.ndarray] = None,
        origins: Optional[np.ndarray] = None,
    ) -> None:
        """Move the artists to ``poses`` (``3 x N``); sensor end points ``2 x K x N`` and ray origins alike."""
        if self.chassis:
            c, s = np.cos(poses[2]), np.sin(poses[2])
            R = np.stack((np.stack((c, -s), -1), np.stack((s, c), -1)), -2)  # N x 2 x 2
            centre = poses[:2].T[:, None, :]
            square = centre + self._half * np.einsum("nij,kj->nki", R, self._SQUARE)
            front = centre + self._half * np.einsum("nij,kj->nki", R, self._FRONT)
            for i, (ch, fr) in enumerate(zip(self.chassis, self.fronts)):
                ch.set_xy(square[i])
                fr.set_xy(front[i])
        if endpoints is not None:
            ex, ey = endpoints[0].ravel(), endpoints[1].ravel()
            if self.endpoints is not None:
                self.endpoints.set_data(ex, ey)
            if self.rays is not None and origins is not None:
                ok = np.isfinite(ex)
                segs = np.stack(
                    (np.stack((origins[0].ravel(), origins[1].ravel()), -1), np.stack((ex, ey), -1)), 1
                )[ok]
                self.rays.set_segments(list(segs))

    def refresh(self) -> None:
        """Show the new state: redraw an on-screen figure, take a video frame if recording."""
        if not self.headless:
            self.fig.canvas.draw_idle()
            self.fig.canvas.flush_events()
        if self.recorder is not None:
            self.recorder.grab()

    def close_video(self) -> Optional[Path]:
        """Finish the video file (idempotent); return its path, or None when not recording."""
        if self.recorder is None:
            return None
        self.recorder.finish()
        return self.recorder.path
