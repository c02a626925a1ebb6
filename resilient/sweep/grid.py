"""The grid of a sweep: its configuration, cells, run keys and seeds, and the tasks it is cut into.

Part of :mod:`resilient.sweep`.
"""

from __future__ import annotations

import dataclasses
import hashlib
import math
import re
from collections.abc import Callable, Iterable
from typing import Any

import numpy as np

from resilient.method.constants import DEFENCES, TIME_STEP
from resilient.method.streams import child_generator
from resilient.method.validation import check_bool, check_choice, check_int, check_real

from .strength import DEFAULT_STRENGTH, applies, canonical_strength

__all__ = [
    "CONFIG_FORMAT",
    "ATTACKS",
    "ATTACK_NAMES",
    "USER_PREFIX",
    "is_user_spec",
    "user_attack_token",
    "ID_COLUMNS",
    "RESULT_COLUMNS",
    "RUN_COLUMNS",
    "SUMMARY_COLUMNS",
    "ConfigMismatchError",
    "SweepConfig",
    "Cell",
    "cells",
    "scenario_key",
    "run_key",
    "parse_key",
    "run_seed",
    "run_generators",
    "Task",
    "default_batch_size",
    "plan_tasks",
]

#: Attack kinds of the default grid, the paper's (``"hybrid"``: each compromised robot draws a type).
ATTACKS = ("deception", "dos", "hybrid")
#: Every attack name a grid takes (``resilient.method.scenarios.ATTACK_KINDS``), besides user-defined attacks.
ATTACK_NAMES = ("deception", "dos", "hybrid", "delay", "replay", "stealthy", "coordinated")
#: Start of a user-defined attack's key token (``"user-freeze"`` for ``"my_attacks:Freeze"``).
USER_PREFIX = "user-"

#: Columns of ``runs.csv`` that identify a run.
ID_COLUMNS = ("key", "seed", "n", "fraction", "attack", "defence", "run", "criterion")
#: Columns of ``runs.csv`` a batch runner fills in, per run.
RESULT_COLUMNS = (
    "consensus",  # 1/0: consensus held for the last hold time (criterion column)
    "time_to_consensus_s",  # first time consensus held for the hold time, s (nan if never)
    "max_pairwise_final_m",  # largest pairwise distance of the true positions at the end, m
    "duration_s",  # simulated time of the run, s
    "n_attacked",  # compromised robots
    "n_detected",  # compromised robots flagged after their attack started
    "detection_delays_s",  # per compromised robot (0-based index order), space-separated, nan = missed
    "wrong_type",  # compromised robots whose first flag named the wrong attack type
    "false_alarms",  # alarms raised by honest robots / outside attack windows
    "false_alarms_per_robot_min",  # false_alarms per robot-minute of observation
    "observed_robot_min",  # robot-minutes over which false alarms were counted
    "isolated_followers",  # P2 followers with no path to a leader at the end
    "connected_at_start",  # 1/0: the 0.8 m disk graph was connected at t = 0
    "stalled",  # 1/0: ended early without consensus (no progress for TeamConfig.stall_s)
)
#: All columns of ``runs.csv``, in file order.
RUN_COLUMNS = ID_COLUMNS + RESULT_COLUMNS
#: Columns of ``summary.csv``, one row per cell.
SUMMARY_COLUMNS = (
    "n",
    "fraction",
    "attack",
    "strength",
    "defence",
    "criterion",
    "consensus_radius_m",
    "runs",
    "consensus_rate",
    "ci_low",
    "ci_high",
    "time_to_consensus_median_s",
    "detection_delay_median_s",
    "false_alarms_per_robot_min",
    "connected_at_start_rate",
    "consensus_rate_connected",
)

#: Format tag of a sweep's ``config.json``.
CONFIG_FORMAT = "resilient.sweep/1"


class ConfigMismatchError(ValueError):
    """Raised by a resume when the directory's config.json differs from the one given."""


_SPEC_RE = re.compile(r"^(?P<where>.+):(?P<name>[A-Za-z_][A-Za-z0-9_]*)$")
_MODULE_RE = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*(\.[A-Za-z_][A-Za-z0-9_]*)*$")


