"""Attack schedules: the attacks of a run, as the user writes them, and their compilation into a plan.

Part of the attack layer (:mod:`resilient.method.attacks` describes the model).
An :class:`AttackSchedule` holds entries of every kind: :class:`Deception`,
:class:`DoS`, :class:`Coordinated` (here), :class:`~resilient.method.attacks.link.Delay`,
:class:`~resilient.method.attacks.link.Replay`,
:class:`~resilient.method.attacks.stealthy.Stealthy` and
:class:`~resilient.method.attacks.custom.UserDefined`; it compiles into an
:class:`resilient.method.attacks.plan.AttackPlan`.

This module runs on the testbed: standard library and numpy only.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from typing import Any

import numpy as np

from ..constants import KIND_DECEPTION, KIND_DOS, TIME_STEP
from ..validation import as_float_array, check_choice, check_int, check_interval, check_probability, check_real
from .custom import UserDefined, same_attack
from .entry import check_targets, check_window
from .link import Delay, Replay
from .plan import NEVER, PROFILES, AttackPlan, window_step
from .stealthy import Stealthy

__all__ = ["Deception", "DoS", "Coordinated", "AttackSchedule", "ENTRY_TYPES", "entry_family", "entry_kind"]


def _check_lie(entry: Any, *, need_targets: bool) -> None:
    """Check and normalise the fields :class:`Deception` and :class:`Coordinated` share, in place (frozen)."""
    object.__setattr__(entry, "targets", check_targets(entry.targets))
    if need_targets and not entry.targets:
        raise ValueError("targets: expected at least one liar, got none")
    start, end = check_window(entry.start_s, entry.end_s)
    object.__setattr__(entry, "start_s", start)
    object.__setattr__(entry, "end_s", end)
    check_choice("profile", entry.profile, PROFILES)
    object.__setattr__(entry, "magnitude", _magnitude(entry.magnitude))
    object.__setattr__(entry, "ramp_s", check_real("ramp_s", entry.ramp_s, low=0.0, low_open=True))


def _magnitude(mag: Any) -> tuple[float, float]:
    return check_interval("magnitude", mag, lambda n, v: check_real(n, v, low=0.0, high=10.0),
                          "a pair (low, high) in m")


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
        _check_lie(self, need_targets=False)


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
        object.__setattr__(self, "targets", check_targets(self.targets))
        start, end = check_window(self.start_s, self.end_s)
        object.__setattr__(self, "start_s", start)
        object.__setattr__(self, "end_s", end)
        mu = check_probability("mu", self.mu)
        if mu == 0.0:
            raise ValueError("mu: expected a probability in (0, 1], got 0.0 (an attack that never acts)")
        object.__setattr__(self, "mu", mu)


@dataclasses.dataclass(frozen=True)
class Coordinated:
    """A coordinated deception (type 1): every target adds the *same* vector, drawn once at onset.

    The liars' claims are their true positions translated by one vector: the
    team's formation as if it stood elsewhere, so the liars' claims agree
    with each other's bearings (the DoA check between two liars sees no
    inconsistency) and only honest neighbours can tell.

    Parameters
    ----------
    targets : sequence of int
        0-based robot indices (the liars); the lowest one's draw is the common vector.
    start_s : float
        Onset (s), common to every target.
    end_s : float or None
        End (s, exclusive); ``None`` lasts to the end of the run.
    profile : {"bias", "ramp", "random"}
        Shape of the common vector over time (as :class:`Deception`'s).
    magnitude : (float, float)
        Bounds ``(low, high)`` of its length (m).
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
        _check_lie(self, need_targets=True)


#: The entries a schedule holds.
ENTRY_TYPES = (Deception, DoS, Coordinated, Stealthy, Replay, Delay, UserDefined)
# Per robot at most one window per family; the deceptions share the deception arrays of a plan.
_FAMILY = {
    Deception: "deception",
    Coordinated: "deception",
    Stealthy: "deception",
    DoS: "dos",
    Replay: "replay",
    Delay: "delay",
    UserDefined: "user",
}


def entry_family(entry: Any) -> str:
    """The family of a schedule entry: ``"deception"`` (deception, coordinated, stealthy), ``"dos"``, ...

    A robot has at most one window per family.
    """
    return _FAMILY[type(entry)]


def entry_kind(entry: Any) -> int:
    """The type a schedule entry counts as in the metrics: 1 deception, 2 DoS (delay too; a user's its kind)."""
    if isinstance(entry, UserDefined):
        return entry.kind
    return KIND_DOS if isinstance(entry, (DoS, Delay)) else KIND_DECEPTION


Entry = Deception | DoS | Coordinated | Stealthy | Replay | Delay | UserDefined


@dataclasses.dataclass(frozen=True)
class AttackSchedule:
    """The attacks of one run (possibly none).

    Parameters
    ----------
    attacks : sequence of entries
        :class:`Deception`, :class:`DoS`, :class:`Coordinated`, ``Stealthy``,
        ``Replay``, ``Delay``, ``UserDefined`` (:data:`ENTRY_TYPES`). Per
        robot at most one window per family (:func:`entry_family`: the three
        deceptions share one), so the hybrid scenario (deception, then DoS a
        few seconds later) is one schedule.
    """

    attacks: tuple[Entry, ...] = ()

    def __post_init__(self) -> None:
        atk = self.attacks
        if isinstance(atk, ENTRY_TYPES):
            atk = (atk,)
        if not isinstance(atk, (Sequence, np.ndarray)) or isinstance(atk, (str, bytes)):
            raise TypeError(f"attacks: expected a sequence of attack entries, got {type(atk).__name__}")
        atk = tuple(atk)
        seen: dict[tuple[str, int], int] = {}
        names = ", ".join(t.__name__ for t in ENTRY_TYPES)
        for i, a in enumerate(atk):
            if type(a) not in _FAMILY:
                raise TypeError(f"attacks[{i}]: expected one of {names}, got {type(a).__name__}")
            kind = entry_family(a)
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

        ``kind`` is the type each entry counts as (:func:`entry_kind`). The one place windows are
        built from a schedule: logs (``attack_windows``) and the sweep's replay take them from here.
        """
        rows: list[tuple[int, int, float, float]] = []
        for a in self.attacks:
            end = float("inf") if a.end_s is None else float(a.end_s)
            rows.extend((int(t), entry_kind(a), float(a.start_s), end) for t in a.targets)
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
            dec_leader=np.full(n, -1, np.int64),
            rep_start=np.full(n, NEVER, np.int64),
            rep_end=np.full(n, NEVER, np.int64),
            rep_rec_start=np.full(n, NEVER, np.int64),
            rep_rec_len=np.ones(n, np.int64),
            dly_start=np.full(n, NEVER, np.int64),
            dly_end=np.full(n, NEVER, np.int64),
            dly_low=np.zeros(n, np.int64),
            dly_high=np.zeros(n, np.int64),
            dly_meas=np.zeros(n, bool),
            usr_index=np.full(n, -1, np.int64),
            usr_start=np.full(n, NEVER, np.int64),
            usr_end=np.full(n, NEVER, np.int64),
        )
        users: list[Any] = []
        for i, a in enumerate(self.attacks):
            for t in a.targets:
                if t >= n:
                    raise ValueError(f"attacks[{i}].targets: robot {t} does not exist in a team of {n} (0-based)")
            _compile_entry(a, list(a.targets), dt, f, users)
        return AttackPlan(dt=dt, user_attacks=tuple(users), **f)


def _compile_entry(a: Any, idx: list[int], dt: float, f: dict[str, np.ndarray], users: list[Any]) -> None:
    """Write one entry's windows into the plan's arrays ``f`` (and its user attack into ``users``)."""
    if isinstance(a, (Deception, Coordinated, Stealthy)):
        f["dec_start"][idx] = window_step(a.start_s, dt)
        f["dec_end"][idx] = window_step(a.end_s, dt)
        if isinstance(a, Stealthy):
            reach, ramp_steps = a.ramp(dt)
            f["dec_profile"][idx] = PROFILES.index("ramp") + 1
            f["dec_low"][idx] = f["dec_high"][idx] = reach
            f["dec_ramp_steps"][idx] = ramp_steps
        else:
            f["dec_profile"][idx] = PROFILES.index(a.profile) + 1
            f["dec_low"][idx], f["dec_high"][idx] = a.magnitude
            f["dec_ramp_steps"][idx] = max(1.0, a.ramp_s / dt)
        if isinstance(a, Coordinated):
            f["dec_leader"][idx] = min(idx)
    elif isinstance(a, DoS):
        f["dos_start"][idx] = window_step(a.start_s, dt)
        f["dos_end"][idx] = window_step(a.end_s, dt)
        f["dos_mu"][idx] = a.mu
    elif isinstance(a, Replay):
        start = window_step(a.start_s, dt)
        rec_start = window_step(a.record_start_s, dt)
        if start - rec_start < 1:
            raise ValueError(f"record_s: the recording of {a} holds no step at dt = {dt} s")
        f["rep_start"][idx] = start
        f["rep_end"][idx] = window_step(a.end_s, dt)
        f["rep_rec_start"][idx] = rec_start
        f["rep_rec_len"][idx] = start - rec_start
    elif isinstance(a, Delay):
        f["dly_start"][idx] = window_step(a.start_s, dt)
        f["dly_end"][idx] = window_step(a.end_s, dt)
        f["dly_low"][idx], f["dly_high"][idx] = a.steps_range
        f["dly_meas"][idx] = a.measurements
    else:  # UserDefined
        j = next((j for j, b in enumerate(users) if same_attack(a.attack, b)), None)
        if j is None:
            users.append(a.attack)
            j = len(users) - 1
        f["usr_index"][idx] = j
        f["usr_start"][idx] = window_step(a.start_s, dt)
        f["usr_end"][idx] = window_step(a.end_s, dt)
