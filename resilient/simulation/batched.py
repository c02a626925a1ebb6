"""The batched simulation: B runs of the team in lock-step (:func:`simulate`, :class:`SimResult`).

The plant is the paper's single integrator (no collision avoidance, as in
the paper's simulations) or the unicycle behind rps's barrier certificate
(``dynamics="unicycle"``). Every reported number is computed with
:mod:`resilient.method.metrics` (the same definitions as a script's log).

Host only (the Monte Carlo engine, the paper's simulations); rps is imported
only for ``dynamics="unicycle"``. The DoA rows are numpy's or the compiled
ones (``kernel``, :mod:`resilient.simulation.kernels`): the same numbers.
"""

from __future__ import annotations

import dataclasses
import os
from collections.abc import Sequence
from typing import Any

import numpy as np

from resilient.method import network
from resilient.method import supervisor as sv
from resilient.method.attacks.layer import attack_commands_kernel, attack_measurements_kernel, init_attack_state
from resilient.method.attacks.plan import AttackPlan
from resilient.method.metrics import DetectionTally, consensus_error, consensus_held
from resilient.method.sensing import measure_kernel, sensor_matrices
from resilient.method.streams import Streams
from resilient.method.team_step import DYNAMICS, TeamConfig, check_team_config, init_team_state, team_step_kernel
from resilient.method.validation import as_float_array, check_bool, check_choice, check_int

from . import kernels

__all__ = ["SimResult", "simulate"]

# ---------------------------------------------------------------------------
# Batched simulation


@dataclasses.dataclass(frozen=True, eq=False)
class SimResult:
    """Per-run results of :func:`simulate` (arrays over the B runs, in input order).

    Attributes
    ----------
    criterion : str
        Consensus criterion used ("pairwise" or "centroid"), with ``tol_m``.
    tol_m, hold_s, dt : float
    consensus : numpy.ndarray of bool, shape (B,)
        :func:`resilient.method.metrics.consensus_held` at the last step (the run ends there).
    time_to_consensus_s : numpy.ndarray, shape (B,)
        Start of the within-tolerance stretch (s); NaN without consensus
        (:func:`resilient.method.metrics.time_to_consensus` of the positions logged).
    max_pairwise_final_m, max_centroid_final_m : numpy.ndarray, shape (B,)
        Largest pairwise distance / distance to the centroid of the true
        positions at the end (m).
    end_step : numpy.ndarray of int, shape (B,)
        Steps simulated.
    duration_s : numpy.ndarray, shape (B,)
    attacked : numpy.ndarray of bool, shape (B, N)
    n_attacked : numpy.ndarray of int, shape (B,)
    detection_delay_s, detected, first_flag_type, wrong_type : numpy.ndarray, shape (B, N)
        ``delay_s``, ``detected``, ``first_flag_type``, ``wrong_type`` of
        :class:`resilient.method.metrics.DetectionOutcome` (the definitions are in
        :class:`resilient.method.metrics.DetectionTally`).
    n_detected : numpy.ndarray of int, shape (B,)
    false_alarms, observed_robot_min, false_alarms_per_robot_min : numpy.ndarray, shape (B,)
        ``false_alarms``, ``exposure_robot_min``, ``false_alarms_per_robot_min`` of the outcome.
    isolated_followers : numpy.ndarray of int, shape (B,)
        P2 followers with no path to a leader at the last step.
    connected_at_start : numpy.ndarray of bool, shape (B,)
    stalled : numpy.ndarray of bool, shape (B,)
        The run was ended early by the stall rule (``TeamConfig.stall_s``):
        no consensus, no progress.
    traces : dict of str to numpy.ndarray or None
        With ``record_traces``: ``x``, ``x_hat`` ``(B, T, N, 2)``, ``flag``,
        ``mode`` ``(B, T, N)``, ``alarm_deception``, ``alarm_dos``, ``stale``
        ``(B, T, N)``, ``criterion_value`` ``(B, T)``; steps after a run ended
        hold NaN / -1 / False.
    """

    criterion: str
    tol_m: float
    hold_s: float
    dt: float
    consensus: np.ndarray
    time_to_consensus_s: np.ndarray
    max_pairwise_final_m: np.ndarray
    max_centroid_final_m: np.ndarray
    end_step: np.ndarray
    duration_s: np.ndarray
    attacked: np.ndarray
    n_attacked: np.ndarray
    detection_delay_s: np.ndarray
    detected: np.ndarray
    first_flag_type: np.ndarray
    wrong_type: np.ndarray
    n_detected: np.ndarray
    false_alarms: np.ndarray
    observed_robot_min: np.ndarray
    false_alarms_per_robot_min: np.ndarray
    isolated_followers: np.ndarray
    connected_at_start: np.ndarray
    traces: dict | None = None
    stalled: np.ndarray | None = None

    @property
    def batch(self) -> int:
        """B."""
        return int(self.consensus.shape[0])

    @property
    def consensus_rate(self) -> float:
        """Fraction of runs with consensus."""
        return float(np.mean(self.consensus)) if self.batch else float("nan")