def is_user_spec(text: Any) -> bool:
    """Whether ``text`` names a user-defined attack: ``"module:Name"`` or ``"path/to/file.py:Name"``."""
    if not isinstance(text, str):
        return False
    m = _SPEC_RE.match(text)
    if m is None:
        return False
    where = m.group("where")
    return where.endswith(".py") or bool(_MODULE_RE.match(where))


def user_attack_token(spec: str, name: str = "attacks") -> str:
    """The key token of a user-defined attack: :data:`USER_PREFIX` and its class name, lowercase, ``[a-z0-9-]``.

    Raises
    ------
    ValueError
        Naming ``name`` when ``spec`` is not ``module:Name`` or ``path/to/file.py:Name``.
    """
    if not is_user_spec(spec):
        raise ValueError(
            f"{name}: expected an attack among {', '.join(ATTACK_NAMES)} or a user-defined attack "
            f"'module:Name' / 'path/to/file.py:Name', got {spec!r}"
        )
    cls = spec.rsplit(":", 1)[1]
    return USER_PREFIX + re.sub(r"[^a-z0-9]+", "-", cls.lower()).strip("-")


# --------------------------------------------------------------------------- config


def _tuple_of(name: str, value: Any, check: Callable[[str, Any], Any]) -> tuple:
    if isinstance(value, (str, bytes)) or not isinstance(value, Iterable):
        raise TypeError(f"{name}: expected a sequence, got {type(value).__name__} {value!r}")
    out = tuple(check(f"{name}[{i}]", v) for i, v in enumerate(value))
    if not out:
        raise ValueError(f"{name}: expected at least one value, got an empty sequence")
    if len(set(out)) != len(out):
        raise ValueError(f"{name}: expected distinct values, got {list(out)}")
    return out


