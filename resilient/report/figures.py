"""The paper's figures and a results summary from an experiment log.

Works on any log of :mod:`resilient.method.log_writer`, from a dry run or back from the
testbed. Figures (the panels of the paper's Figs. 2-5), each saved as PNG
and PDF:

``a_trajectories``
    true trajectories of the single-integrator points, start (open circle),
    attack onsets (a cross on the attacked robot's path, labelled D for
    deception, S for DoS) and final positions (filled), the arena boundary,
    the consensus point (centroid) with the criterion's circle (0.4 m up to
    N = 8, the reachable radius of larger teams);
``b_detection``
    one row per robot, time across: a heat map per detector statistic (CUSUM
    ``S_k``, bias GLR, Bernoulli CUSUM ``G_k``, DoA CUSUM) of statistic /
    threshold (white 0, black 1, red above; each time bin shows its largest
    value), then the alarms (red deception, blue DoS) with each robot's
    attack windows outlined;
``c_phi``
    ``phi`` per robot and the team mean with the criterion's line and the attack
    windows shaded;
``d_modes``
    the protocol each robot ran at each step (P0, P1, P2 leader/follower).

Drawing uses :class:`matplotlib.figure.Figure` objects only (no pyplot
state), so it is safe headless and inside other programs. matplotlib is
imported when a figure is drawn, not when this module is imported.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from resilient.method.attacks.plan import window_step
from resilient.method.constants import CONSENSUS_HOLD_S, KIND_DECEPTION, KIND_DOS, KIND_NAMES

from .log_reader import Log, load_log

if TYPE_CHECKING:  # pragma: no cover
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

__all__ = [
    "consensus_distance_of",
    "summarize_log",
    "plot_trajectories",
    "plot_detection",
    "plot_phi",
    "plot_modes",
    "draw_all",
    "report",
    "KIND_COLORS",
    "ARENA_BOUNDARIES",
]

_KIND_LABELS = {KIND_DECEPTION: "deception", KIND_DOS: "DoS"}
#: Colour of each attack kind in every figure and the log's video (alarms, flags, attack windows).
KIND_COLORS = {KIND_DECEPTION: "tab:red", KIND_DOS: "tab:blue"}
_KIND_LETTER = {KIND_DECEPTION: "D", KIND_DOS: "S"}
_MODE_NAMES = ("P0", "P1", "P2 leader", "P2 follower", "W-MSR")
#: The Robotarium's arena ``(x_min, x_max, y_min, y_max)`` (m), as drawn.
ARENA_BOUNDARIES = (-1.6, 1.6, -1.0, 1.0)


# ----------------------------------------------------------------------------- numbers


def _criterion_of(log: Log) -> str:
    """Consensus criterion a log is judged by: centroid when collision avoidance was on (SPEC packing check)."""
    crit = log.meta.get("consensus_criterion")
    if crit in ("centroid", "pairwise"):
        return crit
    return "centroid" if log.meta.get("collision_avoidance", True) else "pairwise"


def consensus_distance_of(log: Log) -> float:
    """The consensus distance (m) a log is judged by: its team's ``consensus_tol_m``, else its criterion's radius."""
    from resilient.method.consensus_radius import consensus_radius

    value = log.config.get("consensus_tol_m") if isinstance(getattr(log, "config", None), dict) else None
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        return float(value)
    return consensus_radius(log.n_robots, _criterion_of(log))


def _team_setting(log: Log, key: str, default: float) -> float:
    value = log.config.get(key) if isinstance(getattr(log, "config", None), dict) else None
    return float(value) if isinstance(value, (int, float)) and not isinstance(value, bool) else default


def summarize_log(log: Log, *, tol: float | None = None, hold_s: float | None = None) -> dict[str, Any]:
    """Results of one logged run: consensus, detections, false alarms (definitions: :mod:`resilient.method.metrics`).

    Parameters
    ----------
    log : Log
        A loaded log.
    tol : float, optional
        Consensus distance (m); default :func:`consensus_distance_of` (the team's ``consensus_tol_m``,
        else the criterion's radius for the log's N: 0.4 m pairwise, the reachable radius centroid).
    hold_s : float, optional
        The criterion must hold over the last ``hold_s`` seconds after every attack has acted
        (:func:`resilient.method.metrics.consensus_held`); default the configuration's ``hold_s`` (else 1).

    Returns
    -------
    dict
        ``scenario``, ``defence``, ``consensus`` (bool), ``consensus_criterion``
        ("centroid": every robot within ``tol`` of the centroid of the true
        positions, used with collision avoidance on; "pairwise": every pair
        within ``tol``), ``consensus_tol_m``, ``time_to_consensus_s`` (None if
        not reached), ``max_pairwise_final_m``, ``max_centroid_distance_final_m``,
        ``attacked`` (0-based ids); per attacked robot (:class:`resilient.method.metrics.DetectionTally`)
        ``detection_delays_s`` (robot id -> delay or None), ``n_detected``,
        ``wrong_type``; ``detections`` (per attacked robot id, one entry per
        attack window, the same definitions applied to that window alone:
        ``type``, ``detected_type`` the first flag up in it or None, ``correct``,
        ``delay_s``), ``all_detected_correctly``, ``false_alarms``,
        ``exposure_robot_min`` and ``false_alarms_per_robot_minute``.
    """
    from resilient.method import metrics

    tol = consensus_distance_of(log) if tol is None else tol
    hold_s = _team_setting(log, "hold_s", CONSENSUS_HOLD_S) if hold_s is None else hold_s
    x = np.asarray(log["x"], dtype=np.float64)
    dt = log.dt
    crit = _criterion_of(log)
    windows = np.asarray(log["attack_windows"], dtype=np.float64).reshape(-1, 4)
    last_onset = max((window_step(float(w[2]), dt) for w in windows), default=-1)
    ttc = metrics.time_to_consensus(x, dt, tol=tol, hold_s=hold_s, criterion=crit, last_onset_step=last_onset)
    reached = bool(np.isfinite(ttc))
    out: dict[str, Any] = {
        "scenario": log.meta.get("scenario"),
        "defence": log.meta.get("defence"),
        "consensus": reached,
        "consensus_criterion": crit,
        "consensus_tol_m": tol,
        "consensus_hold_s": hold_s,
        "time_to_consensus_s": round(float(ttc), 3) if reached else None,
        "max_pairwise_final_m": round(float(metrics.pairwise_max(x[-1])), 4),
        "max_centroid_distance_final_m": round(float(metrics.centroid_max(x[-1])), 4),
        "mean_phi_final_m": round(float(np.asarray(log["phi"])[-1].mean()), 4),
    }
    out.update(_detections(log, windows))
    return out


def _detections(log: Log, windows: np.ndarray) -> dict[str, Any]:
    from resilient.method import metrics

    flag = np.asarray(log["flag"])
    k_steps, n = flag.shape
    dt = log.dt
    total = metrics.detection_outcome(flag, metrics.open_kinds_from_windows(windows, n, k_steps, dt), dt)
    # The same definitions on each window alone (its first flag, and the first flag of its type): the
    # windows of the attacked robots as a batch of one-robot runs, in one pass over the steps.
    rows = [row for robot in log.attacked for row in windows[windows[:, 0] == int(robot)]]
    detections: dict[str, list[dict[str, Any]]] = {str(int(robot)): [] for robot in log.attacked}
    if rows:
        flags = np.stack([flag[:, int(row[0])] for row in rows], axis=1)[..., None]  # (T, windows, 1)
        kinds = np.stack([metrics.open_kinds_from_windows(np.array([[0, row[1], row[2], row[3]]]), 1, k_steps, dt)
                          for row in rows], axis=1)
        per_window = metrics.detection_outcome(flags, kinds, dt)
        for w, row in enumerate(rows):
            kind, got = int(row[1]), int(per_window.first_flag_type[w, 0])
            detections[str(int(row[0]))].append(
                {
                    "type": KIND_NAMES[kind],
                    "onset_s": round(float(row[2]), 3),
                    "detected_type": KIND_NAMES.get(got),
                    "correct": got == kind,
                    "delay_s": round(float(per_window.delay_s[w, 0]), 3) if per_window.detected[w, 0] else None,
                }
            )
    attacked = [int(r) for r in log.attacked]
    exposure = float(total.exposure_robot_min)
    return {
        "attacked": attacked,
        "detection_delays_s": {
            str(r): round(float(total.delay_s[r]), 3) if total.detected[r] else None for r in attacked
        },
        "n_detected": int(sum(bool(total.detected[r]) for r in attacked)),
        "wrong_type": int(sum(bool(total.wrong_type[r]) for r in attacked)),
        "detections": detections,
        "all_detected_correctly": bool(detections) and all(e["correct"] for v in detections.values() for e in v),
        "false_alarms": int(total.false_alarms),
        "exposure_robot_min": round(exposure, 4),
        "false_alarms_per_robot_minute": round(float(total.false_alarms_per_robot_min), 4) if exposure > 0 else None,
    }


# ----------------------------------------------------------------------------- figures


def _figure(figsize: tuple[float, float]) -> Figure:
    from matplotlib.figure import Figure

    return Figure(figsize=figsize, layout="constrained")


def _figure_of(ax: Axes) -> Figure:
    """The top-level figure of ``ax`` (through any subfigure)."""
    from matplotlib.figure import Figure

    fig = ax.figure
    return fig if isinstance(fig, Figure) else fig.figure  # a SubFigure's .figure is its root Figure


def _colors(n: int) -> list[Any]:
    from matplotlib import colormaps

    cmap = colormaps["tab10" if n <= 10 else "tab20"]
    return [cmap(i % cmap.N) for i in range(n)]


def _shade_windows(ax: Axes, log: Log) -> None:
    """Shade each distinct attack window once (overlapping robots share a window), one legend entry per kind."""
    seen: set[tuple[int, float, float]] = set()
    labelled: set[int] = set()
    t_end = float(log.t[-1]) if log.n_steps else 0.0
    for _robot, kind, start, end in log["attack_windows"]:
        key = (int(kind), float(start), float(end))
        if key in seen:
            continue
        seen.add(key)
        label = None if key[0] in labelled else f"{_KIND_LABELS[key[0]]} attack"
        labelled.add(key[0])
        ax.axvspan(start, min(end, t_end), color=KIND_COLORS[key[0]], alpha=0.12, lw=0, label=label)


def plot_trajectories(log: Log, ax: Axes | None = None) -> Figure:
    """Trajectories with start, attack onsets, final positions and the consensus circle (paper Figs. 2-5 a)."""
    own = ax is None
    fig = _figure((7.6, 4.2)) if ax is None else _figure_of(ax)
    ax = ax or fig.add_subplot()
    x = log["x"]
    n = log.n_robots
    colors = _colors(n)
    xmin, xmax, ymin, ymax = ARENA_BOUNDARIES
    ax.plot([xmin, xmax, xmax, xmin, xmin], [ymin, ymin, ymax, ymax, ymin], color="0.6", lw=1)
    attacked = set(int(r) for r in log.attacked)
    for i in range(n):
        ls = "--" if i in attacked else "-"
        label = f"robot {i}" + (" (attacked)" if i in attacked else "")
        ax.plot(x[:, i, 0], x[:, i, 1], ls, color=colors[i], lw=1.2, label=label)
        ax.plot(*x[0, i], "o", mfc="none", color=colors[i], ms=6)
        ax.plot(*x[-1, i], "o", color=colors[i], ms=7, mec="k", mew=0.5)
        for kind, start, _ in log.windows_of(i):
            k = int(np.searchsorted(log.t, start))
            if k < log.n_steps:
                ax.plot(*x[k, i], "x", color="k", ms=8, mew=1.5)
                ax.annotate(_KIND_LETTER[int(kind)], x[k, i], textcoords="offset points", xytext=(4, 4), fontsize=8)
    c = x[-1].mean(axis=0)
    from matplotlib.patches import Circle

    radius = consensus_distance_of(log)
    ax.add_patch(Circle(c, radius, fill=False, ls=":", color="k", lw=1))
    ax.plot(*c, "+", color="k", ms=10)
    # "datalim": the axes keep the room constrained layout gave them (labels never clipped); the limits widen.
    ax.set_aspect("equal", adjustable="datalim")
    ax.margins(0.02)  # the arena's outline sets the limits (fixed limits would fight the aspect)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    title = log.meta.get("scenario") or (log.path.stem if log.path else "")
    ax.set_title(f"{title}: where the robots went (o start, filled: end, x: attack onset, D deception, S DoS)",
                 fontsize=9)
    from matplotlib.lines import Line2D

    handles, _ = ax.get_legend_handles_labels()
    handles += [Line2D([], [], color="k", ls=":", lw=1, label=f"{radius:.2f} m around\nthe final centroid (+)")]
    if own:  # beside the arena, where constrained layout makes room for it
        fig.legend(handles=handles, fontsize=7, loc="outside right center", frameon=False)
    else:
        ax.legend(handles=handles, fontsize=6, loc="upper right", framealpha=0.7)
    return fig


#: Time bins of the detection heat maps at most (each shows the largest value of its steps).
_HEAT_BINS = 400
_STAT_PANELS = (
    ("cusum", "CUSUM $S_k$\n(deception)"),
    ("glr", "bias GLR\n(deception)"),
    ("bernoulli", "Bernoulli $G_k$\n(DoS)"),
    ("doa", "DoA $D_k$\n(deception)"),
)


def _bin_max(values: np.ndarray, bins: int) -> np.ndarray:
    """``(K, N)`` -> ``(bins, N)``: the largest value of each run of consecutive steps (NaN-aware)."""
    k = values.shape[0]
    if k <= bins:
        return values
    edges = np.linspace(0, k, bins + 1).astype(int)
    out = np.full((bins, values.shape[1]), np.nan)
    for b in range(bins):
        chunk = values[edges[b]:edges[b + 1]]
        if chunk.size and np.isfinite(chunk).any():
            out[b] = np.nanmax(np.where(np.isfinite(chunk), chunk, -np.inf), axis=0)
    return out


def _window_boxes(ax: Axes, log: Log, t_end: float) -> None:
    """Outline each robot's attack windows on a robots-by-time panel (the ground truth the alarms answer)."""
    from matplotlib.patches import Rectangle

    for robot, kind, start, end in log["attack_windows"]:
        stop = min(float(end), t_end)
        ax.add_patch(Rectangle((float(start), float(robot) - 0.48), stop - float(start), 0.96, fill=False,
                               edgecolor="k", lw=1.0))
        ax.annotate(_KIND_LETTER[int(kind)], (float(start), float(robot)), xytext=(-3, 0), textcoords="offset points",
                    ha="right", va="center", fontsize=6)


