"""The attack layer: deception and denial of service on the robots' sensor/actuator link.

Paper, eq. (3) and Definitions 1-2, as decided in SPEC::

    y^a_k = (1 - p_k) y_k + p_k y^a_{k-1} + alpha_k

* **Deception** (type 1): ``alpha_k != 0`` inside the attack window, ``p_k = 0``.
  Profiles: ``"bias"`` (constant; magnitude uniform in ``magnitude = (low, high)``
  m, direction uniform, both drawn at onset), ``"ramp"`` (the same vector,
  growing linearly from 0 over ``ramp_s`` seconds, then constant) and
  ``"random"`` (bounded random: a fresh magnitude in ``[low, high]`` and a
  fresh direction every step). The bias is planar: it is added to the first
  two outputs (the position).
* **DoS** (type 2): ``alpha_k = 0``, ``p_k ~ Bernoulli(mu)`` inside the window:
  the sample is *stale*, i.e. the robot gets the last delivered one again.
  Packets carry sequence numbers, so the robot knows a sample is stale
  (``stale`` output). The same link carries the actuator commands: on the
  steps the sample is stale the actuator gets the last delivered command
  (:func:`attack_commands`).
* **Nominal link loss**: packet loss happens without attacks too. A plan
  carries a per-robot nominal loss rate (``link_loss``, 0 by default); a lost
  packet looks exactly like a DoS'd one (stale sample and command). Inside a
  DoS window the two combine, ``p = 1 - (1 - mu)(1 - link_loss)``.

A schedule (:class:`AttackSchedule`) holds several attacks; per robot at most
one deception window and one DoS window (they may overlap). It compiles into an
:class:`AttackPlan` of per-robot arrays over steps, so plans of different runs
stack into one batch (:meth:`AttackPlan.stack`).

Randomness: every call of :func:`attack_measurements` draws ``uniform("attack",
(N, 2))`` and ``uniform("dos", (N,))`` whatever the plan, so a run's numbers do
not depend on which robots are attacked or on the batch it runs in.

This module runs on the testbed: standard library and numpy only.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from typing import Any, NamedTuple

import numpy as np

from ._validate import as_float_array, check_choice, check_int, check_probability, check_real
from .constants import KIND_DECEPTION, KIND_DOS, KIND_NONE, TIME_STEP
from .streams import Streams

__all__ = [
    "Deception",
    "DoS",
    "AttackSchedule",
    "AttackPlan",
    "AttackState",
    "NEVER",
    "PROFILES",
    "KIND_NONE",
    "KIND_DECEPTION",
    "KIND_DOS",
    "window_step",
    "init_attack_state",
    "attack_measurements",
    "attack_commands",
]

#: Step index used for "no window" / "no end" (far beyond any run).
NEVER = np.iinfo(np.int64).max // 4
#: Deception profiles and their integer codes in an :class:`AttackPlan` (0 = no deception).
PROFILES = ("bias", "ramp", "random")


def _targets(value: Any) -> tuple[int, ...]:
    if isinstance(value, (int, np.integer)) and not isinstance(value, (bool, np.bool_)):
        value = (value,)
    if isinstance(value, (str, bytes)) or not isinstance(value, (Sequence, np.ndarray)):
        raise TypeError(f"targets: expected a sequence of 0-based robot indices, got {type(value).__name__} {value!r}")
    out = tuple(check_int(f"targets[{i}]", t, low=0) for i, t in enumerate(value))
    if len(set(out)) != len(out):
        raise ValueError(f"targets: expected distinct robot indices, got {out}")
    return out


def _window(start_s: Any, end_s: Any) -> tuple[float, float | None]:
    start = check_real("start_s", start_s, low=0.0)
    if end_s is None:
        return start, None
    end = check_real("end_s", end_s, low=0.0)
    if end <= start:
        raise ValueError(f"end_s: expected a time after start_s = {start} s (or None), got {end}")
    return start, end


def window_step(t: float | None, dt: float) -> int:
    """First step ``k`` with ``k * dt >= t`` (s -> step of a window edge); :data:`NEVER` for ``None``.

    The tiny slack absorbs float error in ``t / dt``. :meth:`AttackSchedule.compile` and
    :func:`resilient.metrics.open_kinds_from_windows` use it, so plans and logs agree.
    """
    if t is None:
        return int(NEVER)
    return int(np.ceil(t / dt - 1e-9))


@dataclasses.dataclass(frozen=True)
class Deception:
    """A deception attack (type 1) on the position measurements of some robots.

    Parameters
    ----------
    targets : sequence of int
        0-based robot indices (the paper numbers robots from 1).
    start_s : float
        Onset (s after the first control step).
    end_s : float or None
        End (s, exclusive); ``None`` lasts to the end of the run.
    profile : {"bias", "ramp", "random"}
        Shape of ``alpha_k`` (module docstring).
    magnitude : (float, float)
        Bounds ``(low, high)`` of ``||alpha_k||`` (m).
    ramp_s : float
        Time for the ``"ramp"`` profile to reach its full vector (s).
    """

    targets: tuple[int, ...]
    start_s: float
    end_s: float | None = None
    profile: str = "bias"
    magnitude: tuple[float, float] = (0.3, 0.6)
    ramp_s: float = 2.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "targets", _targets(self.targets))
        start, end = _window(self.start_s, self.end_s)
        object.__setattr__(self, "start_s", start)
        object.__setattr__(self, "end_s", end)
        check_choice("profile", self.profile, PROFILES)
        mag = self.magnitude
        if isinstance(mag, (str, bytes)) or not isinstance(mag, (Sequence, np.ndarray)) or len(mag) != 2:
            raise TypeError(f"magnitude: expected a pair (low, high) in m, got {mag!r}")
        low = check_real("magnitude[0]", mag[0], low=0.0, high=10.0)
        high = check_real("magnitude[1]", mag[1], low=0.0, high=10.0)
        if high < low:
            raise ValueError(f"magnitude: expected low <= high, got ({low}, {high})")
        object.__setattr__(self, "magnitude", (low, high))
        object.__setattr__(self, "ramp_s", check_real("ramp_s", self.ramp_s, low=0.0, low_open=True))


@dataclasses.dataclass(frozen=True)
class DoS:
    """A denial-of-service attack (type 2): stale samples and stale commands with probability ``mu``.

    Parameters
    ----------
    targets : sequence of int
        0-based robot indices.
    start_s : float
        Onset (s).
    end_s : float or None
        End (s, exclusive); ``None`` lasts to the end of the run.
    mu : float
        Probability in (0, 1] that a step's sample (and command) is stale.
    """

    targets: tuple[int, ...]
    start_s: float
    end_s: float | None = None
    mu: float = 0.5

    def __post_init__(self) -> None:
        object.__setattr__(self, "targets", _targets(self.targets))
        start, end = _window(self.start_s, self.end_s)
        object.__setattr__(self, "start_s", start)
        object.__setattr__(self, "end_s", end)
        mu = check_probability("mu", self.mu)
        if mu == 0.0:
            raise ValueError("mu: expected a probability in (0, 1], got 0.0 (an attack that never acts)")
        object.__setattr__(self, "mu", mu)


@dataclasses.dataclass(frozen=True)
class AttackSchedule:
    """The attacks of one run (possibly none).

    Parameters
    ----------
    attacks : sequence of Deception or DoS
        Per robot at most one :class:`Deception` and one :class:`DoS` (the
        hybrid scenario: deception, then DoS a few seconds later).
    """

    attacks: tuple[Deception | DoS, ...] = ()

    def __post_init__(self) -> None:
        atk = self.attacks
        if isinstance(atk, (Deception, DoS)):
            atk = (atk,)
        if not isinstance(atk, (Sequence, np.ndarray)) or isinstance(atk, (str, bytes)):
            raise TypeError(f"attacks: expected a sequence of Deception/DoS, got {type(atk).__name__}")
        atk = tuple(atk)
        seen: dict[tuple[str, int], int] = {}
        for i, a in enumerate(atk):
            if not isinstance(a, (Deception, DoS)):
                raise TypeError(f"attacks[{i}]: expected a Deception or DoS, got {type(a).__name__}")
            kind = "deception" if isinstance(a, Deception) else "dos"
            for t in a.targets:
                if (kind, t) in seen:
                    raise ValueError(
                        f"attacks[{i}]: robot {t} already has a {kind} window (attacks[{seen[(kind, t)]}]); "
                        "one window per kind and robot"
                    )
                seen[(kind, t)] = i
        object.__setattr__(self, "attacks", atk)

    @property
    def targets(self) -> tuple[int, ...]:
        """Sorted 0-based indices of every attacked robot."""
        return tuple(sorted({t for a in self.attacks for t in a.targets}))

    def windows(self) -> list[tuple[int, int, float, float]]:
        """The attack windows, sorted: ``(robot, kind, start_s, end_s)`` (kind 1 deception, 2 DoS; ``inf`` = open).

        The one place windows are built from a schedule: logs (``attack_windows``) and
        the sweep's replay take them from here.
        """
        rows: list[tuple[int, int, float, float]] = []
        for a in self.attacks:
            kind = KIND_DECEPTION if isinstance(a, Deception) else KIND_DOS
            end = float("inf") if a.end_s is None else float(a.end_s)
            rows.extend((int(t), kind, float(a.start_s), end) for t in a.targets)
        return sorted(rows)

    def compile(
        self, n_robots: int, dt: float = TIME_STEP, *, link_loss: float | Sequence[float] | np.ndarray = 0.0
    ) -> AttackPlan:
        """Turn the schedule into per-robot arrays over control steps.

        Parameters
        ----------
        n_robots : int
            N; every target must be below it.
        dt : float
            Control step (s).
        link_loss : float or array_like, shape (N,)
            Nominal probability that a sample (and command) is lost without any attack.

        Returns
        -------
        AttackPlan
        """
        n = check_int("n_robots", n_robots, low=1)
        dt = check_real("dt", dt, low=0.0, low_open=True)
        loss = as_float_array("link_loss", link_loss)
        if loss.ndim == 0:
            loss = np.full(n, float(loss))
        if loss.shape != (n,):
            raise ValueError(f"link_loss: expected a probability or shape ({n},), got {loss.shape}")
        if np.any((loss < 0.0) | (loss >= 1.0)):
            raise ValueError(f"link_loss: expected probabilities in [0, 1), got {loss}")
        f = dict(
            dec_start=np.full(n, NEVER, np.int64),
            dec_end=np.full(n, NEVER, np.int64),
            dec_profile=np.zeros(n, np.int8),
            dec_low=np.zeros(n),
            dec_high=np.zeros(n),
            dec_ramp_steps=np.ones(n),
            dos_start=np.full(n, NEVER, np.int64),
            dos_end=np.full(n, NEVER, np.int64),
            dos_mu=np.zeros(n),
            link_loss=loss.copy(),
        )
        for i, a in enumerate(self.attacks):
            for t in a.targets:
                if t >= n:
                    raise ValueError(f"attacks[{i}].targets: robot {t} does not exist in a team of {n} (0-based)")
            idx = list(a.targets)
            if isinstance(a, Deception):
                f["dec_start"][idx] = window_step(a.start_s, dt)
                f["dec_end"][idx] = window_step(a.end_s, dt)
                f["dec_profile"][idx] = PROFILES.index(a.profile) + 1
                f["dec_low"][idx], f["dec_high"][idx] = a.magnitude
                f["dec_ramp_steps"][idx] = max(1.0, a.ramp_s / dt)
            else:
                f["dos_start"][idx] = window_step(a.start_s, dt)
                f["dos_end"][idx] = window_step(a.end_s, dt)
                f["dos_mu"][idx] = a.mu
        return AttackPlan(dt=dt, **f)


_PLAN_ARRAYS = (
    "dec_start",
    "dec_end",
    "dec_profile",
    "dec_low",
    "dec_high",
    "dec_ramp_steps",
    "dos_start",
    "dos_end",
    "dos_mu",
    "link_loss",
)


@dataclasses.dataclass(frozen=True, eq=False)
class AttackPlan:
    """A compiled schedule: per-robot arrays of shape ``(..., N)`` (leading axes = runs of a batch).

    Windows are half-open step ranges ``[start, end)``; :data:`NEVER` marks
    "no window" (start) or "no end" (end). Made by
    :meth:`AttackSchedule.compile`, batched by :meth:`stack`.

    Attributes
    ----------
    dt : float
        Control step (s).
    dec_start, dec_end : ndarray of int64
        Deception window (steps).
    dec_profile : ndarray of int8
        0 no deception, else ``1 + PROFILES.index(profile)``.
    dec_low, dec_high : ndarray of float
        Magnitude bounds (m).
    dec_ramp_steps : ndarray of float
        Ramp length (steps).
    dos_start, dos_end : ndarray of int64
        DoS window (steps).
    dos_mu : ndarray of float
        Stale probability inside the DoS window.
    link_loss : ndarray of float
        Nominal loss probability (all steps).
    """

    dt: float
    dec_start: np.ndarray
    dec_end: np.ndarray
    dec_profile: np.ndarray
    dec_low: np.ndarray
    dec_high: np.ndarray
    dec_ramp_steps: np.ndarray
    dos_start: np.ndarray
    dos_end: np.ndarray
    dos_mu: np.ndarray
    link_loss: np.ndarray

    def __post_init__(self) -> None:
        check_real("dt", self.dt, low=0.0, low_open=True)
        shape = np.shape(self.dec_start)
        if len(shape) < 1:
            raise ValueError(f"dec_start: expected shape (..., N), got {shape}")
        for name in _PLAN_ARRAYS:
            a = np.array(getattr(self, name), copy=True)
            if a.shape != shape:
                raise ValueError(f"{name}: expected shape {shape} like dec_start, got {a.shape}")
            if name in ("dec_start", "dec_end", "dos_start", "dos_end"):
                a = a.astype(np.int64)
            elif name == "dec_profile":
                a = a.astype(np.int8)
            else:
                a = as_float_array(name, a).copy()
            a.setflags(write=False)
            object.__setattr__(self, name, a)

    # -- shape ------------------------------------------------------------
    @property
    def n_robots(self) -> int:
        """N."""
        return int(self.dec_start.shape[-1])

    @property
    def batch_shape(self) -> tuple[int, ...]:
        """Leading shape: ``()`` for one run, ``(B,)`` for a batch."""
        return tuple(self.dec_start.shape[:-1])

    @classmethod
    def stack(cls, plans: Sequence[AttackPlan]) -> AttackPlan:
        """Stack plans of single runs (same N and dt) into a batch plan with a leading axis of runs."""
        plans = list(plans)
        if not plans:
            raise ValueError("plans: expected at least one AttackPlan, got an empty sequence")
        for i, p in enumerate(plans):
            if not isinstance(p, AttackPlan):
                raise TypeError(f"plans[{i}]: expected an AttackPlan, got {type(p).__name__}")
            if p.batch_shape != ():
                raise ValueError(f"plans[{i}]: expected a single-run plan, got batch shape {p.batch_shape}")
            if p.n_robots != plans[0].n_robots or p.dt != plans[0].dt:
                raise ValueError(
                    f"plans[{i}]: expected N = {plans[0].n_robots} and dt = {plans[0].dt} like plans[0], "
                    f"got N = {p.n_robots} and dt = {p.dt}"
                )
        return cls(dt=plans[0].dt, **{k: np.stack([getattr(p, k) for p in plans]) for k in _PLAN_ARRAYS})

    def take(self, index: Sequence[int] | np.ndarray) -> AttackPlan:
        """Return the plan of a subset of the runs of a batch (like :meth:`Streams.take`)."""
        if self.batch_shape == ():
            raise ValueError("take: a single-run plan has no batch to index")
        idx = np.asarray(index, dtype=np.intp).ravel()
        return AttackPlan(dt=self.dt, **{k: getattr(self, k)[idx] for k in _PLAN_ARRAYS})

    def run(self, b: int) -> AttackPlan:
        """Return the single-run plan of run ``b`` of a batch."""
        if self.batch_shape == ():
            raise ValueError("run: a single-run plan has no batch to index")
        b = check_int("b", b, low=0, high=self.batch_shape[0] - 1)
        return AttackPlan(dt=self.dt, **{k: getattr(self, k)[b] for k in _PLAN_ARRAYS})

    # -- who is attacked, how, when --------------------------------------
    @property
    def has_deception(self) -> np.ndarray:
        """``(..., N)`` bool: the robot has a deception window."""
        return self.dec_profile > 0

    @property
    def has_dos(self) -> np.ndarray:
        """``(..., N)`` bool: the robot has a DoS window."""
        return self.dos_start < NEVER

    @property
    def attacked(self) -> np.ndarray:
        """``(..., N)`` bool: the robot has any attack window."""
        return self.has_deception | self.has_dos

    @property
    def kind(self) -> np.ndarray:
        """``(..., N)`` int8 bit set of the robot's windows: 1 deception, 2 DoS, 3 both, 0 none."""
        return (self.has_deception * KIND_DECEPTION + self.has_dos * KIND_DOS).astype(np.int8)

    @property
    def onset_step(self) -> np.ndarray:
        """``(..., N)`` int64: first step of the robot's first window (:data:`NEVER` if none)."""
        return np.minimum(np.where(self.has_deception, self.dec_start, NEVER), self.dos_start)

    def active(self, k: int | np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Return ``(deception_on, dos_on)``, ``(..., N)`` bool, at step ``k``.

        ``k`` is an int or an array broadcasting to ``(..., N)``.
        """
        k = np.asarray(k, dtype=np.int64)
        dec = self.has_deception & (self.dec_start <= k) & (k < self.dec_end)
        dos = (self.dos_start <= k) & (k < self.dos_end)
        return dec, dos

    def kind_at(self, k: int | np.ndarray) -> np.ndarray:
        """``(..., N)`` int8 bit set of the attacks active at step ``k`` (1 deception, 2 DoS)."""
        dec, dos = self.active(k)
        return (dec * KIND_DECEPTION + dos * KIND_DOS).astype(np.int8)

    def kind_of(self, robot: int) -> tuple[str, ...]:
        """Names of the windows of ``robot`` in a single-run plan, e.g. ``("deception", "dos")``."""
        if self.batch_shape != ():
            raise ValueError("kind_of: use .kind for a batch plan")
        robot = check_int("robot", robot, low=0, high=self.n_robots - 1)
        out = []
        if self.has_deception[robot]:
            out.append("deception")
        if self.has_dos[robot]:
            out.append("dos")
        return tuple(out)

    def __eq__(self, other: Any) -> bool:
        if not isinstance(other, AttackPlan):
            return NotImplemented
        return self.dt == other.dt and all(np.array_equal(getattr(self, k), getattr(other, k)) for k in _PLAN_ARRAYS)

    __hash__ = None  # type: ignore[assignment]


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
        raise TypeError(f"streams: expected a resilient.streams.Streams, got {type(streams).__name__}")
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
        Clean samples (output of :func:`resilient.sensing.measure`).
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
    n = plan.n_robots
    u_atk = streams.uniform("attack", (n, 2))
    u_dos = streams.uniform("dos", (n,))

    dec_on, dos_on = plan.active(k)
    # Magnitude and direction of this step's draw; "bias"/"ramp" keep the one of their first active step.
    mag = plan.dec_low + (plan.dec_high - plan.dec_low) * u_atk[..., 0]
    ang = 2.0 * np.pi * u_atk[..., 1]
    fresh = mag[..., None] * np.stack([np.cos(ang), np.sin(ang)], axis=-1)
    latch_now = dec_on & ~state.latched
    alpha_latched = np.where(latch_now[..., None], fresh, state.alpha)
    prof = plan.dec_profile
    ramp = np.clip((k - plan.dec_start + 1) / plan.dec_ramp_steps, 0.0, 1.0)
    alpha = np.where((prof == 3)[..., None], fresh, alpha_latched)
    alpha = np.where((prof == 2)[..., None], alpha_latched * ramp[..., None], alpha)
    alpha = np.where(dec_on[..., None], alpha, 0.0)

    y_d = y.copy()
    y_d[..., :2] += alpha
    p_stale = np.where(dos_on, 1.0 - (1.0 - plan.dos_mu) * (1.0 - plan.link_loss), plan.link_loss)
    stale = (u_dos < p_stale) & state.has_y
    y_a = np.where(stale[..., None], state.last_y, y_d)
    new = state._replace(
        last_y=y_a,
        has_y=np.ones_like(state.has_y),
        alpha=alpha_latched,
        latched=state.latched | latch_now,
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
    hold = stale & state.has_u
    u_a = np.where(hold[..., None], state.last_u, u)
    return u_a, state._replace(last_u=u_a, has_u=np.ones_like(state.has_u))