def _take(tree: Any, idx: np.ndarray) -> Any:
    """Index the leading (batch) axis of every array in a tree of NamedTuples, tuples, lists and dicts.

    Anything else (scalars, None, the user-defined attacks' objects) passes through.
    """
    if isinstance(tree, np.ndarray):
        return tree[idx]
    if isinstance(tree, tuple) and hasattr(tree, "_fields"):
        return type(tree)(*(_take(v, idx) for v in tree))
    if isinstance(tree, (tuple, list)):
        return type(tree)(_take(v, idx) for v in tree)
    if isinstance(tree, dict):
        return {k: _take(v, idx) for k, v in tree.items()}
    return tree


#: ``RESILIENT_BARRIER``: the ``--barrier`` plant's certificate. ``batched`` (default): one
#: :class:`~resilient.simulation.barrier.BatchBarrier` call per step; ``per-run``: one rps certificate per run
#: (the code before issue 21 item 5, kept as ``bench/sweep.py``'s reference; its rows differ in the last bits).
BARRIER_PATHS = ("batched", "per-run")


class _Unicycle:
    """The unicycle plant behind the barrier certificate with boundary (rps imported lazily: not a dependency)."""

    # ARobotarium constants (m, m/s): wheel radius, base length, wheel speed limit.
    _R, _L, _WHEEL = 0.016, 0.11, 0.2 / 0.016

    def __init__(self, x0: np.ndarray, dt: float, kernel: str | None = None):
        self.d = 0.05  # projection distance of the SI point (m), rps's default mapping
        self.dt = dt
        # Start heading +x; the pose sits d behind the SI point.
        self.poses = np.concatenate([x0 - np.array([self.d, 0.0]), np.zeros(x0.shape[:-1] + (1,))], axis=-1)
        self._headings()
        path = os.environ.get("RESILIENT_BARRIER", "").strip() or "batched"
        if path not in BARRIER_PATHS:
            raise ValueError(f"RESILIENT_BARRIER: expected one of {BARRIER_PATHS} (or unset), got {path!r}")
        self.per_run = _PerRunCertificates(x0.shape[0], self.d) if path == "per-run" else None
        if self.per_run is None:
            from .barrier import BatchBarrier

            self.barrier = BatchBarrier(x0.shape[0], x0.shape[1], kernel=kernel)

    def _headings(self) -> None:
        """``cos theta``, ``sin theta`` of the poses, once per step (elementwise: the same bits in any batch)."""
        th = self.poses[..., 2]
        self.cos, self.sin = np.cos(th), np.sin(th)

    def si_points(self) -> np.ndarray:
        return self.poses[..., :2] + self.d * np.stack([self.cos, self.sin], axis=-1)

    def take(self, idx: np.ndarray) -> None:
        self.poses, self.cos, self.sin = self.poses[idx], self.cos[idx], self.sin[idx]
        if self.per_run is not None:
            self.per_run.take(idx)
        else:
            self.barrier.take(idx)

    def certified(self, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(v, omega)`` ``(B, N)`` each: the SI velocities ``u`` of the points ``d`` ahead, mapped and certified."""
        if self.per_run is not None:
            cert = self.per_run(u, self.poses)
            return cert[0], cert[1]
        c, s = self.cos, self.sin
        dxu = np.empty(u.shape)
        dxu[..., 0] = c * u[..., 0] + s * u[..., 1]  # R(-theta) u = [v, d omega]
        dxu[..., 1] = (c * u[..., 1] - s * u[..., 0]) / self.d
        cert = self.barrier(dxu, self.poses, c, s)
        return cert[..., 0], cert[..., 1]

    def advance(self, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Certify and apply SI velocities ``u (B, N, 2)``; return the new SI points and the SI velocity applied.

        The applied SI velocity is the SI point's displacement over the step
        divided by ``dt``: with ``x+ = x + dt u`` it reproduces the plant's
        motion exactly, so the filter's prediction sees what the robot did.
        """
        before = self.si_points()
        v, w = self.certified(u)
        # Wheel saturation as on the robot: convert, clip, convert back (elementwise, the batch at once).
        wr = np.clip((2 * v + self._L * w) / (2 * self._R), -self._WHEEL, self._WHEEL)
        wl = np.clip((2 * v - self._L * w) / (2 * self._R), -self._WHEEL, self._WHEEL)
        v, w = self._R * (wr + wl) / 2, self._R * (wr - wl) / self._L
        th = self.poses[..., 2]
        new = np.empty_like(self.poses)
        new[..., 0] = self.poses[..., 0] + self.dt * v * self.cos
        new[..., 1] = self.poses[..., 1] + self.dt * v * self.sin
        new[..., 2] = np.mod(th + self.dt * w + np.pi, 2 * np.pi) - np.pi
        self.poses = new
        self._headings()
        after = self.si_points()
        return after, (after - before) / self.dt


class _PerRunCertificates:
    """The reference path (``RESILIENT_BARRIER=per-run``): rps's maps and one rps certificate per run, run by run.

    One certificate per run: rps's QP warm-starts from its previous call's active set, so a certificate
    shared by the runs of a batch would make a run's numbers depend on its batch; rps maps with complex
    products whose last bits depend on an element's place in the array on SIMD builds, so run by run.
    """

    def __init__(self, batch: int, d: float):
        from rps.utilities.barrier_certificates import create_uni_barrier_certificate_with_boundary
        from rps.utilities.transformations import create_si_to_uni_mapping

        self.si_to_uni, _ = create_si_to_uni_mapping(projection_distance=d)
        self.barriers = [create_uni_barrier_certificate_with_boundary() for _ in range(batch)]

    def take(self, idx: np.ndarray) -> None:
        self.barriers = [self.barriers[i] for i in np.asarray(idx).reshape(-1)]

    def __call__(self, u: np.ndarray, poses: np.ndarray) -> np.ndarray:
        """Certified ``[v; omega]`` ``(2, B, N)`` for the SI velocities ``u`` ``(B, N, 2)``."""
        B, N = u.shape[:2]
        cert = np.empty((2, B, N))
        for b in range(B):
            pose = poses[b].T
            cert[:, b] = self.barriers[b](self.si_to_uni(u[b].T, pose), pose)
        return cert


# Long: a third is the docstring; the loop is the batched step of docs/architecture.md with the stop rule
# and the compaction of finished runs beside it (each of those is a class of this module).
def simulate(
    config: TeamConfig,
    x0: np.ndarray,
    plans: AttackPlan,
    rngs: Sequence[np.random.Generator],
    max_steps: int,
    dynamics: str = "si",
    record_traces: bool = False,
    *,
    compact_every: int = 16,
    kernel: str | None = None,
) -> SimResult:
    """Simulate B runs of the team in lock-step.

    Each step: true positions -> ``sensing.measure`` -> ``attacks.attack_measurements``
    -> :func:`team_step` -> ``attacks.attack_commands`` -> plant. The plant is
    the model ``x+ = A x + B u_a + w`` (``dynamics="si"``, no collision
    avoidance, as in the paper's simulations) or the unicycle behind rps's
    barrier certificate with boundary (``"unicycle"``; the attacked command
    goes through the certificate, so an attack never bypasses it).

    A run ends when the consensus criterion has held for ``hold_s`` with every
    scheduled attack already started (consensus), when it has stalled (no
    progress for ``config.stall_s`` after its last onset; no consensus), or at
    ``max_steps``. Finished runs are dropped from the batch (every
    ``compact_every`` steps, or as soon as a quarter of the batch has
    finished) so they stop costing work.

    Parameters
    ----------
    config : TeamConfig
    x0 : array_like, shape (B, N, 2)
        Initial true positions (m), also the initial estimates.
    plans : AttackPlan
        Stacked plans, batch shape ``(B,)``.
    rngs : sequence of numpy.random.Generator
        One per run (its seed makes the run replayable).
    max_steps : int
        Longest run (steps).
    dynamics : {"si", "unicycle"}
    record_traces : bool
        Keep per-step traces (memory ``~ B * max_steps * N * 60`` bytes).
    compact_every : int
        Steps between batch compactions.
    kernel : {"numpy", "numba", "auto"}, optional
        Implementation of the DoA rows (:mod:`resilient.simulation.kernels`; the same
        numbers from each). Default: ``RESILIENT_KERNEL``, else ``auto``.

    Returns
    -------
    SimResult
    """
    config, x0, rngs, max_steps, dynamics, record_traces, compact_every = _check_inputs(
        config, x0, plans, rngs, max_steps, dynamics, record_traces, compact_every
    )
    B, N = x0.shape[0], x0.shape[1]
    criterion = config.criterion
    if criterion == "auto":
        criterion = "pairwise" if dynamics == "si" else "centroid"
    streams = Streams(rngs)
    state = init_team_state(config, x0)
    atk = init_attack_state(plans, config.model.m, config.model.p)
    plan = plans
    plant = _Plant(config, x0, dynamics, kernel)
    x = plant.x0
    state = state._replace(x_post=x.copy())
    out = _Outcome(plans, network.is_connected(network.disk_adjacency(x, config.radius)), max_steps)
    traces = _Traces(B, N, max_steps) if record_traces else None
    stop = _StopRule(config, criterion, plans, exact=record_traces)
    tally = DetectionTally((B, N), config.dt)
    ids = np.arange(B)  # original run ids of the live batch
    pending = np.zeros(B, bool)  # ended, waiting for the next compaction
    n_pending = 0
    sensor = sensor_matrices(config.model)
    doa_rows = kernels.doa_rows(kernel)
    for k in range(max_steps):
        y = measure_kernel(x, *sensor, streams)
        # The inputs were checked once above; the layers of a step run unchecked.
        y_a, stale, atk = attack_measurements_kernel(plan, k, y, atk, streams)
        u, state, rec = team_step_kernel(config, state, y_a, stale, x, streams, None, doa_rows)
        u_a, atk = attack_commands_kernel(u, atk, stale)
        dec_on, dos_on = plan.active(k)
        # Runs that ended are read out when they end; what the tally adds to them later is never read.
        tally.update(rec.flag, plan.kind_at(k))
        done, stuck, spread, value = stop.step(k, x, rec.mode, dec_on, dos_on)
        if traces is not None:
            traces.record(ids[~pending], ~pending, k, x, rec, stale, value)
        last = k == max_steps - 1
        newly = (done | stuck | last) & ~pending
        if newly.any():
            r_ = np.nonzero(newly)[0]
            out.finish(ids[r_], r_, k, done, stuck, stop.held, x, spread, rec.mode, tally, config)
            pending |= newly
            n_pending += r_.size
        if last or n_pending == pending.size:
            break
        # Plant (runs that just ended move too, until the next compaction). The filter predicts
        # the next step with the velocity the plant applied (after the actuator attack, behind
        # the certificate), not the one commanded.
        x, u_prev = plant.advance(x, u_a, streams)
        state = state._replace(u_prev=u_prev)
        if n_pending and ((k + 1) % compact_every == 0 or 4 * n_pending >= pending.size):
            keep = np.nonzero(~pending)[0]
            ids, x, pending, n_pending = ids[keep], x[keep], pending[keep], 0
            state, atk = _take(state, keep), _take(atk, keep)
            plan, streams = plan.take(keep), streams.take(keep)
            stop.take(keep)
            tally.take(keep)
            plant.take(keep)
    return out.result(criterion, config, None if traces is None else traces.arrays)


def _check_inputs(config, x0, plans, rngs, max_steps, dynamics, record_traces, compact_every):
    """Validate :func:`simulate`'s arguments; return them normalised."""
    config = check_team_config(config)
    x0 = as_float_array("x0", x0, ndim=3, trailing=(None, 2))
    B, N = x0.shape[0], x0.shape[1]
    if not isinstance(plans, AttackPlan):
        raise TypeError(f"plans: expected a stacked AttackPlan (AttackPlan.stack), got {type(plans).__name__}")
    if plans.batch_shape != (B,) or plans.n_robots != N:
        raise ValueError(
            f"plans: expected batch shape ({B},) and {N} robots like x0, got {plans.batch_shape} and {plans.n_robots}"
        )
    if abs(plans.dt - config.dt) > 1e-12:
        raise ValueError(f"plans: compiled for dt = {plans.dt} s, the team runs at dt = {config.dt} s")
    rngs = list(rngs)
    if len(rngs) != B:
        raise ValueError(f"rngs: expected {B} generators (one per run), got {len(rngs)}")
    return (
        config,
        x0,
        rngs,
        check_int("max_steps", max_steps, low=1),
        check_choice("dynamics", dynamics, DYNAMICS),
        check_bool("record_traces", record_traces),
        check_int("compact_every", compact_every, low=1),
    )


class _Plant:
    """The single integrator ``x+ = A x + B u_a (+ w)`` or the unicycle behind the certificate."""

    def __init__(self, config: TeamConfig, x0: np.ndarray, dynamics: str, kernel: str | None = None):
        self.model = config.model
        self.noise = config.process_noise
        self.chol_q = np.linalg.cholesky(self.model.Q)
        self.unicycle = _Unicycle(x0, config.dt, kernel) if dynamics == "unicycle" else None
        self.x0 = x0.copy() if self.unicycle is None else self.unicycle.si_points()

    def advance(self, x: np.ndarray, u_a: np.ndarray, streams: Streams) -> tuple[np.ndarray, np.ndarray]:
        """Next positions and the velocity the plant applied (what the filter predicts with)."""
        if self.unicycle is not None:
            return self.unicycle.advance(u_a)
        x = x @ self.model.A.T + u_a @ self.model.B.T
        if self.noise:
            x = x + streams.normal("process", (x.shape[-2], self.model.n)) @ self.chol_q.T
        return x, u_a

    def take(self, keep: np.ndarray) -> None:
        if self.unicycle is not None:
            self.unicycle.take(keep)


class _StopRule:
    """When a run ends: consensus (:func:`resilient.method.metrics.consensus_held`) or the stall rule.

    Judged on the positions at the start of each step (the samples a log
    holds). The centroid spread is a cheap lower bound of the pairwise error:
    only runs within tolerance of it pay for pairs (all of them with ``exact``,
    which traces need).
    """

    def __init__(self, config: TeamConfig, criterion: str, plans: AttackPlan, *, exact: bool):
        B, N = plans.batch_shape[0], plans.n_robots
        self.criterion, self.exact = criterion, exact
        self.tol, self.hold = config.consensus_distance_m(plans.n_robots, criterion), config.hold_steps
        self.stall, self.stall_tol = config.stall_steps, config.stall_tol_m
        # Start of the last scheduled attack window of each run (-1: no attack). Not the
        # robots' first onsets: a hybrid robot's DoS window starts after its deception one.
        self.last_onset = plans.last_start_step
        self.held = np.zeros(B, np.int64)
        self.ref = np.full(B, np.inf)  # centroid spread at the last progress (m)
        self.ref_k = np.zeros(B, np.int64)  # step of the last progress
        self.phase_prev = np.zeros((B, N), np.int8)  # mode and active attack kinds of each robot

    def step(self, k: int, x: np.ndarray, modes: np.ndarray, dec_on: np.ndarray, dos_on: np.ndarray):
        """``(done, stuck, spread, value)`` at step ``k``: consensus, stalled, centroid spread, criterion."""
        spread = consensus_error(x, "centroid")
        value = spread
        if self.criterion == "pairwise" and self.exact:
            value = consensus_error(x, "pairwise")
        elif self.criterion == "pairwise":
            near = spread <= self.tol
            value = spread.copy()
            if near.any():
                value[near] = consensus_error(x[near], "pairwise")
        ok = value <= self.tol
        self.held = np.where(ok, self.held + 1, 0)
        done = consensus_held(self.held, k, self.last_onset, self.hold)
        if not self.stall:
            return done, np.zeros_like(done), spread, value
        # Progress = the centroid spread fell by stall_tol below its value at the last progress.
        # The clock restarts until every attack has acted and whenever a robot switches protocol
        # (new dynamics: measured, a late deception alarm sends a split team to P1, which can
        # merge it); an attack window opening or closing changes the dynamics too.
        started = k > self.last_onset
        phase = modes + np.int8(8) * dec_on + np.int8(16) * dos_on
        switched = (phase != self.phase_prev).any(axis=-1)
        self.phase_prev = phase
        progress = ~started | switched | (spread < self.ref - self.stall_tol)
        self.ref = np.where(progress, spread, self.ref)
        self.ref_k = np.where(progress, k, self.ref_k)
        stuck = started & ~ok & (k - self.ref_k >= self.stall)
        return done, stuck, spread, value

    def take(self, keep: np.ndarray) -> None:
        self.held, self.ref, self.ref_k = self.held[keep], self.ref[keep], self.ref_k[keep]
        self.phase_prev, self.last_onset = self.phase_prev[keep], self.last_onset[keep]


class _Traces:
    """Per-step traces of :func:`simulate` (``record_traces``), by original run id."""

    def __init__(self, B: int, N: int, T: int):
        self.arrays = {
            "x": np.full((B, T, N, 2), np.nan),
            "x_hat": np.full((B, T, N, 2), np.nan),
            "flag": np.full((B, T, N), -1, np.int8),
            "mode": np.full((B, T, N), -1, np.int8),
            "alarm_deception": np.zeros((B, T, N), bool),
            "alarm_dos": np.zeros((B, T, N), bool),
            "stale": np.zeros((B, T, N), bool),
            "criterion_value": np.full((B, T), np.nan),
        }

    def record(self, tid, live, k, x, rec, stale, value) -> None:
        a = self.arrays
        a["x"][tid, k] = x[live]
        a["x_hat"][tid, k] = rec.x_hat[live]
        a["flag"][tid, k] = rec.flag[live]
        a["mode"][tid, k] = rec.mode[live]
        a["alarm_deception"][tid, k] = rec.alarm_deception[live]
        a["alarm_dos"][tid, k] = rec.alarm_dos[live]
        a["stale"][tid, k] = stale[live]
        a["criterion_value"][tid, k] = value[live]


class _Outcome:
    """Per-run results, by original run id, written as each run ends."""

    def __init__(self, plans: AttackPlan, connected_at_start: np.ndarray, max_steps: int):
        B, N = plans.batch_shape[0], plans.n_robots
        self.attacked = plans.attacked.copy()
        self.connected_at_start = connected_at_start
        self.end_step = np.full(B, max_steps, np.int64)
        self.consensus = np.zeros(B, bool)
        self.stalled = np.zeros(B, bool)
        self.t_cons = np.full(B, np.nan)
        self.final_pair = np.full(B, np.nan)
        self.final_centroid = np.full(B, np.nan)
        self.isolated = np.zeros(B, np.int64)
        self.delay = np.full((B, N), np.nan)
        self.detected = np.zeros((B, N), bool)
        self.first_flag_type = np.zeros((B, N), np.int8)
        self.wrong_type = np.zeros((B, N), bool)
        self.false_alarms = np.zeros(B, np.int64)
        self.observed_min = np.zeros(B)
        self.fa_rate = np.full(B, np.nan)

    def finish(self, rid, r_, k, done, stuck, held, x, spread, modes, tally: DetectionTally, config: TeamConfig):
        """Record the runs ``rid`` (rows ``r_`` of the live batch) ending at step ``k``."""
        self.end_step[rid] = k + 1
        self.consensus[rid] = done[r_]
        self.stalled[rid] = stuck[r_] & ~done[r_]
        self.t_cons[rid] = np.where(done[r_], (k + 1 - held[r_]) * config.dt, np.nan)
        det = tally.outcome(r_)
        self.delay[rid], self.detected[rid] = det.delay_s, det.detected
        self.first_flag_type[rid], self.wrong_type[rid] = det.first_flag_type, det.wrong_type
        self.false_alarms[rid], self.observed_min[rid] = det.false_alarms, det.exposure_robot_min
        self.fa_rate[rid] = det.false_alarms_per_robot_min
        self.final_pair[rid] = consensus_error(x[r_], "pairwise")
        self.final_centroid[rid] = spread[r_]
        fol = modes[r_] == sv.P2_FOLLOWER
        if fol.any():
            adj = network.disk_adjacency(x[r_], config.radius)
            reach = network.reachable_from(~fol, adj)
            self.isolated[rid] = (fol & ~reach).sum(axis=-1)

    def result(self, criterion: str, config: TeamConfig, traces: dict | None) -> SimResult:
        return SimResult(
            criterion=criterion,
            tol_m=config.consensus_distance_m(self.delay.shape[1], criterion),
            hold_s=config.hold_s,
            dt=config.dt,
            consensus=self.consensus,
            time_to_consensus_s=self.t_cons,
            max_pairwise_final_m=self.final_pair,
            max_centroid_final_m=self.final_centroid,
            end_step=self.end_step,
            duration_s=self.end_step * config.dt,
            attacked=self.attacked,
            n_attacked=self.attacked.sum(axis=-1),
            detection_delay_s=self.delay,
            detected=self.detected,
            first_flag_type=self.first_flag_type,
            wrong_type=self.wrong_type,
            n_detected=(self.detected & self.attacked).sum(axis=-1),
            false_alarms=self.false_alarms,
            observed_robot_min=self.observed_min,
            false_alarms_per_robot_min=self.fa_rate,
            isolated_followers=self.isolated,
            connected_at_start=self.connected_at_start,
            traces=traces,
            stalled=self.stalled,
        )
