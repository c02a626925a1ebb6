"""Compiled attack plans: per-robot arrays of attack windows over control steps, batched over runs.

Part of the attack layer (:mod:`resilient.method.attacks` describes the model).
:meth:`resilient.method.attacks.schedule.AttackSchedule.compile`
makes an :class:`AttackPlan`; :meth:`AttackPlan.stack` batches plans of runs.

This module runs on the testbed: standard library and numpy only.
"""

from __future__ import annotations

import dataclasses
import functools
from collections.abc import Sequence
from typing import Any, NamedTuple

import numpy as np

from ..constants import KIND_DECEPTION, KIND_DOS
from ..validation import as_float_array, check_int, check_real
from .custom import LinkAttack, check_link_attack, same_attack, stream_prefix

__all__ = ["NEVER", "PROFILES", "window_step", "OpenWindows", "AttackPlan"]

#: Step index used for "no window" / "no end" (far beyond any run).
NEVER = np.iinfo(np.int64).max // 4
#: Deception profiles and their integer codes in an :class:`AttackPlan` (0 = no deception).
PROFILES = ("bias", "ramp", "random")

def window_step(t: float | None, dt: float) -> int:
    """First step ``k`` with ``k * dt >= t`` (s -> step of a window edge); :data:`NEVER` for ``None``.

    The tiny slack absorbs float error in ``t / dt``. :meth:`AttackSchedule.compile` and
    :func:`resilient.method.metrics.open_kinds_from_windows` use it, so plans and logs agree.
    """
    if t is None:
        return int(NEVER)
    return int(np.ceil(t / dt - 1e-9))



#: The arrays of a plan, in order: the deception and DoS windows of the paper's attacks, then the other
#: kinds (each defaults to "no window" when a plan is built without them).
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
    "dec_leader",
    "rep_start",
    "rep_end",
    "rep_rec_start",
    "rep_rec_len",
    "dly_start",
    "dly_end",
    "dly_low",
    "dly_high",
    "dly_meas",
    "usr_index",
    "usr_start",
    "usr_end",
)
_INT_ARRAYS = (
    "dec_start", "dec_end", "dos_start", "dos_end", "dec_leader", "rep_start", "rep_end", "rep_rec_start",
    "rep_rec_len", "dly_start", "dly_end", "dly_low", "dly_high", "usr_index", "usr_start", "usr_end",
)
#: Value of an array that is not given: no window (:data:`NEVER`), no leader / user attack (-1), ...
_ABSENT: dict[str, Any] = {
    "dec_leader": -1,
    "rep_start": NEVER,
    "rep_end": NEVER,
    "rep_rec_start": NEVER,
    "rep_rec_len": 1,
    "dly_start": NEVER,
    "dly_end": NEVER,
    "dly_low": 0,
    "dly_high": 0,
    "dly_meas": False,
    "usr_index": -1,
    "usr_start": NEVER,
    "usr_end": NEVER,
}


def _not_given() -> np.ndarray:
    """Default of the arrays after ``link_loss``: empty, read as "no window" (:data:`_ABSENT`)."""
    return np.empty(0)


class OpenWindows(NamedTuple):
    """Which robots have a window of each kind open at a step (``(..., N)`` bool each): :meth:`AttackPlan.open`."""

    deception: np.ndarray
    dos: np.ndarray
    replay: np.ndarray
    delay: np.ndarray
    user: np.ndarray


