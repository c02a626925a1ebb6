"""Operating curves of the detectors: false alarms per robot-minute against median detection delay.

For each detector, the sweep engine (:func:`resilient.sweep.driver.run_sweep`) runs
the same seeded scenarios once per threshold value with that detector alone
enabled (the other detectors' thresholds set to :data:`DISABLED`, a value no
statistic reaches) and the defence ``switching``. Each point is one sweep
cell: its pooled false alarms per robot-minute and the median delay over the
attacked robots it flagged, plus the share of attacked robots flagged. The
default threshold (``DetectionConfig``'s) is the chosen operating point and is
marked.

The detectors are data (:data:`DETECTORS`): the ``DetectionConfig`` field of
each threshold, the attack it is meant for, the values to sweep. When a
detector's field is renamed (the DoA test is being replaced), edit that table
or pass ``--field doa=NEW_FIELD`` and rerun.

Usage::

    python scripts/operating_curves.py --sizes 8,24 --runs 50 --out runs/operating-curves
    python scripts/operating_curves.py --detectors doa --values doa=10,20,30,45,70 --field doa=doa_threshold

Writes ``OUT/operating_curves.csv``, ``OUT/operating_curves.md`` and
``OUT/operating_curves.png``/``.pdf``; each point's sweep stays in
``OUT/<detector>/<value>/`` (rerunning resumes them).
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import math
import sys
from pathlib import Path
from typing import Any

__all__ = ["DETECTORS", "DISABLED", "Detector", "detection_overrides", "run_point", "run_curves", "plot_curves", "main"]

#: A threshold no detector statistic reaches in a 30 s run: the detector never alarms.
DISABLED = 1e12


@dataclasses.dataclass(frozen=True)
class Detector:
    """One detector of the curves.

    Attributes
    ----------
    field : str
        Its threshold's ``DetectionConfig`` field.
    attack : str
        The sweep attack it is meant to catch.
    values : tuple of float
        Thresholds to sweep (the default is added if missing).
    label : str
        Name in the table and figure.
    keep : tuple of str
        Other detectors (keys of :data:`DETECTORS`) left at their defaults
        instead of disabled, e.g. the Bernoulli CUSUM beside the DoA test
        under DoS, where the DoS flags come from the former and the false
        alarms from the latter.
    """

    field: str
    attack: str
    values: tuple[float, ...]
    label: str
    keep: tuple[str, ...] = ()


#: The detectors, by short name. Edit here after a detector's threshold field changes.
DETECTORS: dict[str, Detector] = {
    "cusum": Detector("cusum_threshold", "deception", (10.0, 15.0, 25.0, 40.0, 60.0), "residual CUSUM on z (tau)"),
    "glr": Detector("glr_threshold", "deception", (14.0, 20.0, 26.0, 35.0, 50.0), "bias GLR (h_glr)"),
    "doa": Detector(
        "doa_threshold", "deception", (10.0, 20.0, 30.0, 45.0, 70.0, 100.0, 150.0, 250.0), "DoA CUSUM (tau_doa)"
    ),
    "bernoulli": Detector("bernoulli_threshold", "dos", (4.0, 6.0, 10.0, 15.0, 25.0), "Bernoulli CUSUM (h)"),
    # The DoA test's false alarms beside DoS'd robots (the grid's largest source): DoS flags come from the
    # Bernoulli CUSUM at its default, so the delay axis is the Bernoulli's and the threshold moves the false alarms.
    "doa_dos": Detector(
        "doa_threshold", "dos", (30.0, 70.0, 150.0, 250.0, 400.0), "DoA CUSUM under DoS (Bernoulli on)",
        keep=("bernoulli",),
    ),
}

COLUMNS = (
    "detector",
    "field",
    "threshold",
    "default",
    "n",
    "attack",
    "runs",
    "false_alarms_per_robot_min",
    "detection_delay_median_s",
    "detected_share",
    "consensus_rate",
)


def detection_overrides(detectors: dict[str, Detector], name: str, value: float) -> dict[str, float]:
    """``DetectionConfig`` fields of one point: ``name`` at ``value``, every other detector disabled."""
    det = detectors[name]
    out = {d.field: DISABLED for key, d in detectors.items() if d.field != det.field and key not in det.keep}
    out[det.field] = float(value)
    return out


def _default_threshold(field: str) -> float:
    from resilient.method.detection.config import DetectionConfig

    return float(getattr(DetectionConfig(), field))


def run_point(
    detectors: dict[str, Detector], name: str, value: float, sizes: tuple[int, ...], runs: int, fraction: float,
    out: Path, workers: int,
) -> list[dict[str, Any]]:
    """Run one threshold value of one detector through the sweep engine; one row of :data:`COLUMNS` per N."""
    from resilient.cli.sweep import detection_team
    from resilient.sweep import driver, grid
    from resilient.sweep import table as sweep_table

    det = detectors[name]
    config = grid.SweepConfig(
        sizes=sizes, fractions=(fraction,), attacks=(det.attack,), defences=("switching",), runs=runs
    )
    folder = out / name / f"{value:g}"
    team = detection_team(detection_overrides(detectors, name, value))
    driver.run_sweep(config, folder, team=team, resume=True, workers=workers, progress=False, figures=False)
    summary = sweep_table.summarise(sweep_table.read_runs(folder), config)
    rows_by_n: dict[int, tuple[int, int]] = {}
    for row in sweep_table.read_runs(folder):
        a, d = rows_by_n.get(int(row["n"]), (0, 0))
        rows_by_n[int(row["n"])] = (a + int(row["n_attacked"]), d + int(row["n_detected"]))
    rows = []
    for s in summary:
        attacked, detected = rows_by_n[int(s["n"])]
        rows.append({
            "detector": name,
            "field": det.field,
            "threshold": float(value),
            "default": float(value) == _default_threshold(det.field),
            "n": int(s["n"]),
            "attack": det.attack,
            "runs": int(s["runs"]),
            "false_alarms_per_robot_min": float(s["false_alarms_per_robot_min"]),
            "detection_delay_median_s": float(s["detection_delay_median_s"]),
            "detected_share": detected / attacked if attacked else math.nan,
            "consensus_rate": float(s["consensus_rate"]),
        })
    return rows


def run_curves(
    detectors: dict[str, Detector], names: list[str], sizes: tuple[int, ...], runs: int, fraction: float, out: Path,
    workers: int = 1,
) -> list[dict[str, Any]]:
    """Every point of the curves of ``names``; the default threshold of each is always included."""
    rows: list[dict[str, Any]] = []
    for name in names:
        det = detectors[name]
        values = sorted(set(det.values) | {_default_threshold(det.field)})
        for value in values:
            rows.extend(run_point(detectors, name, value, sizes, runs, fraction, out, workers))
    return rows


def _fmt(value: Any) -> str:
    if isinstance(value, bool):
        return "**default**" if value else ""
    if isinstance(value, float):
        return "-" if math.isnan(value) else f"{value:.3g}"
    return str(value)


def markdown_table(rows: list[dict[str, Any]], detectors: dict[str, Detector]) -> str:
    """The curves as a markdown table (one line per detector, threshold and N)."""
    head = "| detector | threshold | N | runs | false alarms per robot-min | median delay (s) | flagged | consensus |"
    lines = [head, "| --- | --- | --- | --- | --- | --- | --- | --- |"]
    for r in rows:
        mark = " (default)" if r["default"] else ""
        lines.append(
            f"| {detectors[r['detector']].label} | {r['threshold']:g}{mark} | {r['n']} | {r['runs']} | "
            f"{_fmt(r['false_alarms_per_robot_min'])} | {_fmt(r['detection_delay_median_s'])} | "
            f"{_fmt(r['detected_share'])} | {_fmt(r['consensus_rate'])} |"
        )
    return "\n".join(lines) + "\n"


def plot_curves(rows: list[dict[str, Any]], detectors: dict[str, Detector], stem: Path) -> list[Path]:
    """One panel per detector: false alarms per robot-minute (log) against median delay, a line per N."""
    from matplotlib.figure import Figure

    names = list(dict.fromkeys(r["detector"] for r in rows))
    fig = Figure(figsize=(4.2 * len(names) + 0.4, 3.8), layout="constrained")
    axes = fig.subplots(1, len(names), squeeze=False, sharey=True)[0]
    colours = ("#1f77b4", "#d62728", "#2ca02c", "#9467bd")
    sizes = sorted({r["n"] for r in rows})
    for ax, name in zip(axes, names, strict=True):
        for c, n in zip(colours, sizes, strict=False):
            pts = sorted((r for r in rows if r["detector"] == name and r["n"] == n), key=lambda r: r["threshold"])
            # A point with no false alarm sits at the plot's floor so it stays visible on the log axis.
            # Beside a kept detector the delay is that detector's: the threshold is the informative axis.
            xs = [r["threshold"] if detectors[name].keep else r["detection_delay_median_s"] for r in pts]
            ys = [max(r["false_alarms_per_robot_min"], 1e-3) for r in pts]
            ax.plot(xs, ys, "o-", color=c, label=f"N = {n}", markersize=4)
            for r, x, y in zip(pts, xs, ys, strict=True):
                ax.annotate(f"{r['threshold']:g}", (x, y), fontsize=7, xytext=(3, 3), textcoords="offset points")
                if r["default"]:
                    ax.plot([x], [y], "*", color=c, markersize=14, markeredgecolor="k")
        ax.axhline(1 / 15, color="k", linestyle="--", linewidth=0.8)
        ax.set_yscale("log")
        ax.set_ylim(5e-4, 10.0)
        ax.set_title(f"{detectors[name].label}\n({detectors[name].attack})", fontsize=10)
        ax.set_xlabel("threshold" if detectors[name].keep else "median detection delay (s)")
        ax.grid(True, alpha=0.3)
    axes[0].set_ylabel("false alarms per robot-minute\n(dashed: 1 per 15 min; floor 1e-3 = none)")
    axes[0].legend(fontsize=8)
    fig.suptitle("Operating curves (labels: threshold; star: the default)", fontsize=11)
    paths = []
    for ext in ("png", "pdf"):
        path = stem.parent / f"{stem.name}.{ext}"
        fig.savefig(path, dpi=150, bbox_inches="tight")
        paths.append(path)
    return paths


def _pairs(texts: list[str], what: str) -> dict[str, str]:
    out = {}
    for text in texts:
        name, sep, value = text.partition("=")
        if not sep or name not in DETECTORS:
            raise SystemExit(
                f"operating_curves: --{what}: expected DETECTOR=..., DETECTOR among {', '.join(DETECTORS)}"
            )
        out[name] = value
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--detectors", default=",".join(DETECTORS), help=f"comma list among {', '.join(DETECTORS)}")
    parser.add_argument("--values", action="append", default=[], metavar="DET=V,V,...", help="threshold values")
    parser.add_argument("--field", action="append", default=[], metavar="DET=FIELD",
                        help="the DetectionConfig field of a detector's threshold (after a rename)")
    parser.add_argument("--sizes", default="8,24", help="team sizes (default 8,24)")
    parser.add_argument("--runs", type=int, default=50, help="runs per point (default 50)")
    parser.add_argument("--fraction", type=float, default=0.25, help="compromised fraction (default 0.25)")
    parser.add_argument("--workers", type=int, default=1, help="sweep worker processes (default 1)")
    parser.add_argument("--out", type=Path, default=Path("runs/operating-curves"), help="output folder")
    args = parser.parse_args(argv)
    detectors = dict(DETECTORS)
    for name, value in _pairs(args.values, "values").items():
        detectors[name] = dataclasses.replace(detectors[name], values=tuple(float(v) for v in value.split(",")))
    for name, field in _pairs(args.field, "field").items():
        detectors[name] = dataclasses.replace(detectors[name], field=field)
    names = [n.strip() for n in args.detectors.split(",")]
    bad = [n for n in names if n not in detectors]
    if bad:
        parser.error(f"--detectors: unknown detector {bad[0]!r} (choose from {', '.join(detectors)})")
    sizes = tuple(int(n) for n in args.sizes.split(","))
    args.out.mkdir(parents=True, exist_ok=True)
    rows = run_curves(detectors, names, sizes, args.runs, args.fraction, args.out, args.workers)
    with open(args.out / "operating_curves.csv", "w", newline="", encoding="utf-8") as fh:
        writer = csv.DictWriter(fh, fieldnames=COLUMNS, lineterminator="\n")
        writer.writeheader()
        writer.writerows(rows)
    table = markdown_table(rows, detectors)
    (args.out / "operating_curves.md").write_text(table, encoding="utf-8")
    sys.stdout.write(table)
    for path in plot_curves(rows, detectors, args.out / "operating_curves"):
        print(path)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
