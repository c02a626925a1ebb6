"""The attack layer's step kernels: samples and commands through the attacked link, batched.

Part of the attack layer (:mod:`resilient.method.attacks` describes the model).
A sample goes, in order, through replay (the recorded position instead of
the current one), deception (``+ alpha``: bias, ramp, random, stealthy,
coordinated), the measurement delay (the sample of ``d`` steps ago, stale),
DoS and nominal loss (stale: the last delivered sample again) and the
user-defined attacks (:mod:`resilient.method.attacks.custom`); a command
through the actuator delay (the command of ``d`` steps ago), the DoS hold
(the last delivered command on the steps whose packet was lost) and the
user-defined attacks.

Randomness: every call of :func:`attack_measurements` draws ``uniform("attack",
(N, 2))`` and ``uniform("dos", (N,))`` whatever the plan, so a run's numbers do
not depend on which robots are attacked; a plan with a delay window also
draws ``uniform("delay", (N,))`` every call (the delays of robots at their
onset), and each user-defined attack draws from its own streams
(:class:`~resilient.method.attacks.custom.AttackStreams`). A stream never drawn
from changes none of the others (:mod:`resilient.method.streams`).

This module runs on the testbed: standard library and numpy only.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np

from ..streams import Streams
from ..validation import as_float_array, check_int
from .custom import AttackStreams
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
    delay_steps : ndarray of int64, shape (..., N), or None
        Each robot's delay ``d`` (steps) drawn at its onset, 0 before; None without delay in the plan.
    cmd_delay : ndarray of int64, shape (..., N), or None
        Delay of this step's command (0: none).
    delayed : ndarray of bool, shape (..., N), or None
        The sample is stale because it was delayed, not lost (its command is delayed, not held).
    sent_u : tuple of ndarray, shape (..., N, p) each
        The last ``delay_depth`` commands sent, oldest first (empty without delay).
    sent_y : tuple of ndarray, shape (..., N, m) each
        The last ``delay_depth`` samples sent, oldest first (empty without a measurement delay).
    recorded : tuple of ndarray, shape (..., N, 2) each
        Replay: the position recorded at each step of the recording (empty without replay).
    user : tuple
        The user-defined attacks' states, in the order of ``plan.user_attacks``.
    user_active : tuple of ndarray of bool, shape (..., N) each
        Their windows open at the last step (read by :func:`attack_commands`).
    user_attacks : tuple of LinkAttack
        The plan's user-defined attacks (for :func:`attack_commands`, which has no plan).
    k : int
        Step of the last :func:`attack_measurements` call (-1 before the first).
    """

    last_y: np.ndarray
    has_y: np.ndarray
    alpha: np.ndarray
    latched: np.ndarray
    last_u: np.ndarray
    has_u: np.ndarray
    delay_steps: np.ndarray | None = None
    cmd_delay: np.ndarray | None = None
    delayed: np.ndarray | None = None
    sent_u: tuple[np.ndarray, ...] = ()
    sent_y: tuple[np.ndarray, ...] = ()
    recorded: tuple[np.ndarray, ...] = ()
    user: tuple[Any, ...] = ()
    user_active: tuple[np.ndarray, ...] = ()
    user_attacks: tuple[Any, ...] = ()
    k: int = -1


