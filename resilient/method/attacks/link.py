"""Attacks on the link's timing: delay (type 2) and replay (type 1), as the user writes them.

Part of the attack layer (:mod:`resilient.method.attacks` describes the model).

* :class:`Delay`: the controller-to-actuator link delivers the command sent
  ``d`` steps ago (the seed's "delay attack": the compromised robots repeat
  an old command); with ``measurements=True`` the measurement link delivers
  the sample sent ``d`` steps ago too. ``d`` is fixed or drawn per robot at
  onset, uniformly among the integers of ``steps = (low, high)``, from the
  run's ``"delay"`` stream. Packets carry sequence numbers, so a delayed
  sample is known to be old: it is *stale* (no filter update; the Bernoulli
  CUSUM counts it), which is how the team detects the delay (type 2). A
  delayed command is not marked: the filter predicts with the command the
  robot applied, and no detector compares it with the one sent, so an
  actuator-only delay raises no alarm (docs/method.md).
* :class:`Replay`: the samples recorded over ``record_s`` seconds before
  ``start_s`` are played back, in a loop, from ``start_s`` to ``end_s``
  (positions only; sequence numbers are rewritten, so nothing is stale).

This module runs on the testbed: standard library and numpy only.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

import numpy as np

from ..validation import check_bool, check_int, check_interval, check_real
from .entry import check_targets, check_window

__all__ = ["MAX_DELAY_STEPS", "MAX_RECORD_S", "Delay", "Replay"]

#: Longest delay (steps): the link keeps this many commands (and samples) per robot.
MAX_DELAY_STEPS = 300
#: Longest replay recording (s): the attacker keeps this many samples per robot.
MAX_RECORD_S = 10.0


def _steps(value: int | Sequence[int]) -> tuple[int, int]:
    if isinstance(value, (int, np.integer)) and not isinstance(value, (bool, np.bool_)):
        d = check_int("steps", value, low=1, high=MAX_DELAY_STEPS)
        return d, d
    return check_interval("steps", value, lambda n, v: check_int(n, v, low=1, high=MAX_DELAY_STEPS),
                          "a delay in steps or a range (low, high)")


@dataclasses.dataclass(frozen=True)
class Delay:
    """A delay attack (type 2): the link delivers what was sent ``d`` steps ago.

    Parameters
    ----------
    targets : sequence of int
        0-based robot indices.
    start_s : float
        Onset (s).
    end_s : float or None
        End (s, exclusive); ``None`` lasts to the end of the run.
    steps : int or (int, int)
        The delay ``d`` in control steps (1 to :data:`MAX_DELAY_STEPS`), or a range ``(low, high)``
        from which each robot draws its own at onset (stream ``"delay"``).
    measurements : bool
        Delay the measurement link too (its samples are then stale: known to be old).
    """

    targets: tuple[int, ...]
    start_s: float
    end_s: float | None = None
    steps: int | tuple[int, int] = (5, 20)
    measurements: bool = False

    def __post_init__(self) -> None:
        object.__setattr__(self, "targets", check_targets(self.targets))
        start, end = check_window(self.start_s, self.end_s)
        object.__setattr__(self, "start_s", start)
        object.__setattr__(self, "end_s", end)
        object.__setattr__(self, "steps", _steps(self.steps))
        object.__setattr__(self, "measurements", check_bool("measurements", self.measurements))

    @property
    def steps_range(self) -> tuple[int, int]:
        """``(low, high)`` of the delay (steps; equal for a fixed delay)."""
        return _steps(self.steps)


@dataclasses.dataclass(frozen=True)
class Replay:
    """A replay attack (type 1): the samples of ``[start_s - record_s, start_s)`` played back from ``start_s``.

    Parameters
    ----------
    targets : sequence of int
        0-based robot indices (each robot's own recording is played back to it).
    start_s : float
        Start of the playback (s): the window counted as the attack.
    end_s : float or None
        End of the playback (s, exclusive); ``None`` lasts to the end of the run. A playback longer
        than the recording loops it.
    record_s : float
        Length of the recording (s), in (0, :data:`MAX_RECORD_S`], ending at ``start_s``.
    """

    targets: tuple[int, ...]
    start_s: float
    end_s: float | None = None
    record_s: float = 2.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "targets", check_targets(self.targets))
        start, end = check_window(self.start_s, self.end_s)
        object.__setattr__(self, "start_s", start)
        object.__setattr__(self, "end_s", end)
        rec = check_real("record_s", self.record_s, low=0.0, high=MAX_RECORD_S, low_open=True)
        if rec > start + 1e-9:
            raise ValueError(
                f"record_s: expected a recording that fits before start_s = {start} s (at most {start} s), got {rec}"
            )
        object.__setattr__(self, "record_s", rec)

    @property
    def record_start_s(self) -> float:
        """Start of the recording (s)."""
        return max(0.0, self.start_s - self.record_s)
