"""Attack detection and classification, per robot, from local evidence only.

Four statistics per robot ``i`` and step ``k`` (all ``(..., N)`` arrays):

**Type 1, residual CUSUM** (the SPEC's detector). ``z_k = r_k' S^-1 r_k`` is
chi-square with m degrees of freedom without attack (mean m = 2)::

    S_k = max(0, S_{k-1} + z_k - b),   alarm when S_k > tau, then S_k = 0.

It is updated on fresh samples only: a stale sample is not an innovation
(its residual says nothing new), so DoS cannot drive the type-1 statistics.
The paper's version has no ``b`` and grows without bound under no attack.
It is an energy detector: it catches any excess of residual energy (large
or bounded-random deception), but a constant bias is absorbed by the filter
in about ``1/K = 10`` steps, and the energy of a 0.3 m onset transient
(``sum z ~ 45``) is too small for it (14 % detected at b = 6, tau = 25).

**Type 1, bias GLR** (deception onset, matched filter). A bias ``alpha``
added to the samples from step ``k0`` changes the residual by ``G_j alpha``
at ``k0 + j`` (:func:`bias_signature`; ``(1 - K)^j`` for the default model),
whatever the control input. For each onset candidate ``k0`` among the last
``W`` fresh steps the likelihood ratio maximised over ``alpha`` is::

    2 ln Lambda_k(k0) = b' M^-1 b,   b = sum_j G_j' S^-1 r_{k0+j},   M = sum_j G_j' S^-1 G_j,

(chi-square with m dof per candidate without attack); alarm when
``max_k0 2 ln Lambda_k(k0) > h_glr``, then every candidate resets. This is
the windowed GLR of Willsky & Jones (1976): it uses the whole transient with
its known shape, so a 0.3 m bias (total noncentrality ``||alpha||^2 / (S (1 -
(1-K)^2)) = 45``) is found at 99.5 % within 2 s where the CUSUM on ``z``
finds 14 %. It freezes on stale samples (exact for ``A = I``).

**Type 1, DoA consistency** (persistent deception evidence; :mod:`resilient.method.detection.doa`).
Robot ``i`` measures the bearing to each neighbour ``j`` (physical layer:
true bearing plus noise; unit vector ``t_ij``, normal ``n_ij``) and receives
``j``'s claimed position ``c_j`` with its variance ``v_j`` (m^2 per axis: the
sender's filter covariance, ``P_post`` after a fresh sample and
``A P A' + Q`` more per consecutive stale one, :class:`ClaimVariance`). If
``i``'s own claim were off by ``a``, the bearing line from ``c_j`` would miss
it by ``e_ij(a) = n_ij . (c_j - c_i + a)``, standard deviation
``sigma_ij^2 = (d_ij doa_sigma)^2 + v_j`` (bearing noise across the line of
sight at distance ``d_ij``, plus the neighbour's claim). Each neighbour is
either consistent (cost ``e^2 / sigma^2``) or declared faulty at cost
``c^2``, and robot ``i`` compares the best two explanations::

    honest:     J_H = min_a sum_j min(e_ij(a)^2 / sigma_ij^2, c^2) + |a|^2 / v_i   (own error ~ N(0, v_i))
    own fault:  J_F = min_a sum_j min(e_ij(a)^2 / sigma_ij^2, c^2)
    g_i = max(0, J_H - J_F - margin c^2)

(fault isolation by penalised likelihood; ties go to "honest"). Without
faults ``J_H - J_F`` is chi-square with 2 dof whatever the number of
neighbours. ``margin = 2``: the own fault, plus one because a bearing is
blind to a shift along the line of sight (a free shift also absorbs honest
neighbours in its direction). Both minima are found by trimmed, reweighted
least squares (``doa_iterations`` passes per start). ``doa_model="legacy"``
is the check before 2026-12-17 (``sigma_ij^2 = (d_ij doa_sigma)^2 + 2
claim_sigma^2``, honesty at ``a = 0``): it counted the own claim's error once
per neighbour, so its null grew with the number of neighbours (the
sweep's false alarms in dense clusters, ``docs/detection.md``). A
compromised robot with two or more honest neighbours in different
directions gets ``g ~ (k_honest - 1) c^2`` per step. This is local evidence
and cannot be perfect: an honest robot most of whose neighbours lie can be
accused (the rates are measured in ``docs/detection.md``).

Neighbours whose own deception flag was live at the previous step (flags
travel in the same message as the claim) are left out as references: their
claims are known to be suspect, and counting them is what made an honest
robot surrounded by liars accuse itself. With the received power (``detect(...,
power=...)``) each neighbour's cost also holds the radial residual between
the range the power implies (:func:`resilient.method.sensing.range_from_power`,
log-normal, ``sigma_ln = 0.307``) and the claimed range along the measured
bearing: a bearing is blind to a claim error along the line of sight, range
is not (it catches a deceived robot whose claim sits on the cluster while it
is 0.3 m away).

A CUSUM ``D_k = max(0, D_{k-1} + g_k - b_doa)`` with alarm at
``tau_doa`` (then reset) turns it into alarms that recur while the attack
lasts and stop when it ends.

**Type 2, Bernoulli CUSUM** (DoS). ``z_k = 1`` if the sample is stale::

    G_k = max(0, G_{k-1} + z_k ln(mu1/mu0) + (1 - z_k) ln((1-mu1)/(1-mu0))),
    alarm when G_k > h, then G_k = 0.

**Classification and flags.** A residual-CUSUM, bias-GLR or DoA alarm is
deception evidence (alarm on any of the three); a Bernoulli alarm is DoS evidence. A flag type is *live* for
``hold_s`` after its last alarm, so a flag stays up while alarms recur (the
attack lasts) and clears ``hold_s`` after they stop. The robot's own flag
(int8) is 2 (DoS) if DoS evidence is live, else 1 (deception) if deception
evidence is live, else 0. DoS wins a tie because stale samples are observed
directly (sequence numbers), whereas a deception symptom (a lagging claim)
can be a side effect of stale data.

This module runs on the testbed: standard library and numpy only.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, NamedTuple

import numpy as np

from ..constants import FLAG_DECEPTION, FLAG_DOS, FLAG_NONE, TIME_STEP
from ..model import LTIModel
from ..sensing import ChannelConfig, range_from_power_kernel
from ..validation import as_float_array, check_int, check_real
from .config import DetectionConfig
from .doa import ClaimVariance, DoaRows, claim_variance, doa_evidence
from .glr import BiasSignature, bias_signature, glr_update

__all__ = [
    "DetectorState",
    "Detection",
    "init_detector_state",
    "detect",
    "detect_kernel",
    "normalised_residual",
    "cusum_update",
    "bernoulli_increments",
]

_FAR = np.iinfo(np.int64).max // 4


class DetectorState(NamedTuple):
    """Per-robot detector memory (arrays ``(..., N)`` unless noted).

    Attributes
    ----------
    cusum, bernoulli, doa : ndarray of float
        ``S``, ``G``, ``D`` after the last step.
    shift : ndarray, shape (..., N, 2)
        Last own-position shift found by the DoA check (m).
    since_deception, since_dos : ndarray of int64
        Steps since the last deception / DoS alarm.
    hold_steps : int
        ``hold_s`` in steps.
    glr_sums : ndarray, shape (..., N, W, m)
        Bias GLR: matched sums ``sum_j G_j' S^-1 r_{k0+j}`` per onset
        candidate, indexed by its age ``k - k0`` in fresh samples.
    signature : BiasSignature
        The filter's bias signature the GLR is matched to (not batched).
    stale_run : ndarray of int64
        Consecutive stale samples up to the last step (0 after a fresh one).
    claim_variance : ClaimVariance
        Variance of a claim after ``stale_run`` stale samples (not batched).
    """

    cusum: np.ndarray
    bernoulli: np.ndarray
    doa: np.ndarray
    shift: np.ndarray
    since_deception: np.ndarray
    since_dos: np.ndarray
    hold_steps: int
    glr_sums: np.ndarray
    signature: BiasSignature
    stale_run: np.ndarray
    claim_variance: ClaimVariance


class Detection(NamedTuple):
    """What the detectors say at one step (per-robot arrays ``(..., N)``).

    Attributes
    ----------
    z : ndarray
        Normalised residual ``r' S^-1 r`` (0 on stale steps).
    cusum : ndarray
        Residual CUSUM ``S_k``.
    bernoulli : ndarray
        Bernoulli CUSUM ``G_k``.
    doa : ndarray
        DoA CUSUM ``D_k``.
    doa_evidence : ndarray
        Per-step DoA evidence ``g_k``.
    shift : ndarray, shape (..., N, 2)
        Own-position shift that best explains the bearings (m).
    alarm_cusum, alarm_doa : ndarray of bool
        Type-1 threshold crossings this step, by statistic.
    alarm_deception : ndarray of bool
        ``alarm_cusum | alarm_doa``.
    alarm_dos : ndarray of bool
        Bernoulli threshold crossing this step.
    flag : ndarray of int8
        Own flag: 0 none, 1 deception, 2 DoS (module docstring).
    tau, h, tau_doa : float
        Thresholds in force (for logs and plots).
    glr : ndarray
        Bias GLR statistic ``max_k0 2 ln Lambda`` this step (before a reset).
    alarm_glr : ndarray of bool
        Bias GLR threshold crossings this step (included in ``alarm_deception``).
    h_glr : float
        Threshold of the bias GLR.
    """

    z: np.ndarray
    cusum: np.ndarray
    bernoulli: np.ndarray
    doa: np.ndarray
    doa_evidence: np.ndarray
    shift: np.ndarray
    alarm_cusum: np.ndarray
    alarm_doa: np.ndarray
    alarm_deception: np.ndarray
    alarm_dos: np.ndarray
    flag: np.ndarray
    tau: float
    h: float
    tau_doa: float
    glr: np.ndarray
    alarm_glr: np.ndarray
    h_glr: float


def _check_config(config: Any) -> DetectionConfig:
    if not isinstance(config, DetectionConfig):
        raise TypeError(f"config: expected a DetectionConfig, got {type(config).__name__}")
    return config


def init_detector_state(
    config: DetectionConfig,
    batch_shape: Sequence[int] | int | None,
    n_robots: int,
    *,
    dt: float = TIME_STEP,
    model: LTIModel | None = None,
) -> DetectorState:
    """Return the detectors' state before the first step.

    Parameters
    ----------
    config : DetectionConfig
    batch_shape : tuple of int, int or None
        ``()`` or ``None`` for one run, ``(B,)`` (or ``B``) for a batch.
    n_robots : int
    dt : float
        Control step (s), to turn ``hold_s`` into steps.
    model : LTIModel, optional
        The filter's model, for the bias GLR's signature; default
        ``LTIModel.robotarium(dt)``. :func:`detect` refuses an ``S_inv`` that
        is not this model's, so a team with another model must pass it.
    """
    config = _check_config(config)
    if batch_shape is None:
        batch_shape = ()
    elif isinstance(batch_shape, (int, np.integer)):
        batch_shape = (check_int("batch_shape", batch_shape, low=0),)
    else:
        batch_shape = tuple(check_int(f"batch_shape[{i}]", b, low=0) for i, b in enumerate(batch_shape))
    n = check_int("n_robots", n_robots, low=1)
    dt = check_real("dt", dt, low=0.0, low_open=True)
    if model is None:
        model = LTIModel.robotarium(dt=dt)
    sig = bias_signature(model, config.glr_window)
    lead = batch_shape + (n,)
    return DetectorState(
        cusum=np.zeros(lead),
        bernoulli=np.zeros(lead),
        doa=np.zeros(lead),
        shift=np.zeros(lead + (2,)),
        since_deception=np.full(lead, _FAR, np.int64),
        since_dos=np.full(lead, _FAR, np.int64),
        hold_steps=max(1, int(round(config.hold_s / dt))),
        glr_sums=np.zeros(lead + (sig.window, model.m)),
        signature=sig,
        stale_run=np.zeros(lead, np.int64),
        claim_variance=claim_variance(model),
    )


# -- the statistics as pure functions (also used by the benchmark's threshold tables) --


def normalised_residual(r: np.ndarray, S_inv: np.ndarray) -> np.ndarray:
    """``z = r' S^-1 r`` over the last axis: ``(..., N, m), (m, m) -> (..., N)``."""
    return np.einsum("...i,ij,...j->...", r, S_inv, r)


