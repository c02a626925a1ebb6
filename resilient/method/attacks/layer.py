"""The attack layer's step kernels: samples and commands through the attacked link, batched.

Part of the attack layer (:mod:`resilient.method.attacks` describes the model).
Every call of :func:`attack_measurements`
draws ``uniform("attack", (N, 2))`` and ``uniform("dos", (N,))`` whatever the
plan, so a run's numbers do not depend on which robots are attacked.

This module runs on the testbed: standard library and numpy only.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np

from ..streams import Streams
from ..validation import as_float_array, check_int
from .plan import AttackPlan

__all__ = [
    "AttackState",
    "init_attack_state",
    "attack_measurements",
    "attack_commands",
    "attack_measurements_kernel",
    "attack_commands_kernel",
]


class AttackState(NamedTuple):
    """What the attack layer remembers between steps (per robot, arrays ``(..., N, ...)``).

    Attributes
    ----------
    last_y : ndarray, shape (..., N, m)
        Last delivered (possibly corrupted) sample.
    has_y : ndarray, shape (..., N), bool
        A sample has been delivered (the first sample cannot be stale).
    alpha : ndarray, shape (..., N, 2)
        Deception vector drawn at onset (m).
    latched : ndarray, shape (..., N), bool
        ``alpha`` has been drawn.
    last_u : ndarray, shape (..., N, p)
        Last delivered command.
    has_u : ndarray, shape (..., N), bool
        A command has been delivered.
    """

    last_y: np.ndarray
    has_y: np.ndarray
    alpha: np.ndarray
    latched: np.ndarray
    last_u: np.ndarray
    has_u: np.ndarray


def init_attack_state(plan: AttackPlan, n_outputs: int = 2, n_inputs: int = 2) -> AttackState:
    """Return the attack layer's state before the first step.

    Parameters
    ----------
    plan : AttackPlan
    n_outputs : int
        m, width of the samples (>= 2: the deception acts on the first two).
    n_inputs : int
        p, width of the commands.
    """
    plan = _check_plan(plan)
    m = check_int("n_outputs", n_outputs, low=2)
    p = check_int("n_inputs", n_inputs, low=1)
    lead = plan.batch_shape + (plan.n_robots,)
    return AttackState(
        last_y=np.zeros(lead + (m,)),
        has_y=np.zeros(lead, bool),
        alpha=np.zeros(lead + (2,)),
        latched=np.zeros(lead, bool),
        last_u=np.zeros(lead + (p,)),
        has_u=np.zeros(lead, bool),
    )


def _check_plan(plan: Any) -> AttackPlan:
    if not isinstance(plan, AttackPlan):
        raise TypeError(f"plan: expected an AttackPlan (AttackSchedule.compile), got {type(plan).__name__}")
    return plan


def _check_state(state: Any, plan: AttackPlan) -> AttackState:
    if not isinstance(state, AttackState):
        raise TypeError(f"state: expected an AttackState (init_attack_state), got {type(state).__name__}")
    lead = plan.batch_shape + (plan.n_robots,)
    if state.has_y.shape != lead:
        raise ValueError(f"state: expected per-robot shape {lead} like the plan, got {state.has_y.shape}")
    return state


def _check_streams_plan(streams: Any, plan: AttackPlan) -> Streams:
    if not isinstance(streams, Streams):
        raise TypeError(f"streams: expected a resilient.method.streams.Streams, got {type(streams).__name__}")
    want = () if streams.batch is None else (streams.batch,)
    if plan.batch_shape != want:
        raise ValueError(f"plan: expected batch shape {want} to match the streams, got {plan.batch_shape}")
    return streams


def attack_measurements(
    plan: AttackPlan, k: int, y: np.ndarray, state: AttackState, streams: Streams
) -> tuple[np.ndarray, np.ndarray, AttackState]:
    """Apply the attack layer to the samples of step ``k``.

    Parameters
    ----------
    plan : AttackPlan
    k : int
        Control step (0 at the first step).
    y : array_like, shape (..., N, m)
        Clean samples (output of :func:`resilient.method.sensing.measure`).
    state : AttackState
    streams : Streams
        Draws ``uniform("attack", (N, 2))`` and ``uniform("dos", (N,))`` every call.

    Returns
    -------
    y_a : ndarray, shape (..., N, m)
        Delivered samples: ``y + alpha`` (deception) or the last delivered one (stale).
    stale : ndarray, shape (..., N), bool
        The delivered sample is stale (known to the robot from sequence numbers).
    state : AttackState
        Updated state (the input state is not modified).
    """
    plan = _check_plan(plan)
    k = check_int("k", k, low=0)
    state = _check_state(state, plan)
    streams = _check_streams_plan(streams, plan)
    y = as_float_array("y", y)
    m = state.last_y.shape[-1]
    want = plan.batch_shape + (plan.n_robots, m)
    if y.shape != want:
        raise ValueError(f"y: expected shape {want} (plan and state), got {y.shape}")
    return attack_measurements_kernel(plan, k, y, state, streams)


def attack_measurements_kernel(
    plan: AttackPlan, k: int, y: np.ndarray, state: AttackState, streams: Streams
) -> tuple[np.ndarray, np.ndarray, AttackState]:
    """:func:`attack_measurements` on checked arguments (the simulation's and the wrapper's form)."""
    n = plan.n_robots
    u_atk = streams.uniform("attack", (n, 2))
    u_dos = streams.uniform("dos", (n,))

    dec_on, dos_on = plan.active(k)
    if dec_on.any():
        # Each select below is skipped when it would select nothing (the values are the same).
        latch_now = dec_on & ~state.latched
        latching = bool(latch_now.any())
        prof = plan.dec_profile
        redraw = prof == 3  # "random": a fresh bias every step
        redrawing = bool(redraw.any())
        if latching or redrawing:
            # Magnitude and direction of this step's draw; "bias"/"ramp" keep the one of their first active step.
            mag = plan.dec_low + (plan.dec_high - plan.dec_low) * u_atk[..., 0]
            ang = 2.0 * np.pi * u_atk[..., 1]
            fresh = mag[..., None] * np.stack([np.cos(ang), np.sin(ang)], axis=-1)
        alpha_latched = np.where(latch_now[..., None], fresh, state.alpha) if latching else state.alpha
        latched = state.latched | latch_now if latching else state.latched
        alpha = np.where(redraw[..., None], fresh, alpha_latched) if redrawing else alpha_latched
        ramped = prof == 2
        if ramped.any():
            ramp = np.clip((k - plan.dec_start + 1) / plan.dec_ramp_steps, 0.0, 1.0)
            alpha = np.where(ramped[..., None], alpha_latched * ramp[..., None], alpha)
        alpha = np.where(dec_on[..., None], alpha, 0.0)
    else:
        # No deception anywhere this step (most steps): nothing latches and the bias is 0,
        # as the selects above would give.
        alpha_latched, latched = state.alpha, state.latched
        alpha = np.zeros(state.alpha.shape)

    y_d = y.copy()
    y_d[..., :2] += alpha
    if dos_on.any():
        p_stale = np.where(dos_on, 1.0 - (1.0 - plan.dos_mu) * (1.0 - plan.link_loss), plan.link_loss)
    else:
        p_stale = plan.link_loss
    stale = (u_dos < p_stale) & state.has_y
    y_a = np.where(stale[..., None], state.last_y, y_d)
    new = state._replace(
        last_y=y_a,
        has_y=np.ones_like(state.has_y),
        alpha=alpha_latched,
        latched=latched,
    )
    return y_a, stale, new


def attack_commands(
    plan: AttackPlan, k: int, u: np.ndarray, state: AttackState, stale: np.ndarray
) -> tuple[np.ndarray, AttackState]:
    """Apply the attack layer to the commands of step ``k``.

    On the steps whose sample was stale the actuator receives the last
    delivered command instead of ``u`` (same link, same loss).

    Parameters
    ----------
    plan : AttackPlan
    k : int
        Control step.
    u : array_like, shape (..., N, p)
        Commanded inputs (m/s for the single integrator; any command layout of width p).
    state : AttackState
    stale : array_like, shape (..., N), bool
        The ``stale`` output of :func:`attack_measurements` for step ``k``.

    Returns
    -------
    u_a : ndarray, shape (..., N, p)
        Delivered commands.
    state : AttackState
    """
    plan = _check_plan(plan)
    check_int("k", k, low=0)
    state = _check_state(state, plan)
    u = as_float_array("u", u)
    want = plan.batch_shape + (plan.n_robots, state.last_u.shape[-1])
    if u.shape != want:
        raise ValueError(f"u: expected shape {want} (plan and state), got {u.shape}")
    stale = np.asarray(stale)
    if stale.dtype != bool or stale.shape != want[:-1]:
        raise ValueError(f"stale: expected a bool array of shape {want[:-1]}, got {stale.dtype} {stale.shape}")
    return attack_commands_kernel(u, state, stale)


def attack_commands_kernel(u: np.ndarray, state: AttackState, stale: np.ndarray) -> tuple[np.ndarray, AttackState]:
    """:func:`attack_commands` on checked arguments (the step ``k`` plays no part in it)."""
    hold = stale & state.has_u
    u_a = np.where(hold[..., None], state.last_u, u)
    return u_a, state._replace(last_u=u_a, has_u=np.ones_like(state.has_u))
