"""Throughput of the batched team simulation (``resilient.simulation.batched.simulate``) per N and batch size.

Each row simulates ``--runs`` sweep-like runs of one team size N (random
initial positions with every robot in range of another, connected or not, as
``resilient sweep`` draws them; random attack schedules; the paper's
single-integrator team without collision avoidance; at most ``--max-steps``
steps, 910 = the sweep's 30 s) in batches of B, and reports

* runs/s and run-steps/s of the batched simulation, by process CPU time
  (what one sweep worker gets from a core of its own; on a shared machine
  wall time also counts the other processes) and by wall time;
* the share of that time spent in the part-1 functions the team step calls
  (``detection.detect_kernel`` and ``sensing.physical_measurements_kernel``, timed by
  wrapping them) and the runs/s of the rest alone ("ours alone");
* the references: the first ``--single`` of those runs simulated one at a
  time (B = 1, same engine, same numbers), its runs/s and the speed-up of
  the batch per run; and the first run stepped the way an experiment script
  steps (``team.Team`` with filterpy's Kalman bank, the sensor and attack
  functions, the single-integrator plant), for as many steps as the batch
  ran it, its runs/s and CPU ms per step (the team step with the sensor and
  attack layers and the plant around it) and of ``Team.step`` alone (target
  0.3 ms at N = 8, issues 14 and 21), the share of it in the DoA evidence
  (``resilient/method/detection/doa*.py``), ``Team.step`` again with numba's
  DoA rows lent (``RESILIENT_KERNEL=numba`` in ``resilient run``; loaded
  before the timing, with numba installed), and the numpy calls per
  ``Team.step``, all and in the DoA evidence (functions and array methods;
  ufuncs and operators are invisible to the profiler hook that counts them);
* the peak traced memory (tracemalloc) of the first 40 steps of a batch
  (the batch is largest at the start; finished runs are dropped later).

With ``--attack mix`` (default) run r cycles through deception / DoS / hybrid
and the fractions 25 / 50 / 75 %, the cells of the sweep; run r uses initial
positions and schedule from seed r and simulation seed 10,000 + r.

    python bench/team.py [--sizes 8 16 24] [--batch 200 500] [--runs 500] [--json PATH] [--quick]
"""

from __future__ import annotations

import os
import sys
import time
import tracemalloc

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from _timing import Column, benchmark_parser, environment, print_table, write_json  # noqa: E402

from resilient.method import constants, host_kernels, scenarios, team, team_step
from resilient.method.attacks import plan as attack_plan
from resilient.method.constants import TIME_STEP
from resilient.method.detection import detectors
from resilient.simulation import batched, kernels
from resilient.simulation.plant import run_model_loop

KINDS = ("deception", "dos", "hybrid")
FRACTIONS = (0.25, 0.5, 0.75)
DT = TIME_STEP