@dataclasses.dataclass(frozen=True, eq=False)
class AttackPlan:
    """A compiled schedule: per-robot arrays of shape ``(..., N)`` (leading axes = runs of a batch).

    Windows are half-open step ranges ``[start, end)``; :data:`NEVER` marks
    "no window" (start) or "no end" (end). Made by
    :meth:`AttackSchedule.compile`, batched by :meth:`stack`. The arrays after
    ``link_loss`` may be left out: they then hold no window.

    Attributes
    ----------
    dt : float
        Control step (s).
    dec_start, dec_end : ndarray of int64
        Deception window (steps): ``Deception``, ``Stealthy`` and ``Coordinated``.
    dec_profile : ndarray of int8
        0 no deception, else ``1 + PROFILES.index(profile)`` (``Stealthy`` is a ramp).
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
    dec_leader : ndarray of int64
        -1, or the robot whose draw the deception vector copies (``Coordinated``: one vector for all).
    rep_start, rep_end : ndarray of int64
        Replay playback window (steps).
    rep_rec_start, rep_rec_len : ndarray of int64
        First recorded step and the recording's length (steps, >= 1).
    dly_start, dly_end : ndarray of int64
        Delay window (steps).
    dly_low, dly_high : ndarray of int64
        Range of the delay ``d`` (steps), drawn per robot at onset.
    dly_meas : ndarray of bool
        The delay holds the measurement link too (not only the actuator's).
    usr_index : ndarray of int64
        -1, or the index into :attr:`user_attacks` of the robot's user-defined attack.
    usr_start, usr_end : ndarray of int64
        Its window (steps).
    user_attacks : tuple of LinkAttack
        The user-defined attacks the plan's robots run (:mod:`resilient.method.attacks.custom`).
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
    dec_leader: np.ndarray = dataclasses.field(default_factory=_not_given)
    rep_start: np.ndarray = dataclasses.field(default_factory=_not_given)
    rep_end: np.ndarray = dataclasses.field(default_factory=_not_given)
    rep_rec_start: np.ndarray = dataclasses.field(default_factory=_not_given)
    rep_rec_len: np.ndarray = dataclasses.field(default_factory=_not_given)
    dly_start: np.ndarray = dataclasses.field(default_factory=_not_given)
    dly_end: np.ndarray = dataclasses.field(default_factory=_not_given)
    dly_low: np.ndarray = dataclasses.field(default_factory=_not_given)
    dly_high: np.ndarray = dataclasses.field(default_factory=_not_given)
    dly_meas: np.ndarray = dataclasses.field(default_factory=_not_given)
    usr_index: np.ndarray = dataclasses.field(default_factory=_not_given)
    usr_start: np.ndarray = dataclasses.field(default_factory=_not_given)
    usr_end: np.ndarray = dataclasses.field(default_factory=_not_given)
    user_attacks: tuple[LinkAttack, ...] = ()

    def __post_init__(self) -> None:
        check_real("dt", self.dt, low=0.0, low_open=True)
        shape = np.shape(self.dec_start)
        if len(shape) < 1:
            raise ValueError(f"dec_start: expected shape (..., N), got {shape}")
        for name in _PLAN_ARRAYS:
            value = getattr(self, name)
            if name in _ABSENT and np.shape(value) == (0,):
                value = np.full(shape, _ABSENT[name])  # not given: no window
            a = np.array(value, copy=True)
            if a.shape != shape:
                raise ValueError(f"{name}: expected shape {shape} like dec_start, got {a.shape}")
            if name in _INT_ARRAYS:
                a = a.astype(np.int64)
            elif name == "dec_profile":
                a = a.astype(np.int8)
            elif name == "dly_meas":
                a = a.astype(bool)
            else:
                a = as_float_array(name, a).copy()
            a.setflags(write=False)
            object.__setattr__(self, name, a)
        users = self.user_attacks
        if not isinstance(users, tuple):
            raise TypeError(f"user_attacks: expected a tuple of LinkAttack, got {type(users).__name__}")
        for i, attack in enumerate(users):
            check_link_attack(f"user_attacks[{i}]", attack)
        if np.any(self.usr_index >= len(users)):
            raise ValueError(f"usr_index: expected indices below {len(users)} (the user attacks), got {self.usr_index}")
        if np.any(self.rep_rec_len < 1) or np.any(self.dly_low > self.dly_high):
            raise ValueError("rep_rec_len, dly_low: expected recordings of >= 1 step and dly_low <= dly_high")

    # -- shape ------------------------------------------------------------
    @property
    def n_robots(self) -> int:
        """N."""
        return int(self.dec_start.shape[-1])

    @property
    def batch_shape(self) -> tuple[int, ...]:
        """Leading shape: ``()`` for one run, ``(B,)`` for a batch."""
        return tuple(self.dec_start.shape[:-1])

    def _arrays(self) -> dict[str, np.ndarray]:
        return {k: getattr(self, k) for k in _PLAN_ARRAYS}

    @classmethod
    def stack(cls, plans: Sequence[AttackPlan]) -> AttackPlan:
        """Stack plans of single runs (same N and dt) into a batch plan with a leading axis of runs.

        The user-defined attacks of the batch are the union of the plans' (equal attacks once), in
        order of first appearance; each run's ``usr_index`` is renumbered into it.
        """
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
        users: list[LinkAttack] = []
        index = []
        for p in plans:
            remap = []
            for a in p.user_attacks:
                found = next((j for j, b in enumerate(users) if same_attack(a, b)), None)
                if found is None:
                    users.append(a)
                    found = len(users) - 1
                remap.append(found)
            table = np.asarray(remap + [-1], dtype=np.int64)  # -1 (no attack) maps to the last entry
            index.append(table[p.usr_index])
        arrays = {k: np.stack([getattr(p, k) for p in plans]) for k in _PLAN_ARRAYS}
        arrays["usr_index"] = np.stack(index)
        return cls(dt=plans[0].dt, user_attacks=tuple(users), **arrays)

    def take(self, index: Sequence[int] | np.ndarray) -> AttackPlan:
        """Return the plan of a subset of the runs of a batch (like :meth:`Streams.take`)."""
        if self.batch_shape == ():
            raise ValueError("take: a single-run plan has no batch to index")
        idx = np.asarray(index, dtype=np.intp).ravel()
        return AttackPlan(dt=self.dt, user_attacks=self.user_attacks, **{k: v[idx] for k, v in self._arrays().items()})

    def run(self, b: int) -> AttackPlan:
        """Return the single-run plan of run ``b`` of a batch."""
        if self.batch_shape == ():
            raise ValueError("run: a single-run plan has no batch to index")
        b = check_int("b", b, low=0, high=self.batch_shape[0] - 1)
        return AttackPlan(dt=self.dt, user_attacks=self.user_attacks, **{k: v[b] for k, v in self._arrays().items()})

    # -- which kinds the plan holds (looked up by the step kernels every step) ---------
    @functools.cached_property
    def any_coordinated(self) -> bool:
        """Some robot copies another's deception vector (``Coordinated``)."""
        return bool((self.dec_leader >= 0).any())

    @functools.cached_property
    def any_replay(self) -> bool:
        """Some robot has a replay window."""
        return bool(self.has_replay.any())

    @functools.cached_property
    def any_delay(self) -> bool:
        """Some robot has a delay window (the ``"delay"`` stream is drawn every step)."""
        return bool(self.has_delay.any())

    @functools.cached_property
    def any_measurement_delay(self) -> bool:
        """Some robot's delay holds its measurement link."""
        return bool((self.has_delay & self.dly_meas).any())

    @functools.cached_property
    def delay_depth(self) -> int:
        """Commands (and samples) a delayed link keeps: the longest delay + 1 (0 without delay)."""
        return int(np.where(self.has_delay, self.dly_high, 0).max(initial=0)) + 1 if self.any_delay else 0

    @functools.cached_property
    def record_depth(self) -> int:
        """Samples a replay keeps: the longest recording (0 without replay)."""
        return int(np.where(self.has_replay, self.rep_rec_len, 0).max(initial=0)) if self.any_replay else 0

    @functools.cached_property
    def user_prefixes(self) -> tuple[str, ...]:
        """Stream-name prefixes of :attr:`user_attacks` (:func:`resilient.method.attacks.custom.stream_prefix`)."""
        return tuple(stream_prefix(a) for a in self.user_attacks)

    # -- who is attacked, how, when --------------------------------------
    @property
    def has_deception(self) -> np.ndarray:
        """``(..., N)`` bool: the robot has a deception window (``Deception``, ``Stealthy``, ``Coordinated``)."""
        return self.dec_profile > 0

    @property
    def has_dos(self) -> np.ndarray:
        """``(..., N)`` bool: the robot has a DoS window."""
        return self.dos_start < NEVER

    @property
    def has_replay(self) -> np.ndarray:
        """``(..., N)`` bool: the robot has a replay window."""
        return self.rep_start < NEVER

    @property
    def has_delay(self) -> np.ndarray:
        """``(..., N)`` bool: the robot has a delay window."""
        return self.dly_start < NEVER

    @property
    def has_user(self) -> np.ndarray:
        """``(..., N)`` bool: the robot has a user-defined attack's window."""
        return self.usr_index >= 0

    @property
    def usr_kind(self) -> np.ndarray:
        """``(..., N)`` int8: the type of the robot's user-defined attack (0 none, 1, 2)."""
        kinds = np.asarray([int(a.kind) for a in self.user_attacks] + [0], dtype=np.int8)
        return kinds[self.usr_index]

    @property
    def has_type1(self) -> np.ndarray:
        """``(..., N)`` bool: the robot has a window counted as deception (type 1)."""
        out = self.has_deception | self.has_replay
        return out | (self.usr_kind == KIND_DECEPTION) if self.user_attacks else out

    @property
    def has_type2(self) -> np.ndarray:
        """``(..., N)`` bool: the robot has a window counted as DoS (type 2: DoS, delay)."""
        out = self.has_dos | self.has_delay
        return out | (self.usr_kind == KIND_DOS) if self.user_attacks else out

    @property
    def attacked(self) -> np.ndarray:
        """``(..., N)`` bool: the robot has any attack window."""
        return self.has_type1 | self.has_type2

    @property
    def kind(self) -> np.ndarray:
        """``(..., N)`` int8 bit set of the robot's windows' types: 1 deception, 2 DoS, 3 both, 0 none."""
        return (self.has_type1 * KIND_DECEPTION + self.has_type2 * KIND_DOS).astype(np.int8)

    def _starts(self) -> list[np.ndarray]:
        """The first step of each kind's window, :data:`NEVER` where the robot has none."""
        return [
            np.where(self.has_deception, self.dec_start, NEVER),
            self.dos_start,
            self.rep_start,
            self.dly_start,
            self.usr_start,
        ]

    @property
    def onset_step(self) -> np.ndarray:
        """``(..., N)`` int64: first step of the robot's first window (:data:`NEVER` if none)."""
        return functools.reduce(np.minimum, self._starts())

    @property
    def last_start_step(self) -> np.ndarray:
        """``(...)`` int64: first step of the last window to open in each run (-1 without any window)."""
        starts = [np.where(s < NEVER, s, -1) for s in self._starts()]
        return functools.reduce(np.maximum, starts).max(axis=-1)

    def open(self, k: int | np.ndarray) -> OpenWindows:
        """The windows open at step ``k``, per kind (``k`` an int or an array broadcasting to ``(..., N)``)."""
        k = np.asarray(k, dtype=np.int64)
        dec = self.has_deception & (self.dec_start <= k) & (k < self.dec_end)
        dos = (self.dos_start <= k) & (k < self.dos_end)
        rep = (self.rep_start <= k) & (k < self.rep_end)
        dly = (self.dly_start <= k) & (k < self.dly_end)
        usr = (self.usr_start <= k) & (k < self.usr_end)
        return OpenWindows(dec, dos, rep, dly, usr)

    def active(self, k: int | np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Return ``(type1_on, type2_on)``, ``(..., N)`` bool: windows counted as deception / DoS open at ``k``.

        Type 1: deception (with stealthy and coordinated), replay, user-defined of kind 1; type 2:
        DoS, delay, user-defined of kind 2. ``k`` is an int or an array broadcasting to ``(..., N)``.
        """
        w = self.open(k)
        t1, t2 = w.deception | w.replay, w.dos | w.delay
        if self.user_attacks:
            kinds = self.usr_kind
            t1 = t1 | (w.user & (kinds == KIND_DECEPTION))
            t2 = t2 | (w.user & (kinds == KIND_DOS))
        return t1, t2

    def kind_at(self, k: int | np.ndarray) -> np.ndarray:
        """``(..., N)`` int8 bit set of the attack types open at step ``k`` (1 deception, 2 DoS)."""
        dec, dos = self.active(k)
        return (dec * KIND_DECEPTION + dos * KIND_DOS).astype(np.int8)

    def kind_of(self, robot: int) -> tuple[str, ...]:
        """Names of the windows of ``robot`` in a single-run plan, e.g. ``("deception", "dos")``.

        Names: ``deception`` (also stealthy and coordinated), ``dos``, ``replay``, ``delay``, and
        ``user:<class name>``.
        """
        if self.batch_shape != ():
            raise ValueError("kind_of: use .kind for a batch plan")
        robot = check_int("robot", robot, low=0, high=self.n_robots - 1)
        out = []
        for name, has in (
            ("deception", self.has_deception),
            ("dos", self.has_dos),
            ("replay", self.has_replay),
            ("delay", self.has_delay),
        ):
            if has[robot]:
                out.append(name)
        if self.has_user[robot]:
            out.append(f"user:{type(self.user_attacks[int(self.usr_index[robot])]).__name__}")
        return tuple(out)

    def __eq__(self, other: Any) -> bool:
        if not isinstance(other, AttackPlan):
            return NotImplemented
        return (
            self.dt == other.dt
            and len(self.user_attacks) == len(other.user_attacks)
            and all(same_attack(a, b) for a, b in zip(self.user_attacks, other.user_attacks, strict=True))
            and all(np.array_equal(getattr(self, k), getattr(other, k)) for k in _PLAN_ARRAYS)
        )

    __hash__ = None  # type: ignore[assignment]