def cusum_update(
    statistic: np.ndarray, increment: np.ndarray, threshold: float | np.ndarray, active: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """One CUSUM step ``max(0, s + increment)``, alarm when above ``threshold``, then reset to 0.

    Parameters
    ----------
    statistic, increment : ndarray, same shape
        Previous statistic and this step's increment (already minus the bias).
    threshold : float or ndarray broadcasting to it
    active : ndarray of bool, optional
        Where False the statistic is left unchanged and cannot alarm.

    Returns
    -------
    statistic, alarm : ndarray
    """
    s = np.maximum(0.0, statistic + increment)
    if active is not None:
        s = np.where(active, s, statistic)
    alarm = s > threshold
    if active is not None:
        alarm &= active
    return np.where(alarm, 0.0, s), alarm


def bernoulli_increments(config: DetectionConfig, stale: np.ndarray) -> np.ndarray:
    """Log-likelihood-ratio increments of the Bernoulli CUSUM for a stale mask (nats)."""
    return np.where(stale, config.llr_stale, config.llr_fresh)


def _check_state(state: Any) -> DetectorState:
    if not isinstance(state, DetectorState):
        raise TypeError(f"state: expected a DetectorState (init_detector_state), got {type(state).__name__}")
    return state


def _channel_of(channel: ChannelConfig | None) -> ChannelConfig:
    # ranges are only computed from a power with its channel (checked in detect).
    if channel is None:
        raise ValueError("channel: the received power needs its ChannelConfig")
    return channel


# Long on purpose: the detector pipeline of one step (checks, CUSUM, Bernoulli CUSUM, GLR, DoA, flag rule) in
# the order of docs/detection.md; each stage is a public function, this only chains them and their state.
def detect(
    config: DetectionConfig,
    state: DetectorState,
    r: np.ndarray,
    S_inv: np.ndarray,
    stale: np.ndarray,
    bearings: np.ndarray,
    claimed: np.ndarray,
    adjacency: np.ndarray,
    *,
    power: np.ndarray | None = None,
    channel: ChannelConfig | None = None,
    directions: tuple[np.ndarray, np.ndarray] | None = None,
) -> tuple[DetectorState, Detection]:
    """Run every detector for one step and classify.

    Parameters
    ----------
    config : DetectionConfig
    state : DetectorState
    r : array_like, shape (..., N, m)
        Residuals (m).
    S_inv : array_like, shape (m, m)
        Inverse innovation covariance (1/m^2).
    stale : array_like of bool, shape (..., N)
        Stale-sample mask of this step.
    bearings : array_like, shape (..., N, N)
        Measured DoA from i to j (rad), the physical layer of this step.
    claimed : array_like, shape (..., N, 2)
        Positions the robots broadcast (their estimates, m).
    adjacency : array_like of bool, shape (..., N, N)
        ``[i, j]``: j is i's neighbour (bearing measured and claim received); diagonal ignored.
    power : array_like, shape (..., N, N), optional
        Received power of j at i this step (W), the same draw as the bearings
        (``sensing.physical_measurements``). With it (and ``config.use_range``)
        the DoA check also weighs the range it implies; without it the check
        is bearing-only.
    channel : ChannelConfig, optional
        The channel that produced ``power`` (default ``ChannelConfig()``).
    directions : (ndarray, ndarray), each shape (..., N, N), optional
        ``cos(bearings)``, ``sin(bearings)`` if already known
        (``PhysicalMeasurements.cos``, ``.sin``, equal up to rounding); by
        default computed here.

    Returns
    -------
    state : DetectorState
    detection : Detection
    """
    config = _check_config(config)
    state = _check_state(state)
    lead = state.cusum.shape
    r = as_float_array("r", r)
    if r.shape[:-1] != lead:
        raise ValueError(f"r: expected shape {lead + ('m',)}, got {r.shape}")
    S_inv = as_float_array("S_inv", S_inv, shape=(r.shape[-1], r.shape[-1]))
    stale = np.asarray(stale)
    if stale.dtype != bool or stale.shape != lead:
        raise ValueError(f"stale: expected a bool array of shape {lead}, got {stale.dtype} {stale.shape}")
    n = lead[-1]
    bearings = as_float_array("bearings", bearings)
    if bearings.shape != lead + (n,):
        raise ValueError(f"bearings: expected shape {lead + (n,)}, got {bearings.shape}")
    claimed = as_float_array("claimed", claimed)
    if claimed.shape != lead + (2,):
        raise ValueError(f"claimed: expected shape {lead + (2,)}, got {claimed.shape}")
    adjacency = np.asarray(adjacency)
    if adjacency.dtype != bool or adjacency.shape != lead + (n,):
        raise ValueError(
            f"adjacency: expected a bool array of shape {lead + (n,)}, got {adjacency.dtype} {adjacency.shape}"
        )
    adjacency = adjacency & ~np.eye(n, dtype=bool)
    if directions is not None:
        if not (isinstance(directions, tuple) and len(directions) == 2):
            raise TypeError(f"directions: expected a (cos, sin) pair of arrays, got {type(directions).__name__}")
        directions = (
            as_float_array("directions[0]", directions[0], shape=bearings.shape),
            as_float_array("directions[1]", directions[1], shape=bearings.shape),
        )
    if power is not None and config.use_range:
        if channel is None:
            channel = ChannelConfig()
        elif not isinstance(channel, ChannelConfig):
            raise TypeError(f"channel: expected a ChannelConfig, got {type(channel).__name__}")
        power = as_float_array("power", power)
        if power.shape != lead + (n,):
            raise ValueError(f"power: expected shape {lead + (n,)}, got {power.shape}")
    sig = state.signature
    if sig.S_inv.shape != S_inv.shape or not np.allclose(sig.S_inv, S_inv, rtol=1e-9, atol=0.0):
        raise ValueError(
            "S_inv: differs from the innovation covariance of the model the detector state was built for "
            "(pass model= to init_detector_state)"
        )
    return detect_kernel(
        config, state, r, S_inv, stale, bearings, claimed, adjacency,
        power=power, channel=channel, directions=directions,
    )


def _doa_step(config, state, bearings, claimed, adjacency, stale_run, ranges, channel, directions, doa_rows):
    """The DoA evidence ``(g, shift)`` of one step (part of :func:`detect_kernel`)."""
    # A neighbour whose own deception flag was live last step (its message carries it) is no
    # reference for the others: its claim is known to be suspect.
    flagged = state.since_deception < state.hold_steps
    references = adjacency & ~flagged[..., None, :]
    # Each message also carries its sender's claim variance (its filter's covariance after
    # its current run of stale samples): what a DoS'd claim is worth.
    claim_var = state.claim_variance.of(stale_run)
    ranged = {} if ranges is None else {
        "ranges": ranges,
        "range_log_sigma": _channel_of(channel).log_range_sigma,
        "range_floor_m": _channel_of(channel).range_floor_m,
    }
    return doa_evidence(config, bearings, claimed, references, state.shift, directions=directions,
                        claim_var=claim_var, rows=doa_rows, **ranged)


# Long: the detectors of one step in the order of docs/detection.md (residual CUSUM, GLR, Bernoulli CUSUM,
# DoA, flags), and the new state field by field; each stage is a public function, this only chains them.
def detect_kernel(
    config: DetectionConfig,
    state: DetectorState,
    r: np.ndarray,
    S_inv: np.ndarray,
    stale: np.ndarray,
    bearings: np.ndarray,
    claimed: np.ndarray,
    adjacency: np.ndarray,
    *,
    power: np.ndarray | None = None,
    channel: ChannelConfig | None = None,
    directions: tuple[np.ndarray, np.ndarray] | None = None,
    ranges: np.ndarray | None = None,
    doa_rows: DoaRows | None = None,
) -> tuple[DetectorState, Detection]:
    """:func:`detect` on checked arguments (the team step's form): no copies, no checks.

    ``ranges``: ``range_from_power(power, channel)`` if the caller has it
    (``PhysicalMeasurements.ranges``, the same numbers); computed here otherwise.
    ``doa_rows``: another implementation of the DoA rows (``doa_evidence``'s ``rows``).

    The caller guarantees what :func:`detect` checks: float64 arrays of the
    documented shapes, a bool ``stale``, a bool ``adjacency`` without self
    loops, ``S_inv`` the one of the model ``state`` was built for, and a
    ``channel`` with ``power`` when ``config.use_range``.
    """
    if power is None or not config.use_range:
        ranges = None
    elif ranges is None:
        ranges = range_from_power_kernel(power, _channel_of(channel))

    fresh = ~stale
    z = np.where(fresh, normalised_residual(r, S_inv), 0.0)
    cusum, alarm_cusum = cusum_update(state.cusum, z - config.cusum_bias, config.cusum_threshold, fresh)
    sig = state.signature
    glr_sums, glr, alarm_glr = glr_update(sig, state.glr_sums, r, config.glr_threshold, fresh)
    bern, alarm_dos = cusum_update(state.bernoulli, bernoulli_increments(config, stale), config.bernoulli_threshold)
    stale_run = np.where(stale, np.minimum(state.stale_run + 1, _FAR), 0)
    g, shift = _doa_step(config, state, bearings, claimed, adjacency, stale_run, ranges, channel, directions, doa_rows)
    doa, alarm_doa = cusum_update(state.doa, g - config.doa_bias, config.doa_threshold)

    alarm_dec = alarm_cusum | alarm_glr | alarm_doa
    since_dec = np.where(alarm_dec, 0, np.minimum(state.since_deception + 1, _FAR))
    since_dos = np.where(alarm_dos, 0, np.minimum(state.since_dos + 1, _FAR))
    hold = state.hold_steps
    flag = np.where(since_dos < hold, FLAG_DOS, np.where(since_dec < hold, FLAG_DECEPTION, FLAG_NONE)).astype(np.int8)
    new = DetectorState(
        cusum=cusum,
        bernoulli=bern,
        doa=doa,
        shift=shift,
        since_deception=since_dec,
        since_dos=since_dos,
        hold_steps=hold,
        glr_sums=glr_sums,
        signature=sig,
        stale_run=stale_run,
        claim_variance=state.claim_variance,
    )
    det = Detection(
        z=z,
        cusum=cusum,
        bernoulli=bern,
        doa=doa,
        doa_evidence=g,
        shift=shift,
        alarm_cusum=alarm_cusum,
        alarm_doa=alarm_doa,
        alarm_deception=alarm_dec,
        alarm_dos=alarm_dos,
        flag=flag,
        tau=float(config.cusum_threshold),
        h=float(config.bernoulli_threshold),
        tau_doa=float(config.doa_threshold),
        glr=glr,
        alarm_glr=alarm_glr,
        h_glr=float(config.glr_threshold),
    )
    return new, det
