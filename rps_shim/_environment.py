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
``RPS_STARTUP_CACHE=0|1``
    ``0`` turns the start-up cache off (:mod:`rps._startup_cache`); on by default.
``RPS_CACHE_DIR=folder``
    Where that cache lives, instead of the per-user cache folder
    (:func:`default_cache_dir`).

The other variables are read when a :class:`~rps.robotarium.Robotarium` is built,
never at import. Booleans accept ``0/1``, ``true/false``, ``yes/no``,
``on/off`` (any case); an empty value means "not set". Anything else raises
:class:`rps.errors.ArgumentError` naming the variable.
"""

from __future__ import annotations

import functools
import os
import sys
import tempfile
import time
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
    "ENV_STARTUP_CACHE",
    "ENV_CACHE_DIR",
    "QP_BACKENDS",
    "default_cache_dir",
    "cache_entries",
    "installed_version",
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
ENV_STARTUP_CACHE = "RPS_STARTUP_CACHE"
ENV_CACHE_DIR = "RPS_CACHE_DIR"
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
    startup_cache : bool
        Remember start-up drives (``RPS_STARTUP_CACHE``, on unless ``0``).
    cache_dir : pathlib.Path or None
        The cache's folder (``RPS_CACHE_DIR``, else :func:`default_cache_dir`);
        None when no folder can be named (no home directory).
    """

    headless: bool = False
    show_figure: bool | None = None
    realtime: bool | None = None
    video: Path | None = None
    report: Path | None = None
    startup_cache: bool = True
    cache_dir: Path | None = None

    def __post_init__(self) -> None:
        for field in ("headless", "startup_cache"):
            if not isinstance(getattr(self, field), bool):
                raise ArgumentError(f"{field}: expected a bool, got {type(getattr(self, field)).__name__}")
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
        for field in ("report", "cache_dir"):
            value = getattr(self, field)
            if value is not None and not isinstance(value, Path):
                raise ArgumentError(f"{field}: expected a pathlib.Path or None, got {type(value).__name__}")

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
    cache_dir = env.get(ENV_CACHE_DIR, "").strip()
    return DryRunSettings(
        headless=bool(_flag(env, ENV_HEADLESS)),
        show_figure=_flag(env, ENV_SHOW_FIGURE),
        realtime=_flag(env, ENV_REALTIME),
        video=Path(video) if video else None,
        report=Path(report) if report else None,
        startup_cache=_flag(env, ENV_STARTUP_CACHE) is not False,
        cache_dir=Path(cache_dir).expanduser().absolute() if cache_dir else default_cache_dir(env),
    )


def default_cache_dir(environ: Mapping[str, str] | None = None, *, app: str = "rps") -> Path | None:
    """The per-user cache folder of ``app``: ``<the platform's cache folder>/<app>``, or None where there is none.

    Linux and other Unix: ``$XDG_CACHE_HOME/rps`` when ``XDG_CACHE_HOME`` is an
    absolute path, else ``~/.cache/rps``. macOS: ``~/Library/Caches/rps``
    (``XDG_CACHE_HOME`` first, when set). Windows: ``%LOCALAPPDATA%\\rps\\Cache``.
    ``RPS_CACHE_DIR`` replaces the whole path (see :func:`read_settings`).
    ``app`` names another program's folder under the same rules (the host
    tools of ``resilient`` keep their compiled kernels in their own).
    """
    env = os.environ if environ is None else environ
    xdg = env.get("XDG_CACHE_HOME", "").strip()
    if sys.platform == "win32":
        local = env.get("LOCALAPPDATA", "").strip()
        base = Path(local) if local else _home(env, "AppData", "Local")
        return None if base is None else base / app / "Cache"
    if xdg and os.path.isabs(xdg):
        return Path(xdg) / app
    base = _home(env, "Library", "Caches") if sys.platform == "darwin" else _home(env, ".cache")
    return None if base is None else base / app


def cache_entries(
    folder: str | os.PathLike[str], prefix: str, suffix: str, *, stale_s: float = 3600.0
) -> list[tuple[float, str, int]]:
    """A cache's entries in ``folder``, as ``(mtime, path, bytes)``; the dead writers' temporary files removed.

    Entries are the files ``<prefix>*<suffix>``; a writer's temporary file is
    ``.<prefix>*.tmp`` (what an atomic write beside its entry leaves), removed
    once older than ``stale_s`` seconds (its writer died). Other files are not
    touched, so caches share a folder. A folder that cannot be read gives no
    entries; a file gone meanwhile (another process evicting) is skipped.
    """
    now = time.time()
    found = []
    try:
        with os.scandir(folder) as it:
            for e in it:
                try:
                    if e.name.startswith(prefix) and e.name.endswith(suffix):
                        st = e.stat()
                        found.append((st.st_mtime, e.path, st.st_size))
                    elif e.name.startswith("." + prefix) and e.name.endswith(".tmp"):
                        if now - e.stat().st_mtime > stale_s:
                            os.unlink(e.path)
                except OSError:
                    continue
    except OSError:
        return []
    return found


def installed_version(name: str) -> str | None:
    """The version of the installed distribution ``name``, or None where it is not installed.

    Read from the name of its ``<name>-<version>.dist-info`` folder, the first
    on ``sys.path`` (the one ``importlib.metadata`` finds first): one listing
    of the path's folders per process and path, about 1 ms, where
    ``importlib.metadata``'s import alone costs 20-50 ms of every dry run.
    Where no such folder is found (an egg, a zip), ``importlib.metadata`` decides.
    """
    found = _dist_info_versions(tuple(sys.path)).get(_canonical(name))
    if found is not None:
        return found
    from importlib.metadata import PackageNotFoundError
    from importlib.metadata import version as metadata_version

    try:
        return metadata_version(name)
    except PackageNotFoundError:
        return None


def _canonical(project: str) -> str:
    import re

    return re.sub(r"[-_.]+", "_", project).lower()


@functools.lru_cache(maxsize=4)  # the rps and resilient keys ask for several names on one path
def _dist_info_versions(path: tuple[str, ...]) -> dict[str, str]:
    """Canonical project name -> version of every ``.dist-info`` folder on ``path``, the first one of each name."""
    versions: dict[str, str] = {}
    for entry in path:
        try:
            names = os.listdir(entry or ".")
        except OSError:  # not a folder (a zip), or gone
            continue
        for folder in names:
            if folder.endswith(".dist-info"):
                project, _, version = folder[: -len(".dist-info")].rpartition("-")
                if project:
                    versions.setdefault(_canonical(project), version)
    return versions


def _home(env: Mapping[str, str], *parts: str) -> Path | None:
    home = env.get("HOME", "").strip() or env.get("USERPROFILE", "").strip()
    if not home:
        try:
            home = str(Path.home())
        except (RuntimeError, KeyError):  # no home directory known for this user
            return None
    return Path(home).joinpath(*parts)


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
