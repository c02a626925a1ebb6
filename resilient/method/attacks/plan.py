"""Compiled attack plans: per-robot arrays of attack windows over control steps, batched over runs.

Part of the attack layer (:mod:`resilient.method.attacks` describes the model).
:meth:`resilient.method.attacks.schedule.AttackSchedule.compile`
makes an :class:`AttackPlan`; :meth:`AttackPlan.stack` batches plans of runs.

This module runs on the testbed: standard library and numpy only.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from typing import Any

import numpy as np

from ..constants import KIND_DECEPTION, KIND_DOS
from ..validation import as_float_array, check_int, check_real

__all__ = ["NEVER", "PROFILES", "window_step", "AttackPlan"]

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
