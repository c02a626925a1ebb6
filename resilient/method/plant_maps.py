"""How the team's single-integrator points meet the robots: the maps and the certificate of a plant.

The team's model is about single-integrator (SI) points; a Robotarium has
unicycles. :class:`PlantMaps` holds the four maps between the two (in the
Robotarium's ``2 x N`` / ``3 x N`` layout): :func:`robotarium_maps` gives the
ones every experiment uses on a Robotarium (the rps transformations with the
point 5 cm ahead of each robot, the unicycle barrier certificate with
boundary, then :func:`limit_wheel_speeds`), :func:`identity_maps` the ones of
the paper's single-integrator plant (``resilient.simulation.plant``).

This module runs on the testbed: standard library and numpy; rps (the
testbed's own) only inside :func:`robotarium_maps`.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from typing import Any

import numpy as np

__all__ = ["PROJECTION_DISTANCE_M", "PlantMaps", "identity_maps", "robotarium_maps", "limit_wheel_speeds"]

#: The model's state is the point this far ahead of each robot (m).
PROJECTION_DISTANCE_M = 0.05

#: ``(dxi or dxu 2 x N, poses 3 x N) -> 2 x N``
VelocityMap = Callable[[np.ndarray, np.ndarray], np.ndarray]


@dataclasses.dataclass(frozen=True)
class PlantMaps:
    """How the team's single-integrator points meet the robots (all arrays in the Robotarium's layout).

    Attributes
    ----------
    si_to_uni_dyn : callable
        ``(dxi 2 x N m/s, poses 3 x N) -> dxu 2 x N``: the team's SI velocities to the robots' commands.
    uni_to_si_states : callable
        ``poses 3 x N -> points 2 x N`` (m): the point the team's model is about.
    uni_to_si_dyn : callable
        ``(dxu 2 x N, poses 3 x N) -> dxi 2 x N``: the command the robots executed as the SI velocity
        of that point (what the filters predict with).
    safety : callable
        ``(dxu 2 x N, true poses 3 x N) -> dxu 2 x N``: the certificate every executed command goes
        through (after the actuator attack).
    """

    si_to_uni_dyn: VelocityMap
    uni_to_si_states: Callable[[np.ndarray], np.ndarray]
    uni_to_si_dyn: VelocityMap
    safety: VelocityMap


def _same_velocity(v: np.ndarray, poses: np.ndarray) -> np.ndarray:
    return np.asarray(v, dtype=float)


def _position_rows(poses: np.ndarray) -> np.ndarray:
    return np.asarray(poses, dtype=float)[:2]


def identity_maps() -> PlantMaps:
    """The maps of a plant whose robots are the single-integrator points: commands are SI velocities, no certificate."""
    return PlantMaps(_same_velocity, _position_rows, _same_velocity, _same_velocity)


def limit_wheel_speeds(dxu: np.ndarray, r: Any) -> np.ndarray:
    """Scale each robot's ``[v; omega]`` so both wheels stay within ``MAX_WHEEL_VELOCITY``.

    The robot would clip the wheels itself (and the validator would count an
    actuator warning); scaling the pair keeps the path's curvature, only the
    speed along it drops.

    Parameters
    ----------
    dxu : numpy.ndarray, shape (2, N)
        Unicycle commands ``[v (m/s); omega (rad/s)]``.
    r : Robotarium-like
        Gives ``WHEEL_RADIUS``, ``BASE_LENGTH`` (m) and ``MAX_WHEEL_VELOCITY`` (rad/s).

    Returns
    -------
    numpy.ndarray, shape (2, N)
        A new array.
    """
    radius, base = float(r.WHEEL_RADIUS), float(r.BASE_LENGTH)
    wheel_max = float(r.MAX_WHEEL_VELOCITY)
    right = (2.0 * dxu[0] + base * dxu[1]) / (2.0 * radius)
    left = (2.0 * dxu[0] - base * dxu[1]) / (2.0 * radius)
    peak = np.maximum(np.abs(right), np.abs(left))
    # A small margin below the limit: the validator compares with '>' after a float round trip.
    scale = np.minimum(1.0, 0.99 * wheel_max / np.maximum(peak, 1e-12))
    return dxu * scale


def robotarium_maps(r: Any, projection_distance: float = PROJECTION_DISTANCE_M) -> PlantMaps:
    """The maps of the experiments on a Robotarium ``r``: rps transformations, certificate with boundary, wheel limits.

    The certificate is the unicycle barrier certificate with boundary (its
    defaults) on the true poses, then :func:`limit_wheel_speeds`: the attack
    layer applies both to every command after the actuator attack, so a
    replaced (stale) command goes through them too.

    Parameters
    ----------
    r : Robotarium-like
        Gives the wheel constants of :func:`limit_wheel_speeds`.
    projection_distance : float
        Distance of the SI point ahead of each robot (m), > 0.
    """
    # rps is the testbed's own (or ours in a dry run): imported here only, so the rest of the method
    # runs on plants without it.
    from rps.utilities.barrier_certificates import create_uni_barrier_certificate_with_boundary
    from rps.utilities.transformations import create_si_to_uni_mapping, create_uni_to_si_mapping

    if not (isinstance(projection_distance, (int, float)) and projection_distance > 0):
        raise ValueError(f"projection_distance: expected a distance > 0 (m), got {projection_distance!r}")
    si_to_uni_dyn, uni_to_si_states = create_si_to_uni_mapping(projection_distance=projection_distance)
    uni_to_si_dyn, _ = create_uni_to_si_mapping(projection_distance=projection_distance)
    barrier = create_uni_barrier_certificate_with_boundary()

    def safe(dxu: np.ndarray, physical: np.ndarray) -> np.ndarray:
        return limit_wheel_speeds(barrier(dxu, physical), r)

    return PlantMaps(si_to_uni_dyn, uni_to_si_states, uni_to_si_dyn, safe)
