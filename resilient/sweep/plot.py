"""Figures of a sweep: consensus rate against team size and against attack strength, with 95 % Wilson intervals.

Part of :mod:`resilient.sweep`. Uses matplotlib's object API
(``Figure``, no pyplot), so drawing never touches global state or opens a window.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from resilient.method.scenarios import RANDOM_DELAY_STEPS

from .strength import DEFAULT_STRENGTH, applies, parse_strength

__all__ = [
    "plot_consensus_rates",
    "plot_consensus_vs_strength",
    "strength_label",
    "plot_replay_traces",
    "DEFENCE_STYLE",
]

#: Label, colour and marker of each defence in every sweep figure.
DEFENCE_STYLE = {
    "none": ("no defence (P0)", "#7f7f7f", "s"),
    "wmsr": ("W-MSR", "#1f77b4", "^"),
    "switching": ("ours (switching)", "#d62728", "o"),
}


def _panel(
    ax: Any, summary: Sequence[Mapping[str, Any]], config: Any, fraction: float, attack: str, strength: str
) -> None:
    sizes = list(config.sizes)
    k = len(config.defences)
    # The defences of one N sit side by side over a third of the gap to the next N: close
    # enough to read as that N, apart enough that their intervals do not overlap.
    width = 0.35 * (min(b - a for a, b in zip(sizes, sizes[1:], strict=False)) if len(sizes) > 1 else 1.0)
    for j, defence in enumerate(config.defences):
        label, colour, marker = DEFENCE_STYLE[defence]
        xs, ys, lo, hi = [], [], [], []
        for n in sizes:
            row = next(
                (
                    r
                    for r in summary
                    if r["n"] == n and r["fraction"] == fraction and r["attack"] == attack and r["defence"] == defence
                    and r.get("strength", DEFAULT_STRENGTH) == strength
                ),
                None,
            )
            if row is None:
                continue
            xs.append(n + (j - (k - 1) / 2) * width / max(k - 1, 1))
            ys.append(row["consensus_rate"])
            # max(0, .): the CSV round trip may leave a rate a hair outside its own interval.
            lo.append(max(0.0, row["consensus_rate"] - row["ci_low"]))
            hi.append(max(0.0, row["ci_high"] - row["consensus_rate"]))
        if xs:
            # A thin line joins a defence's points so its trend against N reads at once.
            ax.errorbar(
                xs, ys, yerr=[lo, hi], fmt=marker, color=colour, label=label,
                capsize=3, markersize=6, elinewidth=1.4, linewidth=1.0, linestyle="-", alpha=0.9,
            )
    ax.set_xticks(sizes)
    ax.set_ylim(-0.04, 1.04)  # points at 0 or 1 keep their intervals visible
    ax.grid(True, axis="y", alpha=0.3)
    ax.tick_params(labelsize=11)


def _save(fig: Any, stem: Path) -> list[Path]:
    paths = []
    for ext in ("png", "pdf"):
        path = stem.parent / f"{stem.name}.{ext}"  # not with_suffix: "f0.25" has a dot
        fig.savefig(path, dpi=150, bbox_inches="tight")
        paths.append(path)
    return paths


def plot_consensus_rates(summary: Sequence[Mapping[str, Any]], config: Any, directory: Path) -> list[Path]:
    """Draw the consensus-rate figures of a sweep.

    One figure per compromised fraction (``consensus_rate_f<fraction>``), with
    one panel per attack kind, team size N on the x axis and the defences side
    by side with their 95 % Wilson intervals as error bars, plus all fractions
    in one grid (``consensus_rate``: rows = fractions). Each in PNG and PDF.
    These figures show the ``default`` strength level (or, without it, each
    attack's first level); with more than one level the figures of
    :func:`plot_consensus_vs_strength` are drawn too.

    Returns
    -------
    list of Path
        The files written.
    """
    from matplotlib.figure import Figure

    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    attacks, fractions = list(config.attacks), list(config.fractions)
    radii = sorted({float(r["consensus_radius_m"]) for r in summary if "consensus_radius_m" in r})
    span = f"{radii[0]:.2f} m" if len(radii) == 1 else f"{radii[0]:.2f}-{radii[-1]:.2f} m by N" if radii else "0.4 m"
    pairwise = config.criterion == "pairwise"
    crit = f"every pair within {span}" if pairwise else f"every robot within {span} of the centroid"
    paths: list[Path] = []

    def draw(rows_fractions: list[float], stem: str) -> None:
        nr, nc = len(rows_fractions), len(attacks)
        fig = Figure(figsize=(3.4 * nc + 0.6, 2.6 * nr + 0.9), layout="constrained")
        axes = fig.subplots(nr, nc, squeeze=False, sharex=True, sharey=True)
        for i, fraction in enumerate(rows_fractions):
            for j, attack in enumerate(attacks):
                ax = axes[i][j]
                _panel(ax, summary, config, fraction, attack, _base_level(config, attack))
                ax.set_title(f"{attack}, {fraction * 100:g} % compromised", fontsize=12)
                if j == 0:
                    ax.set_ylabel("consensus rate\n(fraction of runs)", fontsize=11)
                if i == nr - 1:
                    ax.set_xlabel("team size N (robots)", fontsize=11)
        handles, labels = axes[0][0].get_legend_handles_labels()
        if handles:
            fig.legend(handles, labels, loc="outside lower center", ncol=len(handles), frameon=False, fontsize=12)
        runs = max((int(r["runs"]) for r in summary), default=0)
        fig.suptitle(
            f"Consensus rate, {runs} runs per point, 95 % Wilson intervals ({crit})",
            fontsize=12,
        )
        paths.extend(_save(fig, directory / stem))

    for fraction in fractions:
        draw([fraction], f"consensus_rate_f{fraction:g}")
    if len(fractions) > 1:
        draw(fractions, "consensus_rate")
    if len(config.strengths) > 1:
        paths.extend(plot_consensus_vs_strength(summary, config, directory))
    return paths


def _base_level(config: Any, attack: str) -> str:
    levels = [s for s in config.strengths if applies(s, attack)]
    return DEFAULT_STRENGTH if DEFAULT_STRENGTH in levels else levels[0]


def _level_order(token: str) -> tuple[float, float, float]:
    s = parse_strength(token)
    mu = 0.5 if s.mu is None else s.mu  # the default DoS and deception levels (resilient.method.attacks)
    mag = 0.45 if s.magnitude is None else (s.magnitude[0] + s.magnitude[1]) / 2
    low, high = RANDOM_DELAY_STEPS
    delay = (low + high) / 2 if s.delay_steps is None else s.delay_steps  # the default draws d in a range
    return mu, mag, delay


def strength_label(token: str, attack: str) -> str:
    """Axis label of a strength level for ``attack``, e.g. ``"mu 0.95"``, ``"0.8-1.2 m"`` or ``"d 20"`` (steps)."""
    s = parse_strength(token)
    mu = 0.5 if s.mu is None else s.mu
    low, high = (0.3, 0.6) if s.magnitude is None else s.magnitude
    parts = []
    if attack in ("dos", "hybrid"):
        parts.append(f"mu {mu:g}")
    if attack in ("deception", "hybrid", "coordinated"):
        parts.append(f"{low:g}-{high:g} m")
    if attack == "delay":
        d_low, d_high = RANDOM_DELAY_STEPS
        parts.append(f"d {d_low}-{d_high}" if s.delay_steps is None else f"d {s.delay_steps}")  # control steps
    text = ", ".join(parts)
    return f"{text}\n(default)" if token == DEFAULT_STRENGTH else text


def plot_consensus_vs_strength(summary: Sequence[Mapping[str, Any]], config: Any, directory: Path) -> list[Path]:
    """Draw consensus rate against attack strength, one figure per compromised fraction.

    ``consensus_vs_strength_f<fraction>``: a row of panels per attack kind,
    a column per team size N; the x axis holds the attack's strength levels
    from weakest to strongest (DoS: stale probability mu; deception: bias
    magnitude range), the defences as lines with 95 % Wilson intervals.
    PNG and PDF. Callable from a script on a ``summary.csv`` read back
    (:func:`resilient.sweep.io.read_table`, numbers converted) or on
    :func:`resilient.sweep.table.summarise` rows.

    Returns
    -------
    list of Path
        The files written.
    """
    from matplotlib.figure import Figure

    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    attacks = [a for a in config.attacks if sum(applies(s, a) for s in config.strengths) > 1] or list(config.attacks)
    sizes, k = list(config.sizes), len(config.defences)
    paths: list[Path] = []
    for fraction in config.fractions:
        fig = Figure(figsize=(3.3 * len(sizes) + 0.6, 2.9 * len(attacks) + 0.9), layout="constrained")
        axes = fig.subplots(len(attacks), len(sizes), squeeze=False, sharey=True)
        for i, attack in enumerate(attacks):
            levels = sorted((s for s in config.strengths if applies(s, attack)), key=_level_order)
            for j, n in enumerate(sizes):
                ax = axes[i][j]
                for d, defence in enumerate(config.defences):
                    label, colour, marker = DEFENCE_STYLE[defence]
                    xs, ys, lo, hi = [], [], [], []
                    for x, level in enumerate(levels):
                        row = next((r for r in summary if r["n"] == n and r["fraction"] == fraction
                                    and r["attack"] == attack and r["defence"] == defence
                                    and r.get("strength", DEFAULT_STRENGTH) == level), None)
                        if row is None:
                            continue
                        xs.append(x + (d - (k - 1) / 2) * 0.12)  # side by side, intervals apart
                        ys.append(row["consensus_rate"])
                        lo.append(max(0.0, row["consensus_rate"] - row["ci_low"]))
                        hi.append(max(0.0, row["ci_high"] - row["consensus_rate"]))
                    if xs:
                        ax.errorbar(xs, ys, yerr=[lo, hi], fmt=marker, color=colour, label=label, capsize=3,
                                    markersize=5, elinewidth=1.2, linewidth=1.0, linestyle="-", alpha=0.9)
                ax.set_xticks(range(len(levels)), [strength_label(s, attack) for s in levels], fontsize=8)
                ax.set_ylim(-0.04, 1.04)
                ax.grid(True, axis="y", alpha=0.3)
                ax.set_title(f"{attack}, N = {n}", fontsize=11)
                if j == 0:
                    ax.set_ylabel("consensus rate", fontsize=10)
        handles, labels = axes[0][0].get_legend_handles_labels()
        if handles:
            fig.legend(handles, labels, loc="outside lower center", ncol=len(handles), frameon=False, fontsize=11)
        runs = max((int(r["runs"]) for r in summary), default=0)
        fig.suptitle(
            f"Consensus rate against attack strength, {fraction * 100:g} % compromised, "
            f"{runs} runs per point, 95 % Wilson intervals",
            fontsize=11,
        )
        paths.extend(_save(fig, directory / f"consensus_vs_strength_f{fraction:g}"))
    return paths



def plot_replay_traces(traces: Mapping[str, Any], steps: int, dt: float, key: str, directory: Path,
                       tol_m: float) -> list[Path]:
    """Trajectories and consensus error of one batched run's traces (``--barrier`` replays).

    The per-script log (with every detector statistic) is for
    single-integrator sweeps; with the barrier certificate this draws what
    the batched traces hold: true paths, flags, and the consensus criterion
    with its radius ``tol_m`` (m; the run's :attr:`SimResult.tol_m`, the
    reachable radius of its N behind the certificate).
    """
    import numpy as np
    from matplotlib.figure import Figure

    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    x = np.asarray(traces["x"])[0, :steps]
    flag = np.asarray(traces["flag"])[0, :steps]
    value = np.asarray(traces["criterion_value"])[0, :steps]
    t = np.arange(steps) * dt
    fig = Figure(figsize=(10, 4), layout="constrained")
    ax1, ax2 = fig.subplots(1, 2)
    for i in range(x.shape[1]):
        (line,) = ax1.plot(x[:, i, 0], x[:, i, 1], linewidth=1)
        ax1.plot(x[0, i, 0], x[0, i, 1], "o", color=line.get_color(), markersize=4)
        ax1.annotate(str(i), x[-1, i], fontsize=7)
        flagged = flag[:, i] > 0
        if flagged.any():
            ax1.plot(x[flagged, i, 0], x[flagged, i, 1], ".", color=line.get_color(), markersize=2)
    ax1.set_aspect("equal")
    ax1.set_xlabel("x (m)")
    ax1.set_ylabel("y (m)")
    ax1.set_title(f"{key}: true paths (dots: flagged)", fontsize=9)
    ax2.plot(t, value)
    ax2.axhline(tol_m, color="k", linestyle="--", linewidth=0.8, label=f"criterion radius {tol_m:.2f} m")
    ax2.legend(loc="upper right", fontsize=8)
    ax2.set_xlabel("t (s)")
    ax2.set_ylabel("consensus error (m)")
    ax2.grid(True, alpha=0.3)
    return _save(fig, directory / f"{key}_traces")