def _robot_axis(ax: Axes, n: int) -> None:
    step = 1 if n <= 12 else 2 if n <= 24 else 5
    ax.set_yticks(range(0, n, step))
    ax.tick_params(axis="y", labelsize=7)
    ax.set_ylim(n - 0.5, -0.5)


def plot_detection(log: Log) -> Figure:
    """Which robot's detectors neared or crossed their thresholds when, and the alarms raised (paper Figs. 3-5 b).

    One row per robot, time across. Each statistic is a heat map of
    statistic / threshold (each time bin shows its largest value, so no
    crossing is hidden; above 1, red); the last panel shows the alarms (red
    deception, blue DoS, purple both) with each robot's attack windows
    outlined. The log does not say whether a deception alarm came from the
    CUSUM, the GLR or the DoA test, so alarms get their own panel.
    """
    from matplotlib import colormaps
    from matplotlib.colors import ListedColormap

    panels = [(k, label) for k, label in _STAT_PANELS if k in log.arrays]  # old logs have no GLR
    n, t = log.n_robots, log.t
    t_end = float(t[-1] + log.dt) if log.n_steps else log.dt
    extent = (0.0, t_end, n - 0.5, -0.5)
    row_h = max(1.0, 0.35 + 0.09 * n)  # room for a two-line label even with two robots
    fig = _figure((7.2, row_h * (len(panels) + 1) + 1.0))
    axes = fig.subplots(len(panels) + 1, 1, sharex=True)
    cmap = colormaps["Greys"].with_extremes(over="tab:red", bad="white")
    im = None
    for ax, (key, label) in zip(axes[:-1], panels, strict=True):
        stat = np.asarray(log[key], dtype=float)
        thr = np.broadcast_to(np.asarray(log.threshold(key), dtype=float), stat.shape)
        with np.errstate(divide="ignore", invalid="ignore"):
            ratio = np.where(thr > 0, stat / thr, np.nan)
        im = ax.imshow(_bin_max(ratio, _HEAT_BINS).T, aspect="auto", interpolation="nearest", cmap=cmap,
                       vmin=0.0, vmax=1.0, extent=extent)
        _robot_axis(ax, n)
        ax.set_ylabel(label, fontsize=8)
    if im is not None:
        cb = fig.colorbar(im, ax=list(axes[:-1]), extend="max", shrink=0.8, pad=0.01)
        cb.set_label("statistic / threshold\n(red: above it)", fontsize=8)
        cb.ax.tick_params(labelsize=7)
    alarms = axes[-1]
    code = np.asarray(log["alarm_deception"], dtype=int) + 2 * np.asarray(log["alarm_dos"], dtype=int)
    shown = _bin_max(code.astype(float), _HEAT_BINS)  # 3 (both) wins a bin over 1 or 2: no alarm hidden
    alarm_map = ListedColormap(["white", KIND_COLORS[KIND_DECEPTION], KIND_COLORS[KIND_DOS], "tab:purple"])
    alarms.imshow(shown.T, aspect="auto", interpolation="nearest", cmap=alarm_map, vmin=-0.5, vmax=3.5, extent=extent)
    _window_boxes(alarms, log, t_end)
    _robot_axis(alarms, n)
    alarms.set_ylabel("alarms", fontsize=8)
    alarms.set_xlabel("time (s)")
    alarms.set_xlim(0.0, t_end)
    from matplotlib.patches import Patch

    handles = [Patch(color=KIND_COLORS[KIND_DECEPTION], label="deception alarm"),
               Patch(color=KIND_COLORS[KIND_DOS], label="DoS alarm"),
               Patch(color="tab:purple", label="both"),
               Patch(fill=False, edgecolor="k", label="attack window (D deception, S DoS)")]
    fig.legend(handles=handles, loc="outside lower center", ncol=4, fontsize=7, frameon=False)
    axes[0].set_title("each robot (a row) over time: detector statistic / threshold, then the alarms", fontsize=9)
    return fig


