"""Dry-run the five experiment scripts and write their results table to docs/scenarios.md.

For each scenario of the SPEC's table (no attack, undefended deception,
deception, DoS, hybrid) this runs ``experiments/<name>.py`` exactly as
``resilient run`` does (a subprocess on our rps, headless, no pacing), keeps
its folder under ``--runs`` (log, summary.json, figures) and tabulates:
consensus (with the criterion used: with collision avoidance on, every robot
within 0.4 m of the centroid - SPEC "Packing check"), time to consensus, the
final largest distance to the centroid and largest pairwise distance, each
attacked robot's detection (type and delay), false alarms, rps's verdict and
the wall time of the dry run (start-up included).

Run: ``python scripts/scenario_table.py [--runs runs/scenarios] [--duration 60] [--seed 1]``
(about a minute per scenario on a loaded 2-core machine; scenarios run two at a time).
The README's figure (docs/figures/) is ``<runs>/deception/deception_log_a_trajectories.png``;
``--figures-to docs/figures`` copies the deception figures (PNG) there.
"""

from __future__ import annotations

import argparse
import datetime as _dt
import platform
import shutil
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from resilient.method.config_io import atomic_write_text
from resilient.run import dry_run as runner

ROOT = Path(__file__).resolve().parents[1]
SCENARIOS = (
    ("no_attack", "none", "-"),
    ("undefended", "1, 3, 4, 7", "deception from 3 s, no defence"),
    ("deception", "0, 1, 3, 7", "deception from 3 s"),
    ("dos", "0, 1, 3, 4", "DoS from 3 s"),
    ("hybrid", "0, 2, 5, 6", "deception 3-8 s, DoS from 11 s"),
)
_SHORT = {"deception": "D", "dos": "S"}


def _run(name: str, runs: Path, duration: float, seed: int) -> dict:
    opts = runner.RunOptions(
        seed=seed, echo=False, figures=True, timeout_s=1800.0, env=(("RESILIENT_DURATION_S", repr(duration)),)
    )
    result = runner.run_script(ROOT / "experiments" / f"{name}.py", runs / name, opts)
    summary = runner.summarize(result, figures=True)
    runner.write_summary(summary, result.out_dir)
    return summary


def _detections(s: dict) -> str:
    parts = []
    for robot, entries in sorted((s.get("detections") or {}).items(), key=lambda kv: int(kv[0])):
        for e in entries:
            if e["detected_type"] is None:
                parts.append(f"{robot}: {_SHORT[e['type']]} missed")
            else:
                mark = "" if e["correct"] else f" (flagged {e['detected_type']})"
                delay = "-" if e["delay_s"] is None else f"{e['delay_s']:.2f} s"
                parts.append(f"{robot}: {_SHORT[e['type']]} {delay}{mark}")
    return "; ".join(parts) if parts else "-"


def _fmt(value, spec: str = ".2f", none: str = "-") -> str:
    return none if value is None else format(value, spec)


def table(summaries: dict[str, dict], duration: float, seed: int) -> str:
    """Markdown of the results (one row per scenario)."""
    head = (
        "| scenario | compromised (0-based) | attack | consensus | time to consensus (s) | "
        "max dist. to centroid (m) | largest pair (m) | detections: robot: type delay | "
        "false alarms | verdict | wall (s) |"
    )
    lines = [head, "|" + "---|" * 11]
    for name, robots, attack in SCENARIOS:
        s = summaries[name]
        cons = "yes" if s.get("consensus") else "no"
        lines.append(
            f"| {name} | {robots} | {attack} | {cons} | {_fmt(s.get('time_to_consensus_s'))} | "
            f"{_fmt(s.get('max_centroid_distance_final_m'))} | {_fmt(s.get('max_pairwise_final_m'))} | "
            f"{_detections(s)} | "
            f"{s.get('false_alarms', '-')} | {s.get('verdict')} | {_fmt(s.get('wall_time_s'), '.1f')} |"
        )
    return "\n".join(lines)


def page(summaries: dict[str, dict], duration: float, seed: int, runs: Path) -> str:
    """The whole docs/scenarios.md."""
    stamp = _dt.datetime.now(_dt.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    return f"""# The five experiments, dry-run

Produced by `python scripts/scenario_table.py --duration {duration:g} --seed {seed}` on {stamp}
({platform.python_implementation()} {platform.python_version()}, {platform.machine()}); each row is one dry run of
`experiments/<scenario>.py` on our `rps` (8 robots, {duration:g} s, headless, no real-time pacing), the same
as `resilient run experiments/<scenario>.py`. Logs, `summary.json` and figures of each run are in
`{runs}/<scenario>/`.

{table(summaries, duration, seed)}

- **consensus**: every robot within 0.4 m of the centroid of the true positions, held over the last
  second (the paper's consensus-point form; with the barrier certificate on, 8 robots cannot all be
  within 0.4 m of each other - see SPEC "Packing check"); *largest pair* is reported beside it.
- **time to consensus**: start of the final stretch in which the criterion holds, from the first
  control step (s).
- **detections**: per attacked robot (0-based), the attack type (D deception, S DoS) and the delay from
  its onset to the first flag of that type; "flagged X" marks a first flag of the wrong type.
- **false alarms**: flag raisings on robots outside their attack windows.
- **verdict**: rps's validation (collisions, boundary exits, actuator limits), as the testbed's `debug()`.
- **wall**: the whole dry run (interpreter start, imports, start-up drive, steps, log), on a 2-core
  machine shared with other jobs; see `python bench/dryrun.py` for timings side by side.
"""


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--runs", type=Path, default=ROOT / "runs" / "scenarios", help="folder of the runs")
    parser.add_argument("--duration", type=float, default=60.0, help="experiment length (s)")
    parser.add_argument("--seed", type=int, default=1, help="RESILIENT_SEED of every run")
    parser.add_argument("--out", type=Path, default=ROOT / "docs" / "scenarios.md", help="markdown file to write")
    parser.add_argument("--figures-to", type=Path, default=None, help="copy the deception run's PNG figures here")
    parser.add_argument("--jobs", type=int, default=2, help="scenarios run at the same time")
    args = parser.parse_args(argv)
    with ThreadPoolExecutor(max_workers=max(1, args.jobs)) as pool:
        futures = {name: pool.submit(_run, name, args.runs, args.duration, args.seed) for name, _, _ in SCENARIOS}
        summaries = {name: f.result() for name, f in futures.items()}
    try:
        runs_label = args.runs.resolve().relative_to(ROOT)
    except ValueError:
        runs_label = args.runs
    text = page(summaries, args.duration, args.seed, runs_label)
    atomic_write_text(args.out, text)
    print(table(summaries, args.duration, args.seed))
    print(f"\nwrote {args.out}")
    if args.figures_to is not None:
        args.figures_to.mkdir(parents=True, exist_ok=True)
        for png in sorted((args.runs / "deception").glob("deception_log_*.png")):
            shutil.copy2(png, args.figures_to / png.name)
            print(f"copied {png.name} -> {args.figures_to}")
    failed = [n for n, s in summaries.items() if s.get("returncode") != 0]
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
