"""Small helpers shared by the examples: run length and wheel-speed limiting.

``RESILIENT_DURATION_S`` (seconds of simulated time, optional) shortens an
example without editing it; tests and ``resilient run`` use it. Unset, each
example runs for its own default.
"""

from __future__ import annotations

import os

import numpy as np

__all__ = ["DURATION_ENV", "TIME_STEP_S", "duration_s", "iterations", "limit_wheel_speeds"]

DURATION_ENV = "RESILIENT_DURATION_S"
#: Simulated time of one ``step()`` (s), as on the testbed.
TIME_STEP_S = 0.033


def duration_s(default: float) -> float:
    """Run length (s): ``RESILIENT_DURATION_S`` when set, else ``default``.

    Parameters
    ----------
    default : float
        The example's own length (s).

    Returns
    -------
    float
        A positive number of seconds.

    Raises
    ------
    ValueError
        When the variable is set to something other than a positive number.
    """
    raw = os.environ.get(DURATION_ENV, "").strip()
    if not raw:
        return float(default)
    try:
        value = float(raw)
    except ValueError:
        raise ValueError(f"{DURATION_ENV}: expected a number of seconds, got {raw!r}") from None
    if not np.isfinite(value) or value <= 0:
        raise ValueError(f"{DURATION_ENV}: expected a positive number of seconds, got {raw!r}")
    return value


def iterations(default_s: float) -> int:
    """Number of steps of :func:`duration_s` (at least 1)."""
    return max(1, int(round(duration_s(default_s) / TIME_STEP_S)))


def limit_wheel_speeds(dxu: np.ndarray, wheel_radius: float, base_length: float, max_wheel_speed: float) -> np.ndarray:
    """Scale each robot's unicycle command so that neither wheel exceeds ``max_wheel_speed``.

    ``v`` and ``w`` of a robot are scaled by the same factor, so the robot keeps
    its turning radius, and a command that a barrier certificate made safe stays
    safe (the certificate's constraints hold at zero velocity, hence on the
    segment between zero and the certified command).

    Parameters
    ----------
    dxu : numpy.ndarray, shape (2, N)
        Linear (m/s) and angular (rad/s) velocities.
    wheel_radius, base_length : float
        Wheel radius and wheel base (m).
    max_wheel_speed : float
        Wheel speed limit (rad/s).

    Returns
    -------
    numpy.ndarray, shape (2, N)
        A new array; columns within the limit are unchanged.
    """
    dxu = np.asarray(dxu, dtype=float)
    left = (2.0 * dxu[0] - base_length * dxu[1]) / (2.0 * wheel_radius)
    right = (2.0 * dxu[0] + base_length * dxu[1]) / (2.0 * wheel_radius)
    peak = np.maximum(np.abs(left), np.abs(right))
    # A hair under the limit: the testbed's check is a strict '>' on the same floating-point formula.
    scale = np.minimum(1.0, 0.999 * max_wheel_speed / np.maximum(peak, 1e-12))
    return dxu * scale
