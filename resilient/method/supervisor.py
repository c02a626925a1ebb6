"""The per-robot switching supervisor: which protocol each robot runs.

Each robot keeps, per flag type (deception, DoS), the age in steps of the
freshest flag of that type it knows of: its own flag (age 0 while raised) or
one heard from a neighbour (the neighbour's age of the previous step plus one).
Messages carry these ages, so a flag travels exactly one hop per step over the
graph of received messages, and a flag that is no longer renewed ages
everywhere and expires after ``dwell_s``; the team then returns to P0.

Mode rule (SPEC "Supervisor"), per robot:

1. a live deception flag is known (own or heard)  -> ``P1`` (bearing protocol);
2. else its own DoS flag is live                   -> ``P2_FOLLOWER``;
3. else a live DoS flag is known                   -> ``P2_LEADER``;
4. else                                            -> ``P0``.

"Live" means age <= dwell steps. The ages are "distance-vector" style: the
minimum over neighbours plus one, so stale knowledge cannot circulate in a
cycle of the graph (every hop adds a step).

This module runs on the testbed: standard library and numpy only.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from .constants import FLAG_DECEPTION, FLAG_DOS, TIME_STEP
from .validation import check_real

__all__ = [
    "P0",
    "P1",
    "P2_LEADER",
    "P2_FOLLOWER",
    "WMSR",
    "MODE_NAMES",
    "SupervisorConfig",
    "SupervisorState",
    "init_supervisor_state",
    "supervise",
    "supervise_kernel",
    "own_flags_live",
]

P0, P1, P2_LEADER, P2_FOLLOWER = 0, 1, 2, 3
#: Mode logged for the W-MSR baseline (never chosen by the supervisor).
WMSR = 4
#: Mode codes to names, as written in logs.
MODE_NAMES = {P0: "P0", P1: "P1", P2_LEADER: "P2-leader", P2_FOLLOWER: "P2-follower", WMSR: "W-MSR"}

# Ages saturate here (int32 steps), far beyond any dwell, so they never overflow.
_AGE_CAP = np.int32(1 << 30)
_FLAG_TYPES = np.array([FLAG_DECEPTION, FLAG_DOS], dtype=np.int8)  # the two flag types, in table order
_INT16_MAX = int(np.iinfo(np.int16).max)  # once: np.iinfo costs a few us a call, every step of an alarm


@dataclass(frozen=True)
class SupervisorConfig:
    """Parameters of the supervisor.

    Parameters
    ----------
    dwell_s : float
        A flag stays live this long (s) after its last renewal, at its source
        and everywhere it travelled. Default 2.0 s: longer than a DoS flag's
        gaps between Bernoulli-CUSUM alarms at the default rates, short enough
        that the team is back to P0 within seconds of an attack's end.
    dt : float
        Control step (s).
    """

    dwell_s: float = 2.0
    dt: float = TIME_STEP

    def __post_init__(self) -> None:
        object.__setattr__(self, "dwell_s", check_real("dwell_s", self.dwell_s, low=0.0))
        object.__setattr__(self, "dt", check_real("dt", self.dt, low=0.0, low_open=True))

    @property
    def dwell_steps(self) -> int:
        """Dwell in whole steps (rounded)."""
        return int(round(self.dwell_s / self.dt))


class SupervisorState(NamedTuple):
    """Supervisor state of every robot.

    Attributes
    ----------
    own_age : numpy.ndarray of int32, shape (..., N, 2)
        Steps since the robot's own deception / DoS flag was last up.
    known_age : numpy.ndarray of int32, shape (..., N, 2)
        Age of the freshest deception / DoS flag the robot knows of.
    """

    own_age: np.ndarray
    known_age: np.ndarray


def init_supervisor_state(batch_shape: tuple[int, ...], n_robots: int) -> SupervisorState:
    """No flag known anywhere.

    Parameters
    ----------
    batch_shape : tuple of int
        ``()`` for one run, ``(B,)`` for a batch.
    n_robots : int
        N.
    """
    shape = tuple(int(b) for b in batch_shape) + (int(n_robots), 2)
    full = np.full(shape, _AGE_CAP, dtype=np.int32)
    return SupervisorState(full, full.copy())


def supervise(
    config: SupervisorConfig, state: SupervisorState, flags: np.ndarray, adjacency: np.ndarray
) -> tuple[SupervisorState, np.ndarray]:
    """Advance the flag knowledge one step and choose each robot's mode.

    Parameters
    ----------
    config : SupervisorConfig
    state : SupervisorState
        From :func:`init_supervisor_state` or the previous call.
    flags : numpy.ndarray of int, shape (..., N)
        Each robot's own flag this step (0 none, 1 deception, 2 DoS) from
        :func:`resilient.method.detection.detectors.detect`.
    adjacency : numpy.ndarray of bool, shape (..., N, N)
        Messages received this step (``[i, j]``: *i* heard *j*).

    Returns
    -------
    state : SupervisorState
    modes : numpy.ndarray of int8, shape (..., N)
        ``P0``, ``P1``, ``P2_LEADER`` or ``P2_FOLLOWER``.
    """
    if not isinstance(config, SupervisorConfig):
        raise TypeError(f"config: expected SupervisorConfig, got {type(config).__name__}")
    if not isinstance(state, SupervisorState):
        raise TypeError(f"state: expected SupervisorState, got {type(state).__name__}")
    flags = np.asarray(flags)
    if flags.dtype.kind not in "iu":
        raise TypeError(f"flags: expected an integer array (..., N), got dtype {flags.dtype}")
    if flags.shape != state.own_age.shape[:-1]:
        raise ValueError(f"flags: expected shape {state.own_age.shape[:-1]}, got {flags.shape}")
    adjacency = np.asarray(adjacency)
    if adjacency.dtype != np.bool_ or adjacency.shape != flags.shape + (flags.shape[-1],):
        raise ValueError(
            f"adjacency: expected a bool array of shape {flags.shape + (flags.shape[-1],)}, got "
            f"{adjacency.dtype} {adjacency.shape}"
        )
    return supervise_kernel(config.dwell_steps, state, flags, adjacency)


def supervise_kernel(dwell: int, state: SupervisorState, flags: np.ndarray, adjacency: np.ndarray):
    """Unchecked :func:`supervise` with the dwell in steps (the production path's form): ``(state, modes)``."""
    raised = flags[..., None] == _FLAG_TYPES  # (..., N, 2): own deception / DoS flag raised now
    own = np.where(raised, 0, np.minimum(state.own_age + 1, _AGE_CAP)).astype(np.int32, copy=False)
    prev = state.known_age
    aged = np.minimum(prev + 1, _AGE_CAP)
    if not raised.any() and not (prev <= dwell).any():
        # Nothing live anywhere (the common case before any attack): knowledge only ages.
        known = np.minimum(own, aged)
    else:
        # Freshest age among the neighbours' previous tables (one hop per step); the
        # reduction runs over the contiguous last axis, one flag type at a time.
        # Every age above the dwell means "not live" and stays so until a renewal (age 0),
        # so clipping at dwell + 1 changes no mode; it lets the pairwise reduction run on
        # int16 when the dwell allows it. A neighbour not heard gets a penalty of dwell + 1
        # added instead of a masked select (a plain add, several times faster).
        cap = dwell + 1
        small = np.int16 if 2 * cap < _INT16_MAX else np.int64
        penalty = (~adjacency).astype(small) * small(cap)  # [i, j]: cap if i did not hear j
        vals = np.minimum(prev, cap).astype(small)  # (..., N, 2)
        if adjacency.ndim == 2:
            # One run: both flag types in one (N, N, 2) pass (half the calls; on a batch this
            # strided reduction is ten times slower than the two contiguous ones below).
            heard = (penalty[..., None] + vals[None, :, :]).min(axis=-2)
        else:
            heard = np.stack([(penalty + vals[..., None, :, t]).min(axis=-1) for t in (0, 1)], axis=-1)
        heard = np.minimum(heard, cap).astype(np.int32)
        known = np.minimum(np.minimum(own, aged), heard + 1)
    live_known = known <= dwell
    own_dos = own[..., 1] <= dwell
    modes = np.where(
        live_known[..., 0],
        P1,
        np.where(own_dos, P2_FOLLOWER, np.where(live_known[..., 1], P2_LEADER, P0)),
    ).astype(np.int8)
    return SupervisorState(own, known), modes


def own_flags_live(config: SupervisorConfig, state: SupervisorState) -> np.ndarray:
    """Which robots broadcast a live flag of their own, per type.

    Parameters
    ----------
    config : SupervisorConfig
    state : SupervisorState

    Returns
    -------
    numpy.ndarray of bool, shape (..., N, 2)
        ``[..., i, 0]`` own deception flag live, ``[..., i, 1]`` own DoS flag live.
    """
    return state.own_age <= config.dwell_steps