@dataclasses.dataclass(frozen=True)
class SweepConfig:
    """The grid of a Monte Carlo sweep and everything that changes its numbers.

    Execution choices (batch size, workers, engine) are *not* part of it:
    they never change a result, so a sweep may be resumed with other ones.

    Parameters
    ----------
    sizes : tuple of int
        Team sizes N (each >= 2).
    fractions : tuple of float
        Fractions of compromised robots, each in [0, 1] (the count is
        ``scenarios.random_schedule``'s rounding of ``fraction * N``).
    attacks : tuple of str
        Attack kinds among :data:`ATTACK_NAMES`, or user-defined attacks: a spec
        ``"module:Name"`` / ``"path/to/file.py:Name"`` is stored as its key token
        (:func:`user_attack_token`, e.g. ``"user-freeze"``), the spec in ``user_attacks``.
    defences : tuple of str
        Defences among :data:`DEFENCES`.
    runs : int
        Runs per cell (>= 1).
    seed : int
        Root seed (>= 0); with the run key it fixes every run.
    max_duration_s : float
        Longest simulated time of a run, s; a run stops earlier once
        consensus has held for the hold time after every attack started.
        30 s is twice the longest time to consensus we measured (15.3 s over
        100 runs, N = 8, deception; 13.7 s over 60 runs, N = 24, hybrid), so
        a run that has not converged by then is counted as failed.
    barrier : bool
        ``False`` (the paper's simulations): single-integrator motion without
        collision avoidance, consensus judged pairwise (every pair within
        0.4 m). ``True``: unicycles behind the barrier certificate, consensus
        judged against the centroid (every robot within the reachable radius
        of its N, :mod:`resilient.method.consensus_radius`: 0.4 m up to N = 8),
        see SPEC "Packing check".
    attack_start_s : (float, float)
        Range of the attack onsets, s; each compromised robot draws its own
        uniformly (``scenarios.random_schedule``).
    require_connected : bool
        ``False`` (the paper's condition): initial positions only need every
        robot within 0.8 m of another; whether the disk graph was connected is
        recorded (``connected_at_start``). ``True`` redraws until it is.
    strengths : tuple of str
        Attack-strength levels (:mod:`resilient.sweep.strength` tokens:
        ``"default"``, ``"mu0.95"``, ``"mag0.8-1.2"``, ...), stored canonical.
        Each attack is paired with the levels that change it
        (:func:`resilient.sweep.strength.applies`); every level must change at
        least one attack of the grid. ``("default",)`` is the grid without a
        strength axis: same cells, keys, seeds and rows.
    user_attacks : tuple of (str, str)
        ``(token, spec)`` of each user-defined attack of ``attacks`` (filled from the specs given
        there). The spec is imported where the runs are made (:mod:`resilient.sweep.user_attack`);
        a relative path is read from the working directory.
    """

    sizes: tuple[int, ...] = (8, 12, 16, 20, 24)
    fractions: tuple[float, ...] = (0.25, 0.5, 0.75)
    attacks: tuple[str, ...] = ATTACKS
    defences: tuple[str, ...] = DEFENCES
    runs: int = 1000
    seed: int = 0
    max_duration_s: float = 30.0
    barrier: bool = False
    attack_start_s: tuple[float, float] = (2.0, 6.0)
    require_connected: bool = False
    strengths: tuple[str, ...] = (DEFAULT_STRENGTH,)
    user_attacks: tuple[tuple[str, str], ...] = ()

    def __post_init__(self) -> None:
        set_ = lambda k, v: object.__setattr__(self, k, v)  # noqa: E731 - frozen dataclass
        set_("sizes", _tuple_of("sizes", self.sizes, lambda n, v: check_int(n, v, low=2)))
        set_("fractions", _tuple_of("fractions", self.fractions, lambda n, v: check_real(n, v, low=0.0, high=1.0)))
        attacks, users = _attacks_and_users(self.attacks, self.user_attacks)
        set_("attacks", attacks)
        set_("user_attacks", users)
        set_("defences", _tuple_of("defences", self.defences, lambda n, v: check_choice(n, v, DEFENCES)))
        set_("runs", check_int("runs", self.runs, low=1))
        set_("seed", check_int("seed", self.seed, low=0))
        set_("max_duration_s", check_real("max_duration_s", self.max_duration_s, low=0.0, low_open=True))
        set_("barrier", check_bool("barrier", self.barrier))
        start = tuple(self.attack_start_s) if isinstance(self.attack_start_s, (tuple, list)) else self.attack_start_s
        if not isinstance(start, tuple) or len(start) != 2:
            raise ValueError(f"attack_start_s: expected (low, high) in s, got {self.attack_start_s!r}")
        low = check_real("attack_start_s[0]", start[0], low=0.0)
        high = check_real("attack_start_s[1]", start[1], low=low)
        if high >= self.max_duration_s:
            raise ValueError(
                f"attack_start_s: expected attacks to start before max_duration_s = {self.max_duration_s} s, "
                f"got up to {high} s"
            )
        set_("attack_start_s", (low, high))
        set_("require_connected", check_bool("require_connected", self.require_connected))
        set_("strengths", _tuple_of("strengths", self.strengths, lambda n, v: canonical_strength(v, n)))
        for token in self.strengths:
            if not any(applies(token, a) for a in self.attacks):
                raise ValueError(
                    f"strengths: the level {token!r} changes none of the attacks {', '.join(self.attacks)} "
                    "(mu<p> changes dos and hybrid, mag<low>-<high> deception, hybrid and coordinated)"
                )

    def user_spec(self, attack: str) -> str | None:
        """The spec of the user-defined attack whose key token is ``attack`` (None for a built-in kind)."""
        return dict(self.user_attacks).get(attack)

    @property
    def criterion(self) -> str:
        """Consensus criterion of this sweep's rows: ``"pairwise"`` or ``"centroid"``."""
        return "centroid" if self.barrier else "pairwise"

    @property
    def dynamics(self) -> str:
        """Motion model passed to the simulation: ``"si"`` or ``"unicycle"``."""
        return "unicycle" if self.barrier else "si"

    def max_steps(self, dt: float = TIME_STEP) -> int:
        """Longest run in control steps of ``dt`` s (the team's control period)."""
        dt = check_real("dt", dt, low=0.0, low_open=True)
        return int(math.ceil(self.max_duration_s / dt - 1e-9))

    @property
    def total_runs(self) -> int:
        """Number of runs of the whole grid."""
        return len(cells(self)) * self.runs