def _zeros(shape: tuple[int, ...], dtype: Any = float) -> np.ndarray:
    z = np.zeros(shape, dtype)
    z.setflags(write=False)  # shared by every slot of a history: never written
    return z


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
    depth = plan.delay_depth
    delay = plan.any_delay
    user = tuple(a.init_state(plan.batch_shape, plan.n_robots, m, p) for a in plan.user_attacks)
    return AttackState(
        last_y=np.zeros(lead + (m,)),
        has_y=np.zeros(lead, bool),
        alpha=np.zeros(lead + (2,)),
        latched=np.zeros(lead, bool),
        last_u=np.zeros(lead + (p,)),
        has_u=np.zeros(lead, bool),
        delay_steps=np.zeros(lead, np.int64) if delay else None,
        cmd_delay=np.zeros(lead, np.int64) if delay else None,
        delayed=np.zeros(lead, bool) if plan.any_measurement_delay else None,
        sent_u=(_zeros(lead + (p,)),) * depth if delay else (),
        sent_y=(_zeros(lead + (m,)),) * depth if plan.any_measurement_delay else (),
        recorded=(_zeros(lead + (2,)),) * plan.record_depth,
        user=user,
        user_active=tuple(np.zeros(lead, bool) for _ in user),
        user_attacks=plan.user_attacks,
        k=-1,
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
    u_dly = streams.uniform("delay", (n,)) if plan.any_delay else None

    dec_on = plan.has_deception & (plan.dec_start <= k) & (k < plan.dec_end)
    dos_on = (plan.dos_start <= k) & (k < plan.dos_end)
    alpha, alpha_latched, latched = _deception(plan, k, dec_on, u_atk, state)
    y_d = y.copy()
    recorded = state.recorded
    if plan.any_replay:
        y_d[..., :2], recorded = _replay(plan, k, y, recorded)
    y_d[..., :2] += alpha
    if dos_on.any():
        p_stale = np.where(dos_on, 1.0 - (1.0 - plan.dos_mu) * (1.0 - plan.link_loss), plan.link_loss)
    else:
        p_stale = plan.link_loss
    lost = (u_dos < p_stale) & state.has_y
    new = state
    if u_dly is not None:
        y_d, lost, new = _delay_measurements(plan, k, y_d, lost, u_dly, state)
    stale = lost if new.delayed is None else lost | new.delayed
    y_a = np.where(lost[..., None], state.last_y, y_d)
    if plan.user_attacks:
        y_a, stale, new = _user_measurements(plan, k, y_a, stale, new, streams)
    new = new._replace(
        last_y=y_a,
        has_y=np.ones_like(state.has_y),
        alpha=alpha_latched,
        latched=latched,
        recorded=recorded,
        k=int(k),
    )
    return y_a, stale, new


def _deception(
    plan: AttackPlan, k: int, dec_on: np.ndarray, u_atk: np.ndarray, state: AttackState
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """This step's deception vector ``alpha (..., N, 2)``, and the latched vectors and flags after it."""
    if not dec_on.any():
        # No deception anywhere this step (most steps): nothing latches and the bias is 0,
        # as the selects below would give.
        return np.zeros(state.alpha.shape), state.alpha, state.latched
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
        if plan.any_coordinated:
            # Coordinated liars take their group leader's draw: one vector for the group.
            own = np.broadcast_to(np.arange(plan.n_robots), plan.dec_leader.shape)
            leader = np.where(plan.dec_leader >= 0, plan.dec_leader, own)
            fresh = np.take_along_axis(fresh, leader[..., None], axis=-2)
    alpha_latched = np.where(latch_now[..., None], fresh, state.alpha) if latching else state.alpha
    latched = state.latched | latch_now if latching else state.latched
    alpha = np.where(redraw[..., None], fresh, alpha_latched) if redrawing else alpha_latched
    ramped = prof == 2
    if ramped.any():
        ramp = np.clip((k - plan.dec_start + 1) / plan.dec_ramp_steps, 0.0, 1.0)
        alpha = np.where(ramped[..., None], alpha_latched * ramp[..., None], alpha)
    return np.where(dec_on[..., None], alpha, 0.0), alpha_latched, latched


def _select(index: np.ndarray, on: np.ndarray, slots: tuple[np.ndarray, ...], out: np.ndarray) -> np.ndarray:
    """``out`` with ``slots[index]`` where ``on`` (per robot: ``index``, ``on`` ``(..., N)``)."""
    for j in np.unique(index[on]).tolist():
        out = np.where((on & (index == j))[..., None], slots[j], out)
    return out


def _replay(
    plan: AttackPlan, k: int, y: np.ndarray, recorded: tuple[np.ndarray, ...]
) -> tuple[np.ndarray, tuple[np.ndarray, ...]]:
    """Record this step's positions where a recording is open; return the positions to deliver and the recording."""
    age = k - plan.rep_rec_start
    rec_on = (age >= 0) & (age < plan.rep_rec_len)
    pos = y[..., :2]
    if rec_on.any():
        slots = list(recorded)
        for j in np.unique(age[rec_on]).tolist():
            slots[j] = np.where((rec_on & (age == j))[..., None], pos, slots[j])
        recorded = tuple(slots)
    play = (plan.rep_start <= k) & (k < plan.rep_end)
    if play.any():
        pos = _select((k - plan.rep_start) % plan.rep_rec_len, play, recorded, pos)
    return pos, recorded


def _delay_measurements(
    plan: AttackPlan, k: int, y_d: np.ndarray, lost: np.ndarray, u_dly: np.ndarray, state: AttackState
) -> tuple[np.ndarray, np.ndarray, AttackState]:
    """Latch the delays at onset, keep the samples sent, and deliver the old ones on a delayed measurement link."""
    assert state.delay_steps is not None  # init_attack_state made it: the plan has a delay window
    on = (plan.dly_start <= k) & (k < plan.dly_end)
    d = state.delay_steps
    latch = on & (d == 0)
    if latch.any():
        span = plan.dly_high - plan.dly_low + 1
        drawn = plan.dly_low + np.minimum((u_dly * span).astype(np.int64), span - 1)
        d = np.where(latch, drawn, d)
    cmd_delay = np.where(on, d, 0)
    new = state._replace(delay_steps=d, cmd_delay=cmd_delay)
    if state.delayed is None:
        return y_d, lost, new
    sent_y = state.sent_y[1:] + (y_d,)
    # A delayed sample is d steps old (its sequence number says so): stale, and the old one is delivered.
    meas = on & plan.dly_meas & state.has_y
    old = meas & (k - d >= 0)
    y_x = _select(d, old, tuple(reversed(sent_y)), y_d) if old.any() else y_d
    y_x = np.where((meas & ~old)[..., None], state.last_y, y_x)
    return y_x, lost, new._replace(sent_y=sent_y, delayed=meas & ~lost)


def _read_only(a: np.ndarray) -> np.ndarray:
    v = a.view()
    v.flags.writeable = False
    return v


def _user_measurements(
    plan: AttackPlan, k: int, y_a: np.ndarray, stale: np.ndarray, state: AttackState, streams: Streams
) -> tuple[np.ndarray, np.ndarray, AttackState]:
    """The user-defined attacks' ``measurements`` (every one, every step), kept where their windows are open."""
    on = (plan.usr_start <= k) & (k < plan.usr_end)
    users, active = list(state.user), []
    for i, (a, prefix) in enumerate(zip(plan.user_attacks, plan.user_prefixes, strict=True)):
        act = on & (plan.usr_index == i)
        out = a.measurements(int(k), _read_only(y_a), _read_only(stale), _read_only(act), users[i],
                             AttackStreams(streams, prefix))
        if not isinstance(out, tuple) or len(out) != 3:
            raise TypeError(f"{type(a).__name__}.measurements: expected (y, stale, state), got {type(out).__name__}")
        y_u = np.asarray(out[0])
        st_u = np.asarray(out[1])
        if y_u.shape != y_a.shape or y_u.dtype.kind not in "fiu":
            raise ValueError(f"{type(a).__name__}.measurements: expected y of shape {y_a.shape}, got {y_u.shape}")
        if st_u.shape != stale.shape or st_u.dtype != bool:
            raise ValueError(
                f"{type(a).__name__}.measurements: expected a bool stale of shape {stale.shape}, "
                f"got {st_u.dtype} {st_u.shape}"
            )
        y_a = np.where(act[..., None], y_u, y_a)
        if not np.isfinite(y_a).all():
            raise FloatingPointError(f"{type(a).__name__}.measurements: non-finite sample at step {k}")
        stale = np.where(act, st_u, stale)
        users[i] = out[2]
        active.append(act)
    return y_a, stale, state._replace(user=tuple(users), user_active=tuple(active))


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
    """:func:`attack_commands` on checked arguments (the step and the plan's delays travel in ``state``)."""
    sent_u = state.sent_u
    u_x = u
    if state.cmd_delay is not None:
        sent_u = sent_u[1:] + (np.array(u, dtype=float, copy=True),)
        on = state.cmd_delay > 0
        if on.any():
            u_x = _select(state.cmd_delay, on, tuple(reversed(sent_u)), u)
    # A packet lost on the link (DoS, nominal loss) holds the last delivered command; a delayed one does not.
    hold = stale & state.has_u if state.delayed is None else stale & ~state.delayed & state.has_u
    u_a = np.where(hold[..., None], state.last_u, u_x)
    users = state.user
    if users:
        users, u_a = _user_commands(u_a, state)
    return u_a, state._replace(last_u=u_a, has_u=np.ones_like(state.has_u), sent_u=sent_u, user=users)


def _user_commands(u_a: np.ndarray, state: AttackState) -> tuple[tuple[Any, ...], np.ndarray]:
    """The user-defined attacks' ``commands``, kept where their windows are open (``state.user_active``)."""
    users = list(state.user)
    for i, (a, act) in enumerate(zip(state.user_attacks, state.user_active, strict=True)):
        out = a.commands(state.k, _read_only(u_a), _read_only(act), users[i])
        if not isinstance(out, tuple) or len(out) != 2:
            raise TypeError(f"{type(a).__name__}.commands: expected (u, state), got {type(out).__name__}")
        u_u = np.asarray(out[0])
        if u_u.shape != u_a.shape or u_u.dtype.kind not in "fiu":
            raise ValueError(f"{type(a).__name__}.commands: expected u of shape {u_a.shape}, got {u_u.shape}")
        u_a = np.where(act[..., None], u_u, u_a)
        if not np.isfinite(u_a).all():
            raise FloatingPointError(f"{type(a).__name__}.commands: non-finite command at step {state.k}")
        users[i] = out[1]
    return tuple(users), u_a
