"""Scenarios: random initial positions, random attack schedules, the paper's five experiments.

Robots are 0-based here; the paper's 1-based ids appear in comments only.

This module runs on the testbed: standard library and numpy only.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from .attacks.custom import LinkAttack, UserDefined, check_link_attack
from .attacks.link import Delay, Replay
from .attacks.schedule import AttackSchedule, Coordinated, Deception, DoS, Entry
from .attacks.stealthy import Stealthy
from .detection.config import DetectionConfig
from .model import LTIModel
from .network import disk_adjacency, is_connected
from .validation import as_float_array, check_bool, check_choice, check_generator, check_int, check_real

__all__ = [
    "ARENA_BOUNDS",
    "ATTACK_KINDS",
    "RANDOM_DELAY_STEPS",
    "RANDOM_RECORD_S",
    "EXPERIMENTS",
    "random_initial_positions",
    "random_schedule",
    "experiment_schedule",
    "experiment_defence",
    "experiment_initial_positions",
]

#: Robotarium arena [x_min, x_max, y_min, y_max] (m).
ARENA_BOUNDS = (-1.6, 1.6, -1.0, 1.0)
#: Attack kinds of :func:`random_schedule` (the paper's three, then the others: delay counts as DoS,
#: replay, stealthy and coordinated as deception).
ATTACK_KINDS = ("deception", "dos", "hybrid", "delay", "replay", "stealthy", "coordinated")
#: Delay range of a random ``"delay"`` attack (steps: 0.1-1 s at dt = 0.033 s); both links are delayed.
RANDOM_DELAY_STEPS = (3, 30)
#: Recording length of a random ``"replay"`` attack (s; shorter when the onset comes earlier).
RANDOM_RECORD_S = 2.0
#: The paper's experiments (SPEC "Experiments"), in order.
EXPERIMENTS = ("no_attack", "undefended", "deception", "dos", "hybrid")

# Initial positions stay this far inside the arena (m): room for a robot body
# and the certificate's boundary margin.
_MARGIN_M = 0.2


def random_initial_positions(
    n: int,
    rng: np.random.Generator,
    bounds: Sequence[float] = ARENA_BOUNDS,
    radius: float = 0.8,
    min_separation: float = 0.2,
    *,
    margin: float = _MARGIN_M,
    connected: bool = True,
    max_tries: int = 10_000,
) -> np.ndarray:
    """Random positions with every robot in range of another (and, by default, a connected graph).

    Positions are drawn uniformly inside ``bounds`` shrunk by ``margin``, one
    robot at a time with rejection of any draw closer than ``min_separation``
    to a placed robot; a whole configuration is redrawn until every robot has
    a neighbour within ``radius`` (the paper's condition) and, with
    ``connected=True``, the disk graph is connected. The result is uniform
    over the configurations that satisfy the conditions.

    Parameters
    ----------
    n : int
        Number of robots (>= 2).
    rng : numpy.random.Generator
        Source of randomness (stream ``"init"`` of a run).
    bounds : (x_min, x_max, y_min, y_max)
        Arena (m).
    radius : float
        Sensing range (m).
    min_separation : float
        Smallest distance between two robots (m); 0.2 m clears the
        certificate's 0.18 m spacing of the single-integrator points.
    margin : float
        Distance kept from the arena walls (m).
    connected : bool
        Require a connected disk graph, not only a neighbour for each robot
        (a disconnected start cannot reach consensus under any protocol with
        a 0.8 m range, so it would measure the start, not the defence).
    max_tries : int
        Configurations tried before giving up.

    Returns
    -------
    numpy.ndarray, shape (n, 2)
        Positions (m).

    Raises
    ------
    ValueError
        If no configuration was found in ``max_tries`` (arguments named).
    """
    n = check_int("n", n, low=2)
    rng = check_generator("rng", rng)
    b = as_float_array("bounds", bounds, shape=(4,))
    radius = check_real("radius", radius, low=0.0, low_open=True)
    min_separation = check_real("min_separation", min_separation, low=0.0)
    margin = check_real("margin", margin, low=0.0)
    connected = check_bool("connected", connected)
    max_tries = check_int("max_tries", max_tries, low=1)
    lo = np.array([b[0] + margin, b[2] + margin])
    hi = np.array([b[1] - margin, b[3] - margin])
    if np.any(hi <= lo):
        raise ValueError(f"bounds: the area inside the margin {margin} m is empty for bounds {tuple(b)}")
    if min_separation >= radius:
        raise ValueError(f"min_separation: expected less than radius = {radius} m, got {min_separation}")
    for _ in range(max_tries):
        x = _separated_draw(n, lo, hi, min_separation, rng)
        if x is None:
            continue
        adj = disk_adjacency(x, radius)
        if not adj.any(axis=1).all():
            continue
        if connected and not bool(is_connected(adj)):
            continue
        return x
    raise ValueError(
        f"max_tries: no configuration of n = {n} robots with min_separation = {min_separation} m and every robot "
        f"within radius = {radius} m of another{' (connected)' if connected else ''} found in {max_tries} tries"
    )


def _separated_draw(
    n: int, lo: np.ndarray, hi: np.ndarray, min_separation: float, rng: np.random.Generator
) -> np.ndarray | None:
    """``n`` uniform positions in the box ``[lo, hi]``, each at least ``min_separation`` from those before it.

    A draw too close to a placed robot is rejected; after ``200 n`` draws the configuration is given up (None).
    """
    sep2 = min_separation * min_separation
    x = np.empty((n, 2))
    placed = 0
    attempts = 0
    while placed < n and attempts < 200 * n:
        attempts += 1
        p = lo + (hi - lo) * rng.random(2)
        if placed and np.min(np.sum((x[:placed] - p) ** 2, axis=1)) < sep2:
            continue
        x[placed] = p
        placed += 1
    return x if placed == n else None


# Long for its docstring (each kind's random form is stated here, where a sweep's reader looks); the body is short.
def random_schedule(
    n: int,
    fraction: float,
    attack: str | LinkAttack,
    rng: np.random.Generator,
    start_range_s: tuple[float, float] = (2.0, 6.0),
    *,
    magnitude: tuple[float, float] | None = None,
    mu: float | None = None,
    hybrid_gap_s: tuple[float, float] | None = None,
    detection: DetectionConfig | None = None,
    model: LTIModel | None = None,
    delay_steps: int | tuple[int, int] | None = None,
) -> AttackSchedule:
    """A random attack on ``round(fraction * n)`` robots (at least one when ``fraction > 0``).

    Each compromised robot draws its own onset uniformly in ``start_range_s``
    (the paper's "random attack times"); attacks last to the end of the run.
    The draws from ``rng`` are the same for every kind (targets, onsets, the
    hybrid's types, then the hybrid's gaps), so adding a kind changed none.

    Parameters
    ----------
    n : int
        Team size.
    fraction : float
        Compromised fraction in [0, 1].
    attack : str or LinkAttack
        A kind of :data:`ATTACK_KINDS`: ``"hybrid"``, each compromised robot draws deception or DoS
        with equal probability (the paper's "any type of attacks could occur"); ``"delay"``, both
        links delayed by :data:`RANDOM_DELAY_STEPS` (each robot draws its own ``d``); ``"replay"``,
        the last :data:`RANDOM_RECORD_S` before the onset played back; ``"stealthy"``, the
        stealthy ramp against ``detection``; ``"coordinated"``, one common bias for all the liars
        from the earliest of their onsets. Or a user-defined attack (a
        :class:`~resilient.method.attacks.custom.LinkAttack` instance) on each compromised robot.
    rng : numpy.random.Generator
    start_range_s : (float, float)
        Onset range (s).
    magnitude : (float, float), optional
        Deception bias bounds (m) of ``"deception"``, ``"hybrid"`` and ``"coordinated"``; default that of
        :class:`resilient.method.attacks.schedule.Deception`.
    mu : float, optional
        DoS stale probability; default that of :class:`resilient.method.attacks.schedule.DoS`.
    hybrid_gap_s : (float, float), optional
        If given, a ``"hybrid"`` robot gets *both* attacks: deception from
        its onset to onset + gap, DoS from then on (gap drawn uniformly in
        this range), as in the paper's hybrid experiment.
    detection : DetectionConfig, optional
        The detectors a ``"stealthy"`` attacker knows (the team's); default ``DetectionConfig()``.
    model : LTIModel, optional
        The robots' filter model, for ``"stealthy"``; default ``LTIModel.robotarium()``.
    delay_steps : int or (int, int), optional
        The ``"delay"`` attack's ``d`` (control steps, fixed or a range each robot draws from);
        default :data:`RANDOM_DELAY_STEPS`.

    Returns
    -------
    AttackSchedule
    """
    n = check_int("n", n, low=1)
    fraction = check_real("fraction", fraction, low=0.0, high=1.0)
    user = check_link_attack("attack", attack) if isinstance(attack, LinkAttack) else None
    if user is None:
        attack = check_choice("attack", attack, ATTACK_KINDS)
    rng = check_generator("rng", rng)
    sr = as_float_array("start_range_s", start_range_s, shape=(2,))
    if sr[0] < 0.0 or sr[1] < sr[0]:
        raise ValueError(f"start_range_s: expected 0 <= low <= high, got {tuple(sr)}")
    count = int(np.floor(fraction * n + 0.5))
    if fraction > 0.0:
        count = max(count, 1)
    targets = np.sort(rng.choice(n, size=count, replace=False)) if count else np.zeros(0, int)
    onsets = sr[0] + (sr[1] - sr[0]) * rng.random(count)
    kinds = rng.random(count) < 0.5  # True: deception (used by "hybrid" only)
    gaps = None
    if hybrid_gap_s is not None:
        g = as_float_array("hybrid_gap_s", hybrid_gap_s, shape=(2,))
        if g[0] <= 0.0 or g[1] < g[0]:
            raise ValueError(f"hybrid_gap_s: expected 0 < low <= high, got {tuple(g)}")
        gaps = g[0] + (g[1] - g[0]) * rng.random(count)
    dec_kw: dict[str, Any] = {} if magnitude is None else {"magnitude": tuple(magnitude)}
    dos_kw: dict[str, Any] = {} if mu is None else {"mu": mu}
    pairs = list(zip(targets.tolist(), onsets.tolist(), strict=False))
    if user is not None:
        return AttackSchedule(tuple(UserDefined(user, (t,), s) for t, s in pairs))
    if attack in ("delay", "replay", "stealthy", "coordinated"):
        d = RANDOM_DELAY_STEPS if delay_steps is None else delay_steps
        return AttackSchedule(_other_kind(str(attack), pairs, dec_kw, detection, model, d))
    attacks: list[Deception | DoS] = []
    for i, (t, s) in enumerate(pairs):
        if attack == "deception" or (attack == "hybrid" and gaps is None and kinds[i]):
            attacks.append(Deception(targets=(t,), start_s=s, **dec_kw))
        elif attack == "dos" or gaps is None:
            attacks.append(DoS(targets=(t,), start_s=s, **dos_kw))
        else:
            attacks.append(Deception(targets=(t,), start_s=s, end_s=s + float(gaps[i]), **dec_kw))
            attacks.append(DoS(targets=(t,), start_s=s + float(gaps[i]), **dos_kw))
    return AttackSchedule(attacks=tuple(attacks))


def _other_kind(
    attack: str,
    pairs: list[tuple[int, float]],
    dec_kw: dict[str, Any],
    detection: DetectionConfig | None,
    model: LTIModel | None,
    delay_steps: int | tuple[int, int],
) -> tuple[Entry, ...]:
    """The entries of a random ``"delay"``, ``"replay"``, ``"stealthy"`` or ``"coordinated"`` attack."""
    if attack == "coordinated":
        if not pairs:
            return ()
        return (Coordinated(tuple(t for t, _ in pairs), min(s for _, s in pairs), **dec_kw),)
    if attack == "delay":
        return tuple(Delay((t,), s, steps=delay_steps, measurements=True) for t, s in pairs)
    if attack == "replay":
        if any(s <= 0.0 for _, s in pairs):
            raise ValueError("start_range_s: a replay records before it plays back, so it needs onsets after 0 s")
        return tuple(Replay((t,), s, record_s=min(RANDOM_RECORD_S, s)) for t, s in pairs)
    kw: dict[str, Any] = {}
    if detection is not None:
        kw["detection"] = detection
    if model is not None:
        kw["model"] = model
    return tuple(Stealthy((t,), s, **kw) for t, s in pairs)


# The paper's experiments (SPEC table). Paper ids are 1-based: undefended 2,4,5,8;
# deception 1,2,4,8; DoS 1,2,4,5; hybrid 1,3,6,7.
_TARGETS = {
    "no_attack": (),
    "undefended": (1, 3, 4, 7),
    "deception": (0, 1, 3, 7),
    "dos": (0, 1, 3, 4),
    "hybrid": (0, 2, 5, 6),
}
_ONSET_S = 3.0
# Hybrid: deception from 3 s, ended after 5 s; DoS "a few seconds later" (3 s after
# the deception ends, longer than the supervisor's 2 s dwell, so the team is
# back in P0 in between, as the paper's Fig. 5 shows recovery between the periods).
_HYBRID_DECEPTION_END_S = 8.0
_HYBRID_DOS_START_S = 11.0


def experiment_schedule(
    name: str, *, magnitude: tuple[float, float] | None = None, mu: float | None = None
) -> AttackSchedule:
    """The attack schedule of one of the paper's experiments (8 robots, 0-based targets).

    Parameters
    ----------
    name : {"no_attack", "undefended", "deception", "dos", "hybrid"}
    magnitude : (float, float), optional
        Deception bias bounds (m); default that of :class:`resilient.method.attacks.schedule.Deception`.
    mu : float, optional
        DoS stale probability; default that of :class:`resilient.method.attacks.schedule.DoS`.

    Returns
    -------
    AttackSchedule
    """
    name = check_choice("name", name, EXPERIMENTS)
    t = _TARGETS[name]
    dec_kw: dict[str, Any] = {} if magnitude is None else {"magnitude": tuple(magnitude)}
    dos_kw: dict[str, Any] = {} if mu is None else {"mu": mu}
    if name == "no_attack":
        return AttackSchedule(())
    if name in ("undefended", "deception"):
        return AttackSchedule((Deception(targets=t, start_s=_ONSET_S, **dec_kw),))
    if name == "dos":
        return AttackSchedule((DoS(targets=t, start_s=_ONSET_S, **dos_kw),))
    return AttackSchedule(
        (
            Deception(targets=t, start_s=_ONSET_S, end_s=_HYBRID_DECEPTION_END_S, **dec_kw),
            DoS(targets=t, start_s=_HYBRID_DOS_START_S, **dos_kw),
        )
    )


def experiment_defence(name: str) -> str:
    """The defence an experiment runs: ``"none"`` for ``"undefended"``, else ``"switching"``."""
    name = check_choice("name", name, EXPERIMENTS)
    return "none" if name == "undefended" else "switching"


def experiment_initial_positions(seed: int = 2021, n: int = 8) -> np.ndarray:
    """Fixed, seeded initial positions for the experiment scripts.

    Parameters
    ----------
    seed : int
        Seed of ``numpy.random.default_rng``.
    n : int
        Number of robots.

    Returns
    -------
    numpy.ndarray, shape (n, 2)
        Connected, every robot within 0.8 m of another, 0.3 m apart (room
        for the barrier certificate), inside the arena with a 0.3 m margin.
    """
    seed = check_int("seed", seed, low=0)
    return random_initial_positions(
        n, np.random.default_rng(seed), min_separation=0.3, margin=0.3, connected=True
    )