def _attacks_and_users(attacks: Any, user_attacks: Any) -> tuple[tuple[str, ...], tuple[tuple[str, str], ...]]:
    """``SweepConfig``'s attacks as key tokens and the ``(token, spec)`` pairs of the user-defined ones."""
    if isinstance(user_attacks, (str, bytes)) or not isinstance(user_attacks, Iterable):
        raise TypeError(f"user_attacks: expected a sequence of (token, spec) pairs, got {user_attacks!r}")
    known: dict[str, str] = {}
    for i, pair in enumerate(user_attacks):
        if not isinstance(pair, (tuple, list)) or len(pair) != 2:
            raise ValueError(f"user_attacks[{i}]: expected a (token, spec) pair, got {pair!r}")
        token, spec = pair
        if user_attack_token(spec, f"user_attacks[{i}]") != token:
            raise ValueError(f"user_attacks[{i}]: the token of {spec!r} is {user_attack_token(spec)!r}, got {token!r}")
        known[token] = spec

    def one(name: str, value: Any) -> str:
        if isinstance(value, str) and value in ATTACK_NAMES:
            return value
        if isinstance(value, str) and value in known:
            return value
        token = user_attack_token(value, name)
        if known.get(token, value) != value:
            raise ValueError(f"{name}: {value!r} and {known[token]!r} share the key token {token!r} (rename a class)")
        known[token] = value
        return token

    out = _tuple_of("attacks", attacks, one)
    return out, tuple((t, known[t]) for t in out if t in known)


@dataclasses.dataclass(frozen=True)
class Cell:
    """One setting of the grid: team size, compromised fraction, attack kind, defence, attack strength."""

    n: int
    fraction: float
    attack: str
    defence: str
    strength: str = DEFAULT_STRENGTH


def cells(config: SweepConfig) -> list[Cell]:
    """Return the cells of ``config`` in canonical order (sizes, fractions, attacks, strengths, defences).

    An attack is paired only with the strength levels that change it.
    """
    return [
        Cell(n, f, a, d, s)
        for n in config.sizes
        for f in config.fractions
        for a in config.attacks
        for s in config.strengths
        if applies(s, a)
        for d in config.defences
    ]


# --------------------------------------------------------------------------- keys and seeds


def _strength_part(strength: str) -> str:
    # The default level adds nothing, so keys (and seeds) of a grid without a strength axis stay as they were.
    return "" if strength == DEFAULT_STRENGTH else f"_{strength}"


def scenario_key(n: int, fraction: float, attack: str, run: int, strength: str = DEFAULT_STRENGTH) -> str:
    """Key of a run's scenario, shared by the defences: ``"n8_f0.25_dos_r17"``, ``"n8_f0.25_dos_mu0.8_r17"``."""
    return f"n{int(n)}_f{float(fraction)!r}_{attack}{_strength_part(strength)}_r{int(run)}"


def run_key(cell: Cell, run: int) -> str:
    """Key of one run, unique in a sweep: ``"n8_f0.25_dos_switching_r17"``, ``"n8_f0.25_dos_mu0.8_switching_r17"``."""
    return (
        f"n{cell.n}_f{float(cell.fraction)!r}_{cell.attack}{_strength_part(cell.strength)}_{cell.defence}"
        f"_r{int(run)}"
    )


# A strength token always holds a digit, so it never parses as the defence.
_KEY_RE = re.compile(r"^n(\d+)_f([^_]+)_([a-z][a-z0-9-]*)_(?:([^_]*\d[^_]*)_)?([a-z]+)_r(\d+)$")


def parse_key(key: str) -> tuple[Cell, int]:
    """Return ``(cell, run)`` of a run key made by :func:`run_key`.

    Raises
    ------
    ValueError
        If ``key`` is not a run key.
    """
    m = _KEY_RE.match(key) if isinstance(key, str) else None
    if m is None:
        raise ValueError(f"key: expected a run key like 'n8_f0.25_dos_switching_r17', got {key!r}")
    try:
        fraction = float(m.group(2))
    except ValueError:
        raise ValueError(f"key: the fraction {m.group(2)!r} of {key!r} is not a number") from None
    strength = DEFAULT_STRENGTH
    if m.group(4) is not None:
        strength = canonical_strength(m.group(4), "key")
        if strength != m.group(4):
            raise ValueError(f"key: the strength {m.group(4)!r} of {key!r} is not canonical (expected {strength!r})")
    return Cell(int(m.group(1)), fraction, m.group(3), m.group(5), strength), int(m.group(6))


