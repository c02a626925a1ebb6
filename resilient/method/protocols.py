"""The consensus protocols: P0 (nominal), P1 (RSS-weighted bearings), P2 (leader/follower), W-MSR.

Every protocol maps what a robot knows this step to a single-integrator
velocity ``(..., N, 2)`` (m/s), limited in norm to ``v_max``, over arrays with
robots on axis -2 and an optional leading batch axis. Pairwise inputs are
``[i, j]`` = what robot *i* measures or receives about robot *j*.

* **P0** (paper eq. (4) reduced to the single integrator, SPEC "Protocol 0"):
  ``u_i = kappa * sum_j a_ij (x_hat_j - x_hat_i)`` on the received estimates.
  Discretised with step dt, the update is a Perron matrix when
  ``kappa * dt * d_max < 1`` (checked by :meth:`ProtocolConfig.check_perron`).
* **P1** (Parasuraman & Min, DARS 2018, as the SPEC states it):
  ``u_i = v_b * sum_j wbar_ij [cos alpha_ij, sin alpha_ij]`` with measured
  bearings ``alpha_ij`` and ``w_ij = 1 / (P_ij - P_tau)`` from the received
  power, trust-scaled for flagged neighbours and normalised. The paper writes
  ``u_i = (1/N) sum_j w_ij (x_i - x_j)``: that points *away* from the
  neighbours (wrong sign: it disperses the team) and uses exchanged positions,
  which are exactly what a deception attack corrupts. The bearing form needs
  no exchanged position, so a lying neighbour cannot steer it.
* **P2** leaders run P0 over leaders (weight 1) and followers (weight
  ``leader_follower_weight``); followers run the paper's
  observer-based protocol (eq. (7)), Euler-discretised:
  ``v_i <- A v_i + B u_i + dt c L sum_j a_ij [C (v_i - v_j) - (y_i - y_j)]``,
  ``u_i = sat(F v_i)``, where a leader's protocol state is zero (it does not
  run the observer) and ``y`` are the exchanged output estimates
  ``C x_hat``. Integrating the observer with the input finally commanded
  (saturated, then cut by the link guard) keeps it consistent with the
  motion it asked for (no wind-up). Leaders weigh follower neighbours by
  ``leader_follower_weight`` (the paper: 0; docs/method.md, "Protocol 2").
* **W-MSR** (LeBlanc et al., 2013): per axis, each robot discards the ``F``
  largest neighbour values above its own and the ``F`` smallest below it
  (all of them when fewer) and runs P0 on the rest.

This module runs on the testbed: standard library and numpy only.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .gains import FollowerGains, default_follower_gains
from .validation import as_float_array, check_int, check_real

__all__ = [
    "ProtocolConfig",
    "limit_speed",
    "consensus_velocity",
    "bearing_velocity",
    "follower_step",
    "wmsr_velocity",
    "preserve_links",
    "limit_kernel",
    "preserve_kernel",
    "consensus_kernel",
    "bearing_kernel",
    "wmsr_kernel",
    "follower_input_kernel",
    "follower_update_kernel",
    "follower_kernel",
]


@dataclass(frozen=True)
class ProtocolConfig:
    """Parameters of the protocols.

    Parameters
    ----------
    kappa : float
        P0 / W-MSR / P2-leader consensus gain (1/s). Default 1.0: with
        dt = 0.033 s, ``kappa dt d_max < 1`` holds up to 31 neighbours.
    v_max : float
        Speed limit of every protocol (m/s); default 0.15, the Robotarium's
        position-controller limit, below its 0.2 m/s actuator limit.
    v_b : float
        P1 speed scale (m/s): the speed when all weighted bearings agree.
    trust : float
        P1 trust factor in (0, 1) applied to the weights of flagged neighbours.
    wmsr_f : int
        W-MSR parameter F (values trimmed on each side, per axis).
    follower : FollowerGains
        P2 follower gains (default: the stored gains of the default model).
    link_margin : float
        Links are kept up to ``radius - link_margin`` (m) by
        :func:`preserve_links`; the margin absorbs estimate noise (about
        3 cm per axis for the default model). Negative disables the guard.
    leader_follower_weight : float
        Weight in [0, 1] of a follower neighbour in a P2 leader's consensus
        (a leader neighbour weighs 1). 0 is the paper's "leaders run P0 among
        leaders only", which splits the team whenever followers were the only
        bridges between leaders (measured: 72 % consensus on the paper's DoS
        scenario against 99.5 % without defence); the default 0.25 is the
        smallest weight of the grid 0.1, 0.25, 0.5, 1 that matches no defence
        at mu = 0.5 and 0.8 (docs/method.md, "Protocol 2").
    """

    kappa: float = 1.0
    v_max: float = 0.15
    v_b: float = 0.1
    trust: float = 0.1
    wmsr_f: int = 1
    follower: FollowerGains = field(default_factory=default_follower_gains)
    link_margin: float = 0.1
    leader_follower_weight: float = 0.25

    def __post_init__(self) -> None:
        object.__setattr__(self, "kappa", check_real("kappa", self.kappa, low=0.0, low_open=True))
        object.__setattr__(self, "v_max", check_real("v_max", self.v_max, low=0.0, low_open=True))
        object.__setattr__(self, "v_b", check_real("v_b", self.v_b, low=0.0, low_open=True))
        object.__setattr__(
            self, "trust", check_real("trust", self.trust, low=0.0, high=1.0, low_open=True, high_open=True)
        )
        object.__setattr__(self, "wmsr_f", check_int("wmsr_f", self.wmsr_f, low=0))
        if not isinstance(self.follower, FollowerGains):
            raise TypeError(f"follower: expected FollowerGains, got {type(self.follower).__name__}")
        object.__setattr__(self, "link_margin", check_real("link_margin", self.link_margin, high=0.5))
        object.__setattr__(
            self,
            "leader_follower_weight",
            check_real("leader_follower_weight", self.leader_follower_weight, low=0.0, high=1.0),
        )

    def check_perron(self, dt: float, n_robots: int) -> None:
        """Raise ValueError (naming ``kappa``) unless ``kappa * dt * (n_robots - 1) < 1``."""
        dt = check_real("dt", dt, low=0.0, low_open=True)
        n_robots = check_int("n_robots", n_robots, low=1)
        bound = self.kappa * dt * max(n_robots - 1, 0)
        if bound >= 1.0:
            raise ValueError(
                f"kappa: the P0 update is a Perron matrix only if kappa * dt * d_max < 1; "
                f"got {self.kappa} * {dt} * {n_robots - 1} = {bound:.3f} "
                f"(use kappa < {1.0 / (dt * (n_robots - 1)):.3f})"
            )


# ---------------------------------------------------------------------------
# Unchecked kernels: the production path (``team.team_step``, validated once per
# step by its config and state) calls these; the checked forms below validate
# their arguments and call them too.


def limit_kernel(u: np.ndarray, v_max: float) -> np.ndarray:
    """Unchecked :func:`limit_speed`: ``u`` scaled to norm at most ``v_max`` (m/s), shape kept."""
    speed = np.sqrt(np.einsum("...k,...k->...", u, u))
    scale = np.minimum(1.0, v_max / np.maximum(speed, 1e-300))
    return u * scale[..., None]


def preserve_kernel(u: np.ndarray, x: np.ndarray, mask: np.ndarray, reach: float, dt: float) -> np.ndarray:
    """Unchecked :func:`preserve_links` with ``reach = radius - margin`` (m); ``mask`` bool ``(..., N, N)``."""
    # Pairwise terms through matmuls (BLAS) instead of an (N, N, 2) difference array,
    # in place where possible (this runs every step on (B, N, N) arrays).
    xt = np.swapaxes(x, -1, -2)
    sq = np.einsum("...ik,...ik->...i", x, x)
    dist = np.matmul(x, xt)
    dist *= -2.0
    dist += sq[..., :, None]
    dist += sq[..., None, :]
    np.maximum(dist, 0.0, out=dist)
    np.sqrt(dist, out=dist)
    # (x_i - x_j) . u_i: how fast i moves away from j, times d_ij (m^2/s)
    away = np.matmul(u, xt)
    np.subtract(np.einsum("...ik,...ik->...i", x, u)[..., :, None], away, out=away)
    # allowed: half the slack to the kept range per step, times d_ij (m^2/s)
    allowed = reach - dist
    np.maximum(allowed, 0.0, out=allowed)
    allowed *= dist
    allowed *= 1.0 / (2.0 * dt)
    bind = mask & (away > allowed)
    if not bind.any():
        return u.copy()
    np.maximum(away, 1e-300, out=away)
    scale = np.where(bind, allowed / away, 1.0).min(axis=-1, initial=1.0)
    return u * scale[..., None]


def consensus_kernel(x_self: np.ndarray, x_recv: np.ndarray, mask: np.ndarray, kappa: float) -> np.ndarray:
    """Unchecked :func:`consensus_velocity` (P0); ``mask`` bool links or float weights ``(..., N, N)``."""
    # mask: bool links, or float link weights in [0, 1] (P2 leaders weigh followers down)
    m = mask if mask.dtype == x_self.dtype else mask.astype(x_self.dtype)
    deg = m.sum(axis=-1)
    return kappa * (np.matmul(m, x_recv) - deg[..., None] * x_self)


def _bearing_weights(
    power: np.ndarray, mask: np.ndarray, flagged: np.ndarray, trust: float, p_tau: float
) -> np.ndarray:
    ok = mask & (power > p_tau)
    w = np.where(ok, 1.0 / np.where(ok, power - p_tau, 1.0), 0.0)
    w = np.where(flagged, trust * w, w)
    total = w.sum(axis=-1, keepdims=True)
    return np.divide(w, total, out=np.zeros_like(w), where=total > 0.0)


def bearing_kernel(bearings, power, mask, flagged, trust, v_b, p_tau) -> np.ndarray:
    """Unchecked :func:`bearing_velocity` (P1); ``bearings`` angles (rad) or their ``(cos, sin)``."""
    # bearings: angles (rad), or their (cos, sin) when the physical layer made them
    wbar = _bearing_weights(power, mask, flagged, trust, p_tau)
    if isinstance(bearings, tuple):
        c, s = bearings
    else:
        # cos/sin only where a weight is (a third of the pairs in a sparse disk graph);
        # elsewhere 0, which the zero weight multiplies anyway: the sums are unchanged.
        w_on = wbar > 0.0
        c = np.cos(bearings, where=w_on, out=np.zeros_like(bearings))
        s = np.sin(bearings, where=w_on, out=np.zeros_like(bearings))
    return v_b * np.stack((np.einsum("...ij,...ij->...i", wbar, c), np.einsum("...ij,...ij->...i", wbar, s)), axis=-1)


def wmsr_kernel(x_self: np.ndarray, x_recv: np.ndarray, mask: np.ndarray, f: int, kappa: float) -> np.ndarray:
    """Unchecked :func:`wmsr_velocity`: P0 after trimming ``f`` neighbour values per side and axis."""
    d = x_recv[..., None, :, :] - x_self[..., :, None, :]  # (..., N, N, k): [i, j, axis] = x_j - x_i
    m = mask[..., None]
    keep = np.broadcast_to(m, d.shape).copy()
    n = d.shape[-2]
    if f > 0:
        for side in (d, -d):
            cand = m & (side > 0.0)
            vals = np.where(cand, side, -np.inf)
            if f >= n:
                keep &= ~cand
                continue
            # The f-th largest candidate per (robot, axis): everything at or above it goes
            # (when fewer than f candidates exist the threshold is -inf and all go).
            kth = np.partition(vals, n - f, axis=-2)[..., n - f : n - f + 1, :]
            keep &= ~(cand & (vals >= kth))
    return kappa * np.where(keep, d, 0.0).sum(axis=-2)


def follower_input_kernel(v, follower, gains: FollowerGains, v_max: float) -> np.ndarray:
    """``u = sat(F v)`` for followers, zero for leaders."""
    fol = follower[..., None]
    return np.where(fol, limit_kernel(np.matmul(np.where(fol, v, 0.0), gains.F.T), v_max), 0.0)


def follower_update_kernel(v, u, y_hat, mask, follower, A, B, C, gains: FollowerGains) -> np.ndarray:
    """Next observer state, integrating the input ``u`` the follower actually commanded."""
    fol = follower[..., None]
    v = np.where(fol, v, 0.0)
    xi = np.matmul(v, C.T) - y_hat  # leaders' protocol state is zero
    m = mask.astype(v.dtype)
    coupling = m.sum(axis=-1)[..., None] * xi - np.matmul(m, xi)
    v_next = (
        np.matmul(v, A.T)
        + np.matmul(np.where(fol, u, 0.0), B.T)
        + (gains.dt * gains.c) * np.matmul(coupling, gains.L.T)
    )
    return np.where(fol, v_next, 0.0)


def follower_kernel(v, y_hat, mask, follower, A, B, C, gains: FollowerGains, v_max: float):
    """Unchecked :func:`follower_step`: ``(u, v_next)``."""
    u = follower_input_kernel(v, follower, gains, v_max)
    return u, follower_update_kernel(v, u, y_hat, mask, follower, A, B, C, gains)


# ---------------------------------------------------------------------------
# Public, checked forms


def _mask(name: str, value: Any, shape: tuple[int, ...]) -> np.ndarray:
    arr = np.asarray(value)
    if arr.dtype != np.bool_:
        raise TypeError(f"{name}: expected a bool array of shape {shape}, got dtype {arr.dtype}")
    if arr.shape != shape:
        raise ValueError(f"{name}: expected shape {shape}, got {arr.shape}")
    return arr


def limit_speed(u: np.ndarray, v_max: float) -> np.ndarray:
    """Scale each velocity down to norm at most ``v_max`` (direction kept).

    Parameters
    ----------
    u : array_like, shape (..., N, d)
        Velocities (m/s).
    v_max : float
        Limit (m/s), > 0.

    Returns
    -------
    numpy.ndarray, shape (..., N, d)
    """
    u = as_float_array("u", u, min_ndim=2)
    return limit_kernel(u, check_real("v_max", v_max, low=0.0, low_open=True))


def preserve_links(
    u: np.ndarray, x_hat: np.ndarray, mask: np.ndarray, radius: float, margin: float, dt: float
) -> np.ndarray:
    """Scale velocities down so that no link of the disk graph breaks within one step.

    Robot *i* moves away from neighbour *j* at most ``(radius - margin - d_ij) / (2 dt)``
    (half the slack: *j* may take the other half), by scaling its velocity
    (direction kept) with the smallest factor its links require. Distances
    come from the exchanged estimates, as P0 uses them. Without it the
    speed limit breaks links: a well-connected robot dragged at full speed
    by its cluster leaves a peripheral neighbour behind (measured: 14 % of
    random connected 8-robot starts split without any attack).

    Parameters
    ----------
    u : array_like, shape (..., N, 2)
        Velocities (m/s).
    x_hat : array_like, shape (..., N, 2)
        Estimates (m).
    mask : numpy.ndarray of bool, shape (..., N, N)
        Links to keep (the received messages).
    radius : float
        Range (m).
    margin : float
        Safety margin (m).
    dt : float
        Step (s).

    Returns
    -------
    numpy.ndarray, shape (..., N, 2)
    """
    u = as_float_array("u", u, min_ndim=2, trailing=(None, 2))
    x_hat = as_float_array("x_hat", x_hat, shape=u.shape)
    mask = _mask("mask", mask, u.shape[:-1] + (u.shape[-2],))
    radius = check_real("radius", radius, low=0.0, low_open=True)
    margin = check_real("margin", margin, high=radius)
    dt = check_real("dt", dt, low=0.0, low_open=True)
    return preserve_kernel(u, x_hat, mask, radius - margin, dt)


def consensus_velocity(
    x_hat_self: np.ndarray, x_hat_received: np.ndarray, received_mask: np.ndarray, kappa: float, v_max: float
) -> np.ndarray:
    """P0: ``u_i = kappa * sum_j a_ij (x_hat_j - x_hat_i)``, speed-limited.

    Parameters
    ----------
    x_hat_self : array_like, shape (..., N, d)
        Each robot's own estimate (m).
    x_hat_received : array_like, shape (..., N, d)
        The estimates the robots broadcast (row j is what j sent).
    received_mask : numpy.ndarray of bool, shape (..., N, N)
        ``[i, j]`` True when *i* received *j*'s message this step.
    kappa : float
        Gain (1/s).
    v_max : float
        Speed limit (m/s).

    Returns
    -------
    numpy.ndarray, shape (..., N, d)
        Velocities (m/s); zero for a robot with no neighbour.
    """
    x_self = as_float_array("x_hat_self", x_hat_self, min_ndim=2)
    x_recv = as_float_array("x_hat_received", x_hat_received, shape=x_self.shape)
    mask = _mask("received_mask", received_mask, x_self.shape[:-1] + (x_self.shape[-2],))
    kappa = check_real("kappa", kappa, low=0.0, low_open=True)
    v_max = check_real("v_max", v_max, low=0.0, low_open=True)
    return limit_kernel(consensus_kernel(x_self, x_recv, mask, kappa), v_max)


def bearing_velocity(
    bearings: np.ndarray,
    power: np.ndarray,
    received: np.ndarray,
    flagged_mask: np.ndarray,
    trust: float,
    v_b: float,
    v_max: float,
    p_tau: float,
) -> np.ndarray:
    """P1: move along the RSS-weighted measured bearings to the neighbours.

    ``w_ij = 1 / (P_ij - P_tau)`` for neighbours heard above the threshold
    ``P_tau`` (others get no weight), times ``trust`` for flagged neighbours,
    normalised to ``wbar_ij``; ``u_i = v_b * sum_j wbar_ij [cos, sin](alpha_ij)``.
    Weaker (farther) neighbours weigh more, which keeps the disk graph together.

    Parameters
    ----------
    bearings : array_like, shape (..., N, N)
        Measured direction of arrival of robot *j* at robot *i* (rad, world frame).
    power : array_like, shape (..., N, N)
        Received power of *j* at *i* (W).
    received : numpy.ndarray of bool, shape (..., N, N)
        Neighbours heard this step.
    flagged_mask : numpy.ndarray of bool, shape (..., N, N)
        ``[i, j]`` True when *i* knows *j* is flagged (deception).
    trust : float
        Trust factor in (0, 1).
    v_b : float
        Speed scale (m/s).
    v_max : float
        Speed limit (m/s).
    p_tau : float
        Power threshold (W), >= 0.

    Returns
    -------
    numpy.ndarray, shape (..., N, 2)
        Velocities (m/s); zero for a robot that hears nobody.
    """
    bearings = as_float_array("bearings", bearings, min_ndim=2)
    shape = bearings.shape
    if shape[-1] != shape[-2]:
        raise ValueError(f"bearings: expected shape (..., N, N), got {shape}")
    power = as_float_array("power", power, shape=shape)
    received = _mask("received", received, shape)
    flagged_mask = _mask("flagged_mask", flagged_mask, shape)
    trust = check_real("trust", trust, low=0.0, high=1.0, low_open=True, high_open=True)
    v_b = check_real("v_b", v_b, low=0.0, low_open=True)
    v_max = check_real("v_max", v_max, low=0.0, low_open=True)
    p_tau = check_real("p_tau", p_tau, low=0.0)
    return limit_kernel(bearing_kernel(bearings, power, received, flagged_mask, trust, v_b, p_tau), v_max)


def wmsr_velocity(
    x_hat_self: np.ndarray,
    x_hat_received: np.ndarray,
    received_mask: np.ndarray,
    f: int,
    kappa: float,
    v_max: float,
) -> np.ndarray:
    """W-MSR: P0 on the neighbour values left after trimming ``f`` per side and axis.

    Parameters
    ----------
    x_hat_self, x_hat_received : array_like, shape (..., N, d)
        Own and broadcast estimates (m).
    received_mask : numpy.ndarray of bool, shape (..., N, N)
    f : int
        Number of values trimmed above and below the robot's own value, per axis.
    kappa : float
        Gain (1/s).
    v_max : float
        Speed limit (m/s).

    Returns
    -------
    numpy.ndarray, shape (..., N, d)

    Notes
    -----
    Values tied with the f-th extreme are trimmed together (ties have
    probability zero for real-valued estimates).
    """
    x_self = as_float_array("x_hat_self", x_hat_self, min_ndim=2)
    x_recv = as_float_array("x_hat_received", x_hat_received, shape=x_self.shape)
    mask = _mask("received_mask", received_mask, x_self.shape[:-1] + (x_self.shape[-2],))
    f = check_int("f", f, low=0)
    kappa = check_real("kappa", kappa, low=0.0, low_open=True)
    v_max = check_real("v_max", v_max, low=0.0, low_open=True)
    return limit_kernel(wmsr_kernel(x_self, x_recv, mask, f, kappa), v_max)


def follower_step(
    v: np.ndarray,
    y_hat: np.ndarray,
    received: np.ndarray,
    follower: np.ndarray,
    model: Any,
    gains: FollowerGains,
    v_max: float,
) -> tuple[np.ndarray, np.ndarray]:
    """P2 follower: one discretised step of the observer-based protocol.

    The observer integrates the returned input ``u``. The team step
    (:func:`resilient.method.team_step.team_step`) computes the same input, then the link
    guard may cut it, and integrates the command finally sent instead.

    Parameters
    ----------
    v : array_like, shape (..., N, n)
        Protocol (observer) states; ignored (taken as zero) for non-followers.
    y_hat : array_like, shape (..., N, m)
        Exchanged output estimates ``C x_hat`` (m).
    received : numpy.ndarray of bool, shape (..., N, N)
        Messages received this step.
    follower : numpy.ndarray of bool, shape (..., N)
        Which robots are followers (the others are leaders, protocol state 0).
    model : LTIModel
        Discrete model (``A``, ``B``, ``C``).
    gains : FollowerGains
    v_max : float
        Speed limit (m/s) of ``u = F v``.

    Returns
    -------
    u : numpy.ndarray, shape (..., N, p)
        Follower inputs (zero for leaders).
    v_next : numpy.ndarray, shape (..., N, n)
        Next protocol states (zero for leaders).
    """
    if not isinstance(gains, FollowerGains):
        raise TypeError(f"gains: expected FollowerGains, got {type(gains).__name__}")
    try:
        A, B, C = (np.asarray(model.A, float), np.asarray(model.B, float), np.asarray(model.C, float))
    except AttributeError as exc:
        raise TypeError(f"model: expected an LTIModel (with A, B, C), got {type(model).__name__}") from exc
    v = as_float_array("v", v, min_ndim=2, trailing=(None, gains.n))
    y_hat = as_float_array("y_hat", y_hat, shape=v.shape[:-1] + (gains.m,))
    received = _mask("received", received, v.shape[:-1] + (v.shape[-2],))
    follower = _mask("follower", follower, v.shape[:-1])
    if A.shape != (gains.n, gains.n) or B.shape != (gains.n, gains.p) or C.shape != (gains.m, gains.n):
        raise ValueError(
            f"gains: sizes (n={gains.n}, p={gains.p}, m={gains.m}) do not match the model "
            f"(A {A.shape}, B {B.shape}, C {C.shape})"
        )
    v_max = check_real("v_max", v_max, low=0.0, low_open=True)
    return follower_kernel(v, y_hat, received, follower, A, B, C, gains, v_max)
