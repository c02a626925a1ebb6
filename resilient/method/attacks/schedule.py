"""Attack schedules: the deception and DoS attacks of a run, as the user writes them.

Part of the attack layer (:mod:`resilient.method.attacks` describes the model).
An :class:`AttackSchedule` compiles into an
:class:`resilient.method.attacks.plan.AttackPlan`.

This module runs on the testbed: standard library and numpy only.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from typing import Any

import numpy as np

from ..constants import KIND_DECEPTION, KIND_DOS, TIME_STEP
from ..validation import as_float_array, check_choice, check_int, check_probability, check_real
from .plan import NEVER, PROFILES, AttackPlan, window_step

__all__ = ["Deception", "DoS", "AttackSchedule"]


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