def run_seed(
    root_seed: int, n: int, fraction: float, attack: str, run: int, strength: str = DEFAULT_STRENGTH
) -> int:
    """Return the 128-bit seed of one run: ``np.random.default_rng(seed)`` replays it.

    The seed is drawn by :class:`numpy.random.SeedSequence` from the root seed
    and a SHA-256 digest of the scenario key, so it depends on nothing but
    (root seed, N, fraction, attack, run index, and a non-default strength
    level); the defence is left out on purpose (common random numbers across
    defences).
    """
    root_seed = check_int("root_seed", root_seed, low=0)
    digest = hashlib.sha256(scenario_key(n, fraction, attack, run, strength).encode("utf-8")).digest()
    words = [int.from_bytes(digest[i : i + 4], "little") for i in range(0, 16, 4)]
    state = np.random.SeedSequence(entropy=[root_seed, *words]).generate_state(4, np.uint32)
    return sum(int(w) << (32 * i) for i, w in enumerate(state))


def run_generators(seed: int) -> dict[str, np.random.Generator]:
    """Return the generators of one run, all derived from its seed.

    Returns
    -------
    dict
        ``"init"``: initial positions; ``"schedule"``: attack targets, start
        times and types; ``"simulation"``: the generator handed to the
        simulation (its :class:`~resilient.method.streams.Streams` draw noise, DoS,
        bearings, ... from it). Named children never overlap, so adding a new
        one leaves the others' numbers unchanged.
    """
    ss = np.random.SeedSequence(int(seed))
    return {
        "init": child_generator(ss, "sweep.init"),
        "schedule": child_generator(ss, "sweep.schedule"),
        "simulation": np.random.default_rng(ss),
    }


# --------------------------------------------------------------------------- tasks


@dataclasses.dataclass(frozen=True)
class Task:
    """One batch of runs of one cell: the unit of work sent to a worker.

    Attributes
    ----------
    sweep : SweepConfig
    team : dataclass
        The base team configuration; the runner sets its ``defence`` to the cell's.
    cell : Cell
    runs : tuple of int
        Run indices of this batch.
    seeds : tuple of int
        Their seeds (:func:`run_seed`).
    """

    sweep: SweepConfig
    team: Any
    cell: Cell
    runs: tuple[int, ...]
    seeds: tuple[int, ...]


def default_batch_size(n: int, runs: int) -> int:
    """Runs per task for team size ``n``: large enough to amortise Python, small enough for memory.

    The batched step holds a few dozen ``(B, N, N)`` float arrays; about
    ``1.2e5 / N**2`` runs per batch keeps them in cache-sized blocks (beyond
    ~200 runs a batch amortises no more Python and costs cache: measured ~5 %
    faster at N >= 20 than 4e5 / N**2), capped at 1000 runs.
    """
    n = check_int("n", n, low=2)
    runs = check_int("runs", runs, low=1)
    return max(1, min(runs, 1000, 120_000 // (n * n)))


def plan_tasks(
    config: SweepConfig,
    team: Any,
    *,
    done: set[str] | frozenset[str] = frozenset(),
    batch_size: int | None = None,
) -> list[Task]:
    """Cut the unfinished runs of every cell into tasks, largest teams first.

    Parameters
    ----------
    config : SweepConfig
    team : dataclass
        Base team configuration.
    done : set of str
        Keys of runs already in ``runs.csv`` (skipped).
    batch_size : int, optional
        Runs per task; default :func:`default_batch_size` per N.

    Returns
    -------
    list of Task
        Ordered by decreasing N so the longest tasks start first (better load
        balance at the end of a sweep).
    """
    if batch_size is not None:
        batch_size = check_int("batch_size", batch_size, low=1)
    tasks = []
    for cell in sorted(cells(config), key=lambda c: -c.n):
        todo = [r for r in range(config.runs) if run_key(cell, r) not in done]
        size = batch_size or default_batch_size(cell.n, config.runs)
        for i in range(0, len(todo), size):
            chunk = tuple(todo[i : i + size])
            seeds = tuple(run_seed(config.seed, cell.n, cell.fraction, cell.attack, r, cell.strength) for r in chunk)
            tasks.append(Task(config, team, cell, chunk, seeds))
    return tasks