def plot_phi(log: Log, ax: Axes | None = None) -> Figure:
    """``phi`` per robot with the consensus distance's line and the attack windows (paper Figs. 3-5 c)."""
    fig = _figure((7.6, 3.6)) if ax is None else _figure_of(ax)
    ax = ax or fig.add_subplot()
    colors = _colors(log.n_robots)
    _shade_windows(ax, log)
    phi = log["phi"]
    for i in range(log.n_robots):
        ax.plot(log.t, phi[:, i], color=colors[i], lw=1, label=f"robot {i}")
    ax.plot(log.t, phi.mean(axis=1), color="k", lw=1.6, label="team mean")
    tol = consensus_distance_of(log)
    ax.axhline(tol, color="k", ls="--", lw=1, label=f"{tol:.2f} m")
    ax.set_xlabel("time (s)")
    ax.set_ylabel(r"$\phi_{k,i}$ (m)")
    ax.set_ylim(bottom=0)
    ax.legend(fontsize=7, loc="center left", bbox_to_anchor=(1.01, 0.5), frameon=False)
    ax.set_title(r"estimate error plus distance to the centroid, $\phi = \|\hat x - x\| + \|\bar x - x\|$",
                 fontsize=9)
    return fig


def plot_modes(log: Log) -> Figure:
    """The protocol each robot ran over time (P0, P1, P2 leader, P2 follower, W-MSR), attack windows as bars."""
    from matplotlib.colors import ListedColormap

    fig = _figure((6.4, 0.6 + 0.3 * log.n_robots))
    ax = fig.add_subplot()
    mode = np.asarray(log["mode"], dtype=float).T
    cmap = ListedColormap(["0.92", "tab:red", "tab:green", "tab:blue", "tab:purple"])
    t_end = float(log.t[-1] + log.dt) if log.n_steps else log.dt
    im = ax.imshow(mode, aspect="auto", interpolation="nearest", cmap=cmap, vmin=-0.5, vmax=4.5,
                   extent=(0, t_end, log.n_robots - 0.5, -0.5))
    for robot, _kind, start, end in log["attack_windows"]:
        ax.plot([start, min(end, t_end)], [robot, robot], color="k", lw=2, solid_capstyle="butt")
    cb = fig.colorbar(im, ax=ax, ticks=range(len(_MODE_NAMES)))
    cb.ax.set_yticklabels(_MODE_NAMES, fontsize=7)
    ax.set_yticks(range(log.n_robots))
    ax.set_xlabel("time (s)")
    ax.set_ylabel("robot")
    ax.set_title("protocol per robot (black bars: attack windows)", fontsize=9)
    return fig