def make_runs(n: int, seeds: range, attack: str, fraction: float):
    """Initial positions (B, N, 2), stacked plans and generators of the runs with these seeds."""
    x0, plans, rngs = [], [], []
    for s in seeds:
        kind = KINDS[s % 3] if attack == "mix" else attack
        frac = FRACTIONS[(s // 3) % 3] if attack == "mix" else fraction
        x0.append(scenarios.random_initial_positions(n, np.random.default_rng(s), connected=False))
        plans.append(scenarios.random_schedule(n, frac, kind, np.random.default_rng(s)).compile(n, DT))
        rngs.append(np.random.default_rng(10_000 + s))
    return np.stack(x0), attack_plan.AttackPlan.stack(plans), rngs


class _Part1Timer:
    """Wraps the part-1 functions the team step calls and sums their wall time."""

    # The kernels the step calls (the checked names of older versions, so a checkout before
    # the kernels were split can be measured with this script too).
    names = ("detect_kernel", "physical_measurements_kernel")
    fallback = {"detect_kernel": "detect", "physical_measurements_kernel": "physical_measurements"}

    def __init__(self, clock=time.process_time) -> None:
        self.seconds = 0.0
        self.clock = clock
        self._orig: dict = {}

    def __enter__(self) -> _Part1Timer:
        for name in self.names:
            if not hasattr(team_step, name):
                name = self.fallback[name]
            fn = getattr(team_step, name)
            self._orig[name] = fn

            def timed(*a, _fn=fn, **kw):
                t0 = self.clock()
                try:
                    return _fn(*a, **kw)
                finally:
                    self.seconds += self.clock() - t0

            setattr(team_step, name, timed)
        return self

    def __exit__(self, *exc) -> None:
        for name, fn in self._orig.items():
            setattr(team_step, name, fn)


def script_loop(config, x0: np.ndarray, plan, rng: np.random.Generator, steps: int) -> None:
    """One run through the loop of the experiment scripts on the SI plant (``plant.run_model_loop``)."""
    run_model_loop(config, x0, plan, rng, steps)


def count_numpy_calls(config, x0: np.ndarray, plan, rng: np.random.Generator, steps: int) -> tuple[float, float]:
    """numpy calls per ``Team.step`` of the script loop: all of them, and those of the DoA (``detection/doa*.py``).

    Counted with a profiler hook, which sees numpy's functions and array methods
    (``np.where``, ``a.sum()``, ``np.zeros`` ...) but not ufunc calls or operators
    (``np.add``, ``a + b``): a lower bound, comparable between versions.
    """
    state = {"depth": 0, "steps": 0, "all": 0, "doa": 0}
    real_step = team.Team.step

    def hook(frame, event, arg) -> None:
        if event != "c_call" or not state["depth"]:
            return
        owner = getattr(arg, "__self__", None)
        if "numpy" in str(getattr(arg, "__module__", None) or "") or isinstance(owner, (np.ndarray, np.generic)):
            state["all"] += 1
            state["doa"] += os.path.basename(frame.f_code.co_filename).startswith("doa")

    def counted(self, *a, **kw):
        state["depth"] += 1
        state["steps"] += 1
        try:
            return real_step(self, *a, **kw)
        finally:
            state["depth"] -= 1

    setattr(team.Team, "step", counted)  # noqa: B010 - a counting wrapper, removed below
    sys.setprofile(hook)
    try:
        script_loop(config, x0, plan, rng, steps)
    finally:
        sys.setprofile(None)
        setattr(team.Team, "step", real_step)  # noqa: B010
    k = max(state["steps"], 1)
    return state["all"] / k, state["doa"] / k



def time_script_loop(config, x0, plan, rng, steps: int) -> tuple[float, float, float]:
    """CPU seconds of one script loop of ``steps`` steps: the whole loop, ``Team.step``, the DoA evidence in it."""
    team_step_s = [0.0]
    doa_s = [0.0]
    real_step = team.Team.step
    real_doa = detectors.doa_evidence

    def timed_step(self, *a, **kw):
        t0 = time.process_time()
        try:
            return real_step(self, *a, **kw)
        finally:
            team_step_s[0] += time.process_time() - t0

    def timed_doa(*a, **kw):
        t0 = time.process_time()
        try:
            return real_doa(*a, **kw)
        finally:
            doa_s[0] += time.process_time() - t0

    setattr(team.Team, "step", timed_step)  # noqa: B010 - a timing wrapper, removed below
    detectors.doa_evidence = timed_doa  # the name the detectors call (imported from doa)
    try:
        c0 = time.process_time()
        script_loop(config, x0, plan, rng, steps)
        c_script = time.process_time() - c0
    finally:
        setattr(team.Team, "step", real_step)  # noqa: B010
        detectors.doa_evidence = real_doa
    return c_script, team_step_s[0], doa_s[0]

def measure(config, n: int, batch: int, runs: int, max_steps: int, attack: str, fraction: float, single: int) -> dict:
    steps, cpu, wall = 0, 0.0, 0.0
    consensus = []
    with _Part1Timer() as p1:
        for start in range(0, runs, batch):
            # Drawing the scenarios is the sweep's work, not the simulation's: untimed.
            x0, plans, rngs = make_runs(n, range(start, min(runs, start + batch)), attack, fraction)
            c0, t0 = time.process_time(), time.perf_counter()
            res = batched.simulate(config, x0, plans, rngs, max_steps)
            cpu += time.process_time() - c0
            wall += time.perf_counter() - t0
            steps += int(res.end_step.sum())
            consensus.append(res.consensus)
            if start == 0:
                first_steps = res.end_step[0]
    cons = np.concatenate(consensus)

    # One at a time: the same first runs, B = 1 each.
    x0, plans, rngs = make_runs(n, range(single), attack, fraction)
    c_single = 0.0
    same = True
    for b in range(single):
        c0 = time.process_time()
        r1 = batched.simulate(config, x0[b : b + 1], plans.take([b]), [rngs[b]], max_steps)
        c_single += time.process_time() - c0
        same &= bool(r1.consensus[0] == cons[b])

    x0, plans, rngs = make_runs(n, range(1), attack, fraction)
    c_script, team_step_s, doa_s = time_script_loop(config, x0[0], plans.run(0), rngs[0], int(first_steps))
    lent_step_s = None
    if kernels.numba_available():
        # The same run with numba's DoA rows lent, as `resilient run` does with RESILIENT_KERNEL=numba; loaded first
        # (a run's one-time load is in bench/dryrun.py --kernels).
        x0, plans, rngs = make_runs(n, range(1), attack, fraction)
        kernels.lend_to_teams("numba")
        try:
            script_loop(config, x0[0], plans.run(0), rngs[0], 2)
            x0, plans, rngs = make_runs(n, range(1), attack, fraction)
            lent_step_s = time_script_loop(config, x0[0], plans.run(0), rngs[0], int(first_steps))[1]
        finally:
            host_kernels.install_doa_rows(None)
    x0, plans, rngs = make_runs(n, range(1), attack, fraction)
    calls, calls_doa = count_numpy_calls(config, x0[0], plans.run(0), rngs[0], min(int(first_steps), 200))

    # Peak memory of a full batch (first 40 steps: the batch only shrinks later).
    x0, plans, rngs = make_runs(n, range(batch), attack, fraction)
    tracemalloc.start()
    batched.simulate(config, x0, plans, rngs, min(40, max_steps))
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()

    rate = runs / cpu
    single_rate = single / c_single
    return {
        "N": n,
        "B": batch,
        "runs": runs,
        "mean_steps": steps / runs,
        "consensus": float(cons.mean()),
        "runs_per_s": rate,
        "run_steps_per_s": steps / cpu,
        "wall_runs_per_s": runs / wall,
        "part1_share": p1.seconds / cpu,
        "ours_alone_runs_per_s": runs / max(cpu - p1.seconds, 1e-9),
        "single_runs_per_s": single_rate,
        "speedup": rate / single_rate,
        "script_runs_per_s": 1.0 / c_script,
        "script_step_ms": 1e3 * c_script / max(int(first_steps), 1),
        "team_step_ms": 1e3 * team_step_s / max(int(first_steps), 1),
        "team_step_doa_ms": 1e3 * doa_s / max(int(first_steps), 1),
        "team_step_lent_ms": None if lent_step_s is None else 1e3 * lent_step_s / max(int(first_steps), 1),
        "numpy_calls_per_step": calls,
        "numpy_calls_doa_per_step": calls_doa,
        "script_speedup": rate * c_script,
        "single_matches": same,
        "peak_mb": peak / 2**20,
    }


def main(argv: list[str] | None = None) -> int:
    ap = benchmark_parser(__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[8, 12, 16, 20, 24])
    ap.add_argument("--batch", type=int, nargs="+", default=[500])
    ap.add_argument("--runs", type=int, default=None, help="runs per row (default: the batch size)")
    ap.add_argument("--max-steps", type=int, default=910, help="longest run (910 steps = the sweep's 30 s)")
    ap.add_argument("--attack", default="mix", choices=("mix",) + KINDS)
    ap.add_argument("--fraction", type=float, default=0.5, help="compromised fraction (not with --attack mix)")
    ap.add_argument("--defence", default="switching", choices=constants.DEFENCES)
    ap.add_argument("--single", type=int, default=3, help="runs simulated one at a time for the reference")
    a = ap.parse_args(argv)
    if a.quick:
        a.sizes, a.batch, a.single = a.sizes[:2], a.batch[:1], 1
    config = team_step.TeamConfig(defence=a.defence)
    rows = []
    for n in a.sizes:
        for b in a.batch:
            runs = a.runs or b
            rows.append(measure(config, n, b, runs, a.max_steps, a.attack, a.fraction, min(a.single, runs)))
            if len(rows) == 1:
                print_table(rows, _COLUMNS)
            else:
                print(_line(rows[-1]), flush=True)
    print()
    title = f"team.simulate, defence {a.defence}, attack {a.attack}, one process, rates per CPU second"
    print_table(rows, _COLUMNS, title=title)
    if a.json:
        write_json(
            a.json, rows, meta={**environment(), "defence": a.defence, "attack": a.attack, "max_steps": a.max_steps}
        )
    return 0


_COLUMNS = [
    Column("N", "N", "d"),
    Column("B", "B", "d"),
    Column("runs", "runs", "d"),
    Column("mean_steps", "steps/run", ".0f"),
    Column("consensus", "consensus", ".2f"),
    Column("runs_per_s", "runs/s", ".1f"),
    Column("run_steps_per_s", "run-steps/s", ".0f"),
    Column("wall_runs_per_s", "wall runs/s", ".1f"),
    Column("part1_share", "part-1 share", ".2f"),
    Column("ours_alone_runs_per_s", "ours alone runs/s", ".1f"),
    Column("single_runs_per_s", "1-at-a-time runs/s", ".2f"),
    Column("single_matches", "same result", ""),
    Column("speedup", "speed-up", ".0f"),
    Column("script_runs_per_s", "script-loop runs/s", ".2f"),
    Column("script_step_ms", "script-loop ms/step", ".3f"),
    Column("team_step_ms", "Team.step ms", ".3f"),
    Column("team_step_doa_ms", "of which DoA ms", ".3f"),
    Column("team_step_lent_ms", "Team.step ms, numba DoA lent", ".3f"),
    Column("numpy_calls_per_step", "np calls/step", ".0f"),
    Column("numpy_calls_doa_per_step", "of which DoA", ".0f"),
    Column("script_speedup", "speed-up vs script", ".0f"),
    Column("peak_mb", "peak MB", ".0f"),
]


def _line(row: dict) -> str:
    from _timing import format_table

    return format_table([row], _COLUMNS).splitlines()[-1]


if __name__ == "__main__":
    raise SystemExit(main())
