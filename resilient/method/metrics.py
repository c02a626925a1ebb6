"""Metrics of a run and of a set of runs.

* :func:`phi` - the paper's performance function, per robot,
  ``phi_{k,i} = ||x_hat_{k,i} - x_{k,i}|| + ||x^d_k - x_{k,i}||`` with ``x^d_k``
  the centroid of the true positions (the paper's formula mixes indices);
  :func:`phi_team` its team mean.
* :func:`pairwise_max` / :func:`centroid_max` - the two consensus errors.
* :func:`consensus_reached` / :func:`time_to_consensus` - consensus = every pair
  within ``tol`` (0.4 m) (``criterion="pairwise"``, the paper's form; or every
  robot within ``tol`` of the centroid, ``"centroid"``, the form to use behind
  barrier certificates, SPEC "Packing check"), held for the last ``hold_s`` s.
* :func:`detection_delays` - per attacked robot, delay from the onset of its
  first attack to its first flag, and the flag type it got.
* :func:`false_alarms_per_robot_minute` - flag raises on robots not under attack.
* :func:`wilson_interval` - 95 % Wilson score interval of a rate.

This module runs on the testbed: standard library and numpy only.
"""

from __future__ import annotations

import math
from typing import Any, NamedTuple

import numpy as np

from .attacks.plan import AttackPlan, window_step
from .constants import CONSENSUS_HOLD_S, CONSENSUS_TOL_M, TIME_STEP
from .validation import as_float_array, check_choice, check_real

__all__ = [
    "phi",
    "phi_team",
    "pairwise_max",
    "centroid_max",
    "consensus_error",
    "hold_steps",
    "consensus_held",
    "consensus_reached",
    "time_to_consensus",
    "open_kinds",
    "open_kinds_from_windows",
    "DetectionOutcome",
    "DetectionTally",
    "detection_outcome",
    "DetectionDelays",
    "detection_delays",
    "flag_raises",
    "false_alarms_per_robot_minute",
    "wilson_interval",
]


def phi(x_hat: np.ndarray, x_true: np.ndarray) -> np.ndarray:
    """Performance function per robot (m).

    Parameters
    ----------
    x_hat, x_true : array_like, shape (..., N, 2)
        Estimates and true positions (m).

    Returns
    -------
    ndarray, shape (..., N)
    """
    x = as_float_array("x_true", x_true, trailing=(None, 2), min_ndim=2)
    xh = as_float_array("x_hat", x_hat)
    if xh.shape != x.shape:
        raise ValueError(f"x_hat: expected shape {x.shape} like x_true, got {xh.shape}")
    c = x.mean(axis=-2, keepdims=True)
    return np.linalg.norm(xh - x, axis=-1) + np.linalg.norm(c - x, axis=-1)


def phi_team(x_hat: np.ndarray, x_true: np.ndarray) -> np.ndarray:
    """Team mean of :func:`phi`, shape ``(...)`` (m)."""
    return phi(x_hat, x_true).mean(axis=-1)


def pairwise_max(x: np.ndarray) -> np.ndarray:
    """Largest pairwise distance ``max_ij ||x_i - x_j||`` (m): ``(..., N, 2) -> (...)``."""
    x = as_float_array("x", x, trailing=(None, 2), min_ndim=2)
    d = x[..., :, None, :] - x[..., None, :, :]
    return np.sqrt((d**2).sum(-1)).max(axis=(-1, -2))


def centroid_max(x: np.ndarray) -> np.ndarray:
    """Largest distance to the centroid ``max_i ||x_i - mean(x)||`` (m): ``(..., N, 2) -> (...)``."""
    x = as_float_array("x", x, trailing=(None, 2), min_ndim=2)
    return np.linalg.norm(x - x.mean(axis=-2, keepdims=True), axis=-1).max(axis=-1)


def consensus_error(x: np.ndarray, criterion: str = "pairwise") -> np.ndarray:
    """:func:`pairwise_max` or :func:`centroid_max` by ``criterion``."""
    check_choice("criterion", criterion, ("pairwise", "centroid"))
    return pairwise_max(x) if criterion == "pairwise" else centroid_max(x)


def _errors(history: np.ndarray, criterion: str) -> np.ndarray:
    """Accept positions ``(T, ..., N, 2)`` or per-step errors ``(T, ...)``; return errors ``(T, ...)``."""
    h = as_float_array("history", history, min_ndim=1)
    if h.ndim >= 3 and h.shape[-1] == 2:
        return consensus_error(h, criterion)
    check_choice("criterion", criterion, ("pairwise", "centroid"))
    return h


def hold_steps(hold_s: float, dt: float) -> int:
    """The consensus hold time in steps, ``round(hold_s / dt)`` (:attr:`TeamConfig.hold_steps` uses it)."""
    return int(round(check_real("hold_s", hold_s, low=0.0) / check_real("dt", dt, low=0.0, low_open=True)))


def consensus_held(streak: np.ndarray, k: int | np.ndarray, last_onset_step: np.ndarray | int, hold: int) -> np.ndarray:
    """The consensus rule at sample ``k``: the one definition behind :func:`time_to_consensus` and ``simulate``.

    Consensus holds at sample ``k`` (positions at the start of step ``k``) when
    the last ``hold`` samples (at least one) were all within tolerance *and*
    came after every attack had acted: the sample of step ``j`` is the first one
    an attack starting at step ``j - 1`` can move, so a streak counts from
    ``last_onset_step + 1``; a streak that began earlier is not lost.

    Parameters
    ----------
    streak : array_like of int, shape (...)
        Number of trailing samples, up to and including ``k``, within tolerance.
    k : int or array_like of int
        Sample index (step).
    last_onset_step : int or array_like of int, shape (...)
        First step of the last attack window to open (-1: no attack).
    hold : int
        Hold time in steps (:func:`hold_steps`).

    Returns
    -------
    ndarray of bool, shape (...)
    """
    return np.minimum(streak, np.asarray(k) - last_onset_step) >= max(int(hold), 1)


def time_to_consensus(
    history: np.ndarray,
    dt: float,
    tol: float = CONSENSUS_TOL_M,
    hold_s: float = CONSENSUS_HOLD_S,
    criterion: str = "pairwise",
    last_onset_step: int | np.ndarray = -1,
) -> np.ndarray:
    """Start (s) of the final within-tolerance stretch, if :func:`consensus_held` holds at the last sample.

    Parameters
    ----------
    history : array_like, shape (T, ..., N, 2) or (T, ...)
        True positions at the start of each step, or the per-step consensus error (m) already computed.
    dt : float
        Step (s).
    tol : float
        Consensus tolerance (m); 0.4 in the paper.
    hold_s : float
        The error must have been within ``tol`` for the last ``hold_s`` s (:func:`hold_steps` of them).
    criterion : {"pairwise", "centroid"}
    last_onset_step : int or array_like of int, shape (...)
        First step of the last attack window to open (-1, the default: no attack); the hold
        counts only samples after it (:func:`consensus_held`).

    Returns
    -------
    ndarray, shape (...)
        Seconds from step 0 (``s * dt``, ``s`` the first sample of the stretch); NaN where
        consensus does not hold at the end.
    """
    dt = check_real("dt", dt, low=0.0, low_open=True)
    tol = check_real("tol", tol, low=0.0, low_open=True)
    hold = hold_steps(hold_s, dt)
    e = _errors(history, criterion)
    T = e.shape[0]
    viol = ~(e <= tol)
    # Index of the last violation; the final stretch starts right after it.
    last_bad = np.where(viol.any(axis=0), T - 1 - np.argmax(viol[::-1], axis=0), -1)
    start = last_bad + 1
    reached = consensus_held(T - start, T - 1, np.asarray(last_onset_step), hold) & (start < T)
    return np.where(reached, start * dt, np.nan)


def consensus_reached(
    history: np.ndarray,
    dt: float,
    tol: float = CONSENSUS_TOL_M,
    hold_s: float = CONSENSUS_HOLD_S,
    criterion: str = "pairwise",
    last_onset_step: int | np.ndarray = -1,
) -> np.ndarray:
    """Whether consensus holds at the end of the record (bool, ``(...)``); arguments as :func:`time_to_consensus`."""
    return ~np.isnan(time_to_consensus(history, dt, tol, hold_s, criterion, last_onset_step))


def flag_raises(flag_history: np.ndarray) -> np.ndarray:
    """``(T, ..., N)`` bool: steps where a robot's flag goes from 0 to non-zero (step 0 counts if flagged)."""
    f = np.asarray(flag_history)
    if f.ndim < 2 or f.dtype.kind not in "iub":
        raise ValueError(f"flag_history: expected an integer array of shape (T, ..., N), got {f.dtype} {f.shape}")
    prev = np.concatenate([np.zeros_like(f[:1]), f[:-1]], axis=0)
    return (f != 0) & (prev == 0)


def open_kinds(plan: AttackPlan, n_steps: int) -> np.ndarray:
    """``(T, ..., N)`` int8: the bit set of the attack windows open on each robot at each step (1 deception, 2 DoS)."""
    if not isinstance(plan, AttackPlan):
        raise TypeError(f"plan: expected an AttackPlan, got {type(plan).__name__}")
    steps = np.arange(int(n_steps)).reshape((-1,) + (1,) * (len(plan.batch_shape) + 1))
    return plan.kind_at(steps)


def open_kinds_from_windows(windows: np.ndarray, n_robots: int, n_steps: int, dt: float) -> np.ndarray:
    """:func:`open_kinds` of a log's ``attack_windows`` rows ``(robot, kind, start_s, end_s)``, shape ``(T, N)``.

    Window edges become steps as :meth:`AttackSchedule.compile` makes them (first step ``k`` with
    ``k dt >= t``), so a log and the plan of its schedule give the same array.
    """
    w = np.asarray(windows, dtype=np.float64).reshape(-1, 4)
    out = np.zeros((int(n_steps), int(n_robots)), np.int8)
    k = np.arange(int(n_steps))
    for robot, kind, start, end in w:
        first, stop = window_step(start, dt), window_step(None if math.isinf(end) else end, dt)
        out[(k >= first) & (k < stop), int(robot)] |= np.int8(kind)
    return out


class DetectionOutcome(NamedTuple):
    """Detection outcome of runs (arrays; robot axis last where it has one). See :class:`DetectionTally`.

    Attributes
    ----------
    detected : ndarray of bool, shape (..., N)
        A flag of the right type was up while a window was open on the robot.
    delay_s : ndarray of float, shape (..., N)
        Step of that flag minus the robot's onset (first open step), times dt (s); NaN where not detected.
    first_flag_type : ndarray of int8, shape (..., N)
        Type of the first flag up while a window was open (0 if none).
    wrong_type : ndarray of bool, shape (..., N)
        That first flag named no attack open on the robot at that step.
    false_alarms : ndarray of int, shape (...)
        Flag raisings (0 -> type) on robots with no window open at that step.
    exposure_robot_min : ndarray of float, shape (...)
        Robot-minutes with no window open: where a false alarm can happen.
    false_alarms_per_robot_min : ndarray of float, shape (...)
        ``false_alarms / exposure_robot_min``; NaN without exposure.
    """

    detected: np.ndarray
    delay_s: np.ndarray
    first_flag_type: np.ndarray
    wrong_type: np.ndarray
    false_alarms: np.ndarray
    exposure_robot_min: np.ndarray
    false_alarms_per_robot_min: np.ndarray


class DetectionTally:
    """Detection and false alarms, one step at a time: the single definition used everywhere.

    ``simulate`` feeds it step by step (with its batch compactions, :meth:`take`),
    :func:`detection_outcome` feeds it a whole log. Per step ``k`` it receives each
    robot's flag (0 none, 1 deception, 2 DoS) and the bit set of the attack windows
    open on it at ``k`` (:func:`open_kinds`). Definitions (docs/method.md, "Reported numbers"):

    * *onset*: the robot's first step with a window open;
    * *detected*: a flag naming an open attack (``flag & kinds != 0``) is up at some
      step in a window; *delay* = that first step minus the onset (s);
    * *correct type*: the first flag up in a window names an open attack (else ``wrong_type``);
    * *false alarm*: a flag raising (0 -> type) on a robot with no window open at that
      step, counted per robot-minute of *exposure* (robot-steps with no window open).

    Parameters
    ----------
    shape : tuple of int
        ``(..., N)``: batch shape and robots.
    dt : float
        Step (s).
    """

    def __init__(self, shape: tuple[int, ...], dt: float):
        self.dt = check_real("dt", dt, low=0.0, low_open=True)
        shape = tuple(int(s) for s in shape)
        self.k = 0
        self._prev = np.zeros(shape, np.int8)
        self._onset = np.full(shape, -1, np.int64)
        self._first = np.full(shape, -1, np.int64)
        self._first_type = np.zeros(shape, np.int8)
        self._wrong = np.zeros(shape, bool)
        self._detect = np.full(shape, -1, np.int64)
        self._alarms = np.zeros(shape[:-1], np.int64)
        self._exposed = np.zeros(shape[:-1], np.int64)

    def update(self, flag: np.ndarray, kinds: np.ndarray) -> None:
        """Account step ``self.k``: flags ``(..., N)`` int and open kinds ``(..., N)`` int (bit set)."""
        flag = np.asarray(flag)
        kinds = np.asarray(kinds)
        up = flag != 0
        open_ = kinds != 0
        self._onset = np.where(open_ & (self._onset < 0), self.k, self._onset)
        closed = ~open_
        self._alarms += (up & (self._prev == 0) & closed).sum(axis=-1)
        self._exposed += closed.sum(axis=-1)
        in_window = up & open_
        if in_window.any():
            named = (flag & kinds) != 0
            first = in_window & (self._first < 0)
            self._first = np.where(first, self.k, self._first)
            self._first_type = np.where(first, flag, self._first_type).astype(np.int8)
            self._wrong |= first & ~named
            self._detect = np.where(in_window & named & (self._detect < 0), self.k, self._detect)
        self._prev = flag.astype(np.int8)
        self.k += 1

    def take(self, idx: np.ndarray) -> None:
        """Keep the runs ``idx`` of the leading (batch) axis (``simulate``'s compaction)."""
        for name in ("_prev", "_onset", "_first", "_first_type", "_wrong", "_detect", "_alarms", "_exposed"):
            setattr(self, name, getattr(self, name)[idx])

    def outcome(self, rows: np.ndarray | slice | None = None) -> DetectionOutcome:
        """The outcome so far (of the batch rows ``rows``, all by default)."""
        sel: Any = Ellipsis if rows is None else rows
        detect, onset = self._detect[sel], self._onset[sel]
        exposure = self._exposed[sel] * self.dt / 60.0
        alarms = self._alarms[sel]
        with np.errstate(invalid="ignore", divide="ignore"):
            rate = np.where(exposure > 0, alarms / np.where(exposure > 0, exposure, 1.0), np.nan)
        detected = detect >= 0
        return DetectionOutcome(
            detected=detected,
            delay_s=np.where(detected, (detect - onset) * self.dt, np.nan),
            first_flag_type=self._first_type[sel].copy(),
            wrong_type=self._wrong[sel].copy(),
            false_alarms=alarms.copy(),
            exposure_robot_min=exposure,
            false_alarms_per_robot_min=rate,
        )


def detection_outcome(flag_history: np.ndarray, kinds: np.ndarray, dt: float) -> DetectionOutcome:
    """:class:`DetectionTally` over a whole record.

    Parameters
    ----------
    flag_history : array_like of int, shape (T, ..., N)
        Flags per step (a log's ``flag``).
    kinds : array_like of int, shape (T, ..., N)
        Attack windows open per step (:func:`open_kinds`, :func:`open_kinds_from_windows`).
    dt : float
        Step (s).

    Returns
    -------
    DetectionOutcome
    """
    f = np.asarray(flag_history)
    kk = np.asarray(kinds)
    if f.dtype.kind not in "iu" or f.ndim < 2:
        raise ValueError(f"flag_history: expected an integer array of shape (T, ..., N), got {f.dtype} {f.shape}")
    if kk.shape != f.shape or kk.dtype.kind not in "iu":
        raise ValueError(
            f"kinds: expected an integer array of shape {f.shape} like flag_history, got {kk.dtype} {kk.shape}"
        )
    tally = DetectionTally(f.shape[1:], dt)
    for k in range(f.shape[0]):
        tally.update(f[k], kk[k])
    return tally.outcome()


class DetectionDelays(NamedTuple):
    """Per-robot detection outcome of attacked robots (arrays ``(..., N)``), from :class:`DetectionTally`.

    Attributes
    ----------
    attacked : ndarray of bool
        The robot has an attack window.
    detected, delay_s, wrong_type : ndarray
        As :class:`DetectionOutcome`.
    flag_type : ndarray of int8
        Type of the first flag up in a window (1 deception, 2 DoS), 0 if none.
    """

    attacked: np.ndarray
    detected: np.ndarray
    delay_s: np.ndarray
    flag_type: np.ndarray
    wrong_type: np.ndarray


def detection_delays(flag_history: np.ndarray, plan: AttackPlan, dt: float | None = None) -> DetectionDelays:
    """Detection delay and type per attacked robot (:class:`DetectionTally` on the plan's windows).

    Parameters
    ----------
    flag_history : array_like of int, shape (T, ..., N)
        Flags per step (``Detection.flag``), step 0 first.
    plan : AttackPlan
        The plan the run(s) used (batch shape ``...``).
    dt : float, optional
        Step (s); ``plan.dt`` by default.

    Returns
    -------
    DetectionDelays
    """
    if not isinstance(plan, AttackPlan):
        raise TypeError(f"plan: expected an AttackPlan, got {type(plan).__name__}")
    dt = plan.dt if dt is None else check_real("dt", dt, low=0.0, low_open=True)
    f = np.asarray(flag_history)
    want = plan.batch_shape + (plan.n_robots,)
    if f.dtype.kind not in "iu" or f.ndim < 2 or f.shape[1:] != want:
        raise ValueError(
            f"flag_history: expected an integer array of shape (T, {', '.join(map(str, want))}), "
            f"got {f.dtype} {f.shape}"
        )
    out = detection_outcome(f, open_kinds(plan, f.shape[0]), dt)
    return DetectionDelays(
        attacked=plan.attacked,
        detected=out.detected,
        delay_s=out.delay_s,
        flag_type=out.first_flag_type,
        wrong_type=out.wrong_type,
    )


def false_alarms_per_robot_minute(
    flag_history: np.ndarray, plan: AttackPlan | None = None, dt: float = TIME_STEP
) -> float:
    """False alarms (:class:`DetectionTally`) per robot-minute of exposure, pooled over the batch.

    Parameters
    ----------
    flag_history : array_like of int, shape (T, ..., N)
    plan : AttackPlan, optional
        The attack windows (batch shape ``...``); no window anywhere if None.
    dt : float
        Step (s).

    Returns
    -------
    float
        Raisings per robot-minute; NaN without exposure.
    """
    dt = check_real("dt", dt, low=0.0, low_open=True)
    f = np.asarray(flag_history)
    if f.ndim < 2 or f.dtype.kind not in "iu":
        raise ValueError(f"flag_history: expected an integer array of shape (T, ..., N), got {f.dtype} {f.shape}")
    if plan is None:
        kinds = np.zeros(f.shape, np.int8)
    else:
        if plan.batch_shape + (plan.n_robots,) != f.shape[1:]:
            raise ValueError(
                f"plan: expected batch shape and N matching flag_history {f.shape[1:]}, "
                f"got {plan.batch_shape + (plan.n_robots,)}"
            )
        kinds = open_kinds(plan, f.shape[0])
    out = detection_outcome(f, kinds, dt)
    exposure = float(np.sum(out.exposure_robot_min))
    return float(np.sum(out.false_alarms)) / exposure if exposure > 0 else math.nan


def wilson_interval(
    successes: int | np.ndarray, n: int | np.ndarray, confidence: float = 0.95
) -> tuple[Any, Any]:
    """Wilson score interval of a binomial rate.

    Parameters
    ----------
    successes, n : int or array_like of int
        Successes and trials (``0 <= successes <= n``, ``n >= 1``).
    confidence : float
        Two-sided level in (0, 1).

    Returns
    -------
    low, high : ndarray (float for scalar input)
    """
    confidence = check_real("confidence", confidence, low=0.0, high=1.0, low_open=True, high_open=True)
    s = np.asarray(successes)
    nn = np.asarray(n)
    if s.dtype.kind not in "iu" or nn.dtype.kind not in "iu":
        raise TypeError(f"successes, n: expected integers, got {s.dtype} and {nn.dtype}")
    if np.any(nn < 1) or np.any(s < 0) or np.any(s > nn):
        raise ValueError(f"successes, n: expected 0 <= successes <= n and n >= 1, got {s} of {nn}")
    z = _normal_quantile(0.5 + confidence / 2.0)
    p = s / nn
    den = 1.0 + z * z / nn
    centre = (p + z * z / (2 * nn)) / den
    half = z * np.sqrt(p * (1 - p) / nn + z * z / (4 * nn * nn)) / den
    low, high = np.clip(centre - half, 0.0, 1.0), np.clip(centre + half, 0.0, 1.0)
    # The bounds are exactly 0 (no success) and 1 (all successes); rounding would leave 1e-17.
    low = np.where(s == 0, 0.0, low)
    high = np.where(s == nn, 1.0, high)
    if low.ndim == 0:
        return float(low), float(high)
    return low, high


def _normal_quantile(p: float) -> float:
    # Bisection on erf keeps the module free of scipy.stats (heavy import).
    lo, hi = -10.0, 10.0
    for _ in range(100):
        mid = 0.5 * (lo + hi)
        if 0.5 * (1.0 + math.erf(mid / math.sqrt(2.0))) < p:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)