_FIGURES = (
    ("a_trajectories", plot_trajectories),
    ("b_detection", plot_detection),
    ("c_phi", plot_phi),
    ("d_modes", plot_modes),
)


def draw_all(
    log: Log,
    out_dir: str | os.PathLike[str],
    *,
    formats: Sequence[str] = ("png", "pdf"),
    dpi: int = 150,
) -> list[Path]:
    """Draw every figure of ``log`` into ``out_dir`` as ``<log stem>_<panel>.<format>``; return the paths."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    stem = log.path.stem if log.path is not None else str(log.meta.get("scenario") or "log")
    paths = []
    for name, draw in _FIGURES:
        fig = draw(log)
        for i, fmt in enumerate(formats):
            p = out / f"{stem}_{name}.{fmt}"
            fig.savefig(p, dpi=dpi)
            paths.append(p)
            if i == 0:
                # Laid out once, by the first format: the others reuse it (the layout cost as much as their draw,
                # and moved the axes by under 1 % of the figure from one format to the next).
                fig.set_layout_engine("none")
    return paths


def report(
    log_or_dir: str | os.PathLike[str],
    out_dir: str | os.PathLike[str] | None = None,
    *,
    formats: Sequence[str] = ("png", "pdf"),
) -> list[tuple[Path, list[Path], dict[str, Any]]]:
    """Draw the figures and summarise every log in a file or folder.

    Parameters
    ----------
    log_or_dir : path-like
        One ``.npz`` log, or a folder whose logs are all reported.
    out_dir : path-like, optional
        Where figures go; default the log's folder.

    Returns
    -------
    list of (log path, figure paths, summary)
    """
    from .log_reader import find_logs

    src = Path(log_or_dir)
    if src.is_dir():
        paths = find_logs(src)
        if not paths:
            raise FileNotFoundError(f"log_or_dir: no resilient log (.npz) in {src}")
    elif src.is_file():
        paths = [src]
    else:
        raise FileNotFoundError(f"log_or_dir: no such file or folder {src}")
    results = []
    for p in paths:
        log = load_log(p)
        figs = draw_all(log, out_dir if out_dir is not None else p.parent, formats=formats)
        results.append((p, figs, summarize_log(log)))
    return results
