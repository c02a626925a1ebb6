"""Dry-run overrides of :mod:`rps` read from environment variables.

A script submitted to the testbed must run here unchanged, and the testbed
overrides ``show_figure`` and ``sim_in_real_time`` itself; these variables do
the same for a dry run (``resilient run`` sets them):

``RPS_HEADLESS=1``
    Draw on matplotlib's Agg canvas: the figure is still created when
    ``show_figure=True`` (``r._fig`` / ``r._axes_handle`` usable), no window opens.
``RPS_SHOW_FIGURE=0|1``
    Override ``show_figure``.
``RPS_REALTIME=0|1``
    Override ``sim_in_real_time`` (pacing sleeps, never busy-waits).
``RPS_VIDEO=path.mp4|path.gif``
    Record one frame per step to a video (forces the figure on, headless).
``RPS_REPORT=path.json``
    ``debug()`` also writes the machine-readable report there (atomically).
``RPS_QP=cvxopt``
    Solve the testbed's cvxopt problems (the start-up drive, the
    ``'testbed'`` certificates) with ``cvxopt.solvers.qp`` itself instead of
    its clone :mod:`rps.utilities._qp.coneqp` (same answers, bit for bit;
    the switch is the reference to check that against). Read by
    :func:`qp_backend` at each such solve.

The other variables are read when a :class:`~rps.robotarium.Robotarium` is built,
never at import. Booleans accept ``0/1``, ``true/false``, ``yes/no``,
``on/off`` (any case); an empty value means "not set". Anything else raises
:class:`rps.errors.ArgumentError` naming the variable.
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

from rps.errors import ArgumentError

__all__ = [
    "write_report_file",
    "ENV_HEADLESS",
    "ENV_SHOW_FIGURE",
    "ENV_REALTIME",
    "ENV_VIDEO",
    "ENV_REPORT",
    "ENV_QP",
    "QP_BACKENDS",
    "qp_backend",
    "DryRunSettings",
    "read_settings",
]

ENV_HEADLESS = "RPS_HEADLESS"
ENV_SHOW_FIGURE = "RPS_SHOW_FIGURE"
ENV_REALTIME = "RPS_REALTIME"
ENV_VIDEO = "RPS_VIDEO"
ENV_REPORT = "RPS_REPORT"
ENV_QP = "RPS_QP"
#: Values of ``RPS_QP``: ``'clone'`` (default, :mod:`rps.utilities._qp.coneqp`) or ``'cvxopt'``.
QP_BACKENDS = ("clone", "cvxopt")

_TRUE = {"1", "true", "yes", "on"}
_FALSE = {"0", "false", "no", "off"}
_VIDEO_SUFFIXES = (".mp4", ".gif")


def _flag(environ: Mapping[str, str], name: str) -> bool | None:
    raw = environ.get(name, "").strip()
    if raw == "":
        return None
    low = raw.lower()
    if low in _TRUE:
        return True
    if low in _FALSE:
        return False
    raise ArgumentError(f"{name}: expected 0 or 1 (or true/false, yes/no, on/off), got {raw!r}")


@dataclass(frozen=True)
class DryRunSettings:
    """The overrides in effect for one Robotarium.

    Attributes
    ----------
    headless : bool
        Draw on an Agg canvas, open no window.
    show_figure : bool or None
        Forced ``show_figure`` (None: the script's value).
    realtime : bool or None
        Forced ``sim_in_real_time`` (None: the script's value).
    video : pathlib.Path or None
        Video file to record (``.mp4`` or ``.gif``).
    report : pathlib.Path or None
        JSON file that ``debug()`` writes the validation report to.
    """

    headless: bool = False
    show_figure: bool | None = None
    realtime: bool | None = None
    video: Path | None = None
    report: Path | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.headless, bool):
            raise ArgumentError(f"headless: expected a bool, got {type(self.headless).__name__}")
        for field in ("show_figure", "realtime"):
            value = getattr(self, field)
            if value is not None and not isinstance(value, bool):
                raise ArgumentError(f"{field}: expected a bool or None, got {type(value).__name__}")
        if self.video is not None:
            if not isinstance(self.video, Path):
                raise ArgumentError(f"video: expected a pathlib.Path or None, got {type(self.video).__name__}")
            if self.video.suffix.lower() not in _VIDEO_SUFFIXES:
                raise ArgumentError(
                    f"{ENV_VIDEO}: expected a file name ending in .mp4 or .gif, got {str(self.video)!r}"
                )
        if self.report is not None and not isinstance(self.report, Path):
            raise ArgumentError(f"report: expected a pathlib.Path or None, got {type(self.report).__name__}")

    def resolve_show_figure(self, requested: bool) -> bool:
        """``show_figure`` after the overrides (a video needs the figure)."""
        if self.video is not None:
            return True
        return requested if self.show_figure is None else self.show_figure

    def resolve_realtime(self, requested: bool) -> bool:
        """``sim_in_real_time`` after the override."""
        return requested if self.realtime is None else self.realtime

    @property
    def draw_headless(self) -> bool:
        """True when drawing goes to an Agg canvas (headless mode or video recording)."""
        return self.headless or self.video is not None


def read_settings(environ: Mapping[str, str] | None = None) -> DryRunSettings:
    """Read the ``RPS_*`` variables (from ``os.environ`` unless ``environ`` is given).

    Raises
    ------
    rps.errors.ArgumentError
        A variable holds a value it does not accept; the message names it.
    """
    env = os.environ if environ is None else environ
    video = env.get(ENV_VIDEO, "").strip()
    report = env.get(ENV_REPORT, "").strip()
    return DryRunSettings(
        headless=bool(_flag(env, ENV_HEADLESS)),
        show_figure=_flag(env, ENV_SHOW_FIGURE),
        realtime=_flag(env, ENV_REALTIME),
        video=Path(video) if video else None,
        report=Path(report) if report else None,
    )


def qp_backend(environ: Mapping[str, str] | None = None) -> str:
    """The solver of the testbed's cvxopt problems: ``'clone'`` (``RPS_QP`` unset or empty) or ``'cvxopt'``.

    Raises
    ------
    rps.errors.ArgumentError
        ``RPS_QP`` holds another value (any case is accepted).
    """
    env = os.environ if environ is None else environ
    raw = env.get(ENV_QP, "").strip()
    if raw == "":
        return "clone"
    low = raw.lower()
    if low not in QP_BACKENDS:
        raise ArgumentError(f"{ENV_QP}: expected 'cvxopt' or 'clone' (or unset), got {raw!r}")
    return low


def write_report_file(path: Path, text: str) -> None:
    """Write the report ``text`` to ``path`` atomically (temporary file in the same folder, then rename).

    A reader (``resilient run``) sees the old file or the new one, never a
    partial write. rps carries its own copy of this so it depends on nothing
    outside itself.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            fh.write(text)
        os.chmod(tmp, 0o644)  # mkstemp makes 0600; a report is meant to be read by others
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise
