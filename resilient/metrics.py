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
from typing import NamedTuple

import numpy as np

from ._validate import as_float_array, check_choice, check_real
from .attacks import AttackPlan
from .constants import KIND_DECEPTION, KIND_DOS, TIME_STEP

__all__ = [
    "phi",
    "phi_team",
    "pairwise_max",
    "centroid_max",
    "consensus_error",
    "consensus_reached",
    "time_to_consensus",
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


def time_to_consensus(
    history: np.ndarray, dt: float, tol: float = 0.4, hold_s: float = 1.0, criterion: str = "pairwise"
) -> np.ndarray:
    """First time (s) from which the consensus error stays within ``tol`` until the end, if that lasts ``hold_s``.

    Parameters
    ----------
    history : array_like, shape (T, ..., N, 2) or (T, ...)
        True positions per step, or the per-step consensus error (m) already computed.
    dt : float
        Step (s).
    tol : float
        Consensus tolerance (m); 0.4 in the paper.
    hold_s : float
        The error must have been within ``tol`` for at least the last ``hold_s`` s.
    criterion : {"pairwise", "centroid"}

    Returns
    -------
    ndarray, shape (...)
        Seconds from step 0 (``k * dt``) of the start of the final within-tolerance
        stretch; NaN where consensus is not reached (or not held long enough).
    """
    dt = check_real("dt", dt, low=0.0, low_open=True)
    tol = check_real("tol", tol, low=0.0, low_open=True)
    hold_s = check_real("hold_s", hold_s, low=0.0)
    e = _errors(history, criterion)
    T = e.shape[0]
    ok = e <= tol
    # Index of the last violation; the final stretch starts right after it.
    viol = ~ok
    last_bad = np.where(viol.any(axis=0), T - 1 - np.argmax(viol[::-1], axis=0), -1)
    start = last_bad + 1
    held = (T - start) * dt >= hold_s - 1e-12
    reached = held & (start < T)
    return np.where(reached, start * dt, np.nan)


def consensus_reached(
    history: np.ndarray, dt: float, tol: float = 0.4, hold_s: float = 1.0, criterion: str = "pairwise"
) -> np.ndarray:
    """Whether consensus holds at the end of the run for at least ``hold_s`` (bool, shape ``(...)``).

    Arguments as :func:`time_to_consensus`.
    """
    return ~np.isnan(time_to_consensus(history, dt, tol, hold_s, criterion))


def flag_raises(flag_history: np.ndarray) -> np.ndarray:
    """``(T, ..., N)`` bool: steps where a robot's flag goes from 0 to non-zero (step 0 counts if flagged)."""
    f = np.asarray(flag_history)
    if f.ndim < 2 or f.dtype.kind not in "iub":
        raise ValueError(f"flag_history: expected an integer array of shape (T, ..., N), got {f.dtype} {f.shape}")
    prev = np.concatenate([np.zeros_like(f[:1]), f[:-1]], axis=0)
    return (f != 0) & (prev == 0)


class DetectionDelays(NamedTuple):
    """Per-robot detection outcome of attacked robots (arrays ``(..., N)``).

    Attributes
    ----------
    attacked : ndarray of bool
        The robot has an attack window.
    detected : ndarray of bool
        Attacked and flagged at or after the onset of its first attack.
    delay_s : ndarray of float
        First flag step minus onset step, times dt (s); NaN where not detected.
    flag_type : ndarray of int8
        Flag value at the first detection (1 deception, 2 DoS), 0 if none.
    wrong_type : ndarray of bool
        Detected with a type that is not among the attacks active at that step
        (robots under both at once accept either).
    """

    attacked: np.ndarray
    detected: np.ndarray
    delay_s: np.ndarray
    flag_type: np.ndarray
    wrong_type: np.ndarray


def detection_delays(flag_history: np.ndarray, plan: AttackPlan, dt: float | None = None) -> DetectionDelays:
    """Detection delay and type per attacked robot.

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
        raise ValueError(f"flag_history: expected an integer array of shape (T, {', '.join(map(str, want))}), got {f.dtype} {f.shape}")
    T = f.shape[0]
    onset = plan.onset_step
    steps = np.arange(T).reshape((T,) + (1,) * len(want))
    after = (steps >= onset) & (f != 0)
    detected = after.any(axis=0) & plan.attacked
    first = np.argmax(after, axis=0)
    ftype = np.take_along_axis(f, first[None], axis=0)[0].astype(np.int8)
    ftype = np.where(detected, ftype, 0).astype(np.int8)
    kind_then = plan.kind_at(first)
    # The attack active at the flag; if none is active any more (flag after the window), its kind.
    kind_then = np.where(kind_then == 0, plan.kind, kind_then)
    ok = ((ftype == 1) & ((kind_then & KIND_DECEPTION) > 0)) | ((ftype == 2) & ((kind_then & KIND_DOS) > 0))
    return DetectionDelays(
        attacked=plan.attacked,
        detected=detected,
        delay_s=np.where(detected, (first - np.minimum(onset, T)) * dt, np.nan),
        flag_type=ftype,
        wrong_type=detected & ~ok,
    )


def false_alarms_per_robot_minute(
    flag_history: np.ndarray, plan: AttackPlan | None = None, dt: float = TIME_STEP
) -> float:
    """Flag raises on robots not under attack, per robot-minute.

    Parameters
    ----------
    flag_history : array_like of int, shape (T, ..., N)
    plan : AttackPlan, optional
        Robots with an attack window are left out (a plan of batch shape ``...``); all robots count if None.
    dt : float
        Step (s).

    Returns
    -------
    float
        Raises per robot-minute (0 if no clean robot).
    """
    dt = check_real("dt", dt, low=0.0, low_open=True)
    raises = flag_raises(flag_history)
    T = raises.shape[0]
    clean = np.ones(raises.shape[1:], bool) if plan is None else ~plan.attacked
    if plan is not None and clean.shape != raises.shape[1:]:
        raise ValueError(f"plan: expected batch shape and N matching flag_history {raises.shape[1:]}, got {clean.shape}")
    robot_minutes = clean.sum() * T * dt / 60.0
    if robot_minutes == 0:
        return 0.0
    return float((raises & clean).sum() / robot_minutes)


def wilson_interval(successes: int | np.ndarray, n: int | np.ndarray, confidence: float = 0.95) -> tuple[np.ndarray, np.ndarray]:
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
