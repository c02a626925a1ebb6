"""Exception and warning classes of :mod:`rps`.

The official simulator checks its arguments with ``assert``, so testbed
scripts may catch :class:`AssertionError`. Ours are raised explicitly (they
survive ``python -O``) and subclass :class:`AssertionError` for that reason.
"""

from __future__ import annotations

__all__ = [
    "RobotariumError",
    "ArgumentError",
    "RobotCountError",
    "SensorsDisabledError",
    "CallOrderError",
    "NonFiniteVelocityError",
    "BarrierCertificateWarning",
    "LegacyNameWarning",
]


class RobotariumError(AssertionError):
    """Base class of every error raised by :mod:`rps` (an :class:`AssertionError`, like the official checks)."""


class ArgumentError(RobotariumError, TypeError):
    """A bad argument: the message names the argument, what was expected and what came.

    Also a :class:`TypeError`, so code written against plain Python signatures
    still catches it.
    """


class RobotCountError(ArgumentError, ValueError):
    """A robot count the Robotarium cannot take (also a :class:`ValueError`, as the official's failure there)."""


class SensorsDisabledError(RobotariumError, AttributeError):
    """A distance-sensor reading asked of a Robotarium built without them (an :class:`AttributeError` there)."""


class CallOrderError(RobotariumError):
    """``get_poses`` and ``step`` were not called alternately."""


class NonFiniteVelocityError(RobotariumError, ValueError):
    """A NaN or infinite velocity was commanded; the message names the robot and the step."""


class BarrierCertificateWarning(RuntimeWarning):
    """A barrier-certificate QP failed or was infeasible; zero velocity was commanded instead."""


class LegacyNameWarning(FutureWarning):
    """A V1 (legacy) name was used; the message names the V2 replacement.

    A :class:`FutureWarning` so that it is shown by default to script authors:
    V1 names no longer run on the testbed.
    """
