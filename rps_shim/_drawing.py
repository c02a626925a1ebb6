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


class _Outlines:
    """The robots' outlines at the latest poses, computed once per pose update and only when asked for.

    Parameters
    ----------
    half : float
        Half the side of a robot's square (m).
    poses : numpy.ndarray
        ``3 x N`` initial poses (m, rad).
    """

    def update(
        self,
        poses: np.ndarray,
        endpoints: Optional[np.ndarray] = None,
        origins: Optional[np.ndarray] = None,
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
