"""V1 (legacy) names of the Robotarium Python API, kept so old scripts still dry-run.

V1 names no longer run on the testbed. Each one here warns once per process
(:class:`rps.errors.LegacyNameWarning`, a :class:`FutureWarning`, so it is
shown by default) with a message naming its V2 replacement, then does what V1
did, with the V1 defaults. The names are also importable from the module where
V1 had them (``from rps.utilities.misc import at_pose``, ``import *`` too), and
``Robotarium.call_at_scripts_end()`` and the V1 positional
``Robotarium(N, show_figure, sim_in_real_time, initial_conditions)`` call are
handled by :class:`rps.robotarium.Robotarium` through :func:`warn_legacy`.

The V2 functions are imported inside the wrappers, so the utilities modules
can re-export these names without an import cycle.

==============================================================  =====================================================
V1                                                              V2
==============================================================  =====================================================
``create_single_integrator_barrier_certificate``                ``create_si_barrier_certificate``
``create_single_integrator_barrier_certificate_with_boundary``  ``create_si_barrier_certificate_with_boundary``
``create_unicycle_barrier_certificate``                         ``create_uni_barrier_certificate``
``create_unicycle_barrier_certificate_with_boundary``           ``create_uni_barrier_certificate_with_boundary``
``create_uni_to_si_dynamics``                                   ``create_uni_to_si_mapping`` (first function)
``create_clf_unicycle_position_controller``                     ``create_uni_position_controller`` (different law)
``create_clf_unicycle_pose_controller``                         ``create_pose_controller_clf``
``create_hybrid_unicycle_pose_controller``                      ``create_pose_controller_hybrid``
``generate_initial_conditions``                                 ``generate_random_poses``
``at_pose`` / ``at_position``                                   ``create_at_pose(...)`` / ``create_at_position(...)``
``cycle_GL``                                                    ``cycleGL``
``determine_marker_size``                                       (gone)
``Robotarium.call_at_scripts_end``                              ``Robotarium.debug``
``Robotarium.figure`` / ``Robotarium.axes``                     ``Robotarium._fig`` / ``Robotarium._axes_handle``
==============================================================  =====================================================
"""

from __future__ import annotations

import threading
import warnings
from collections.abc import Callable
from typing import Any

import numpy as np
from rps.errors import LegacyNameWarning

__all__ = [
    "LEGACY_NAMES",
    "warn_legacy",
    "create_single_integrator_barrier_certificate",
    "create_single_integrator_barrier_certificate_with_boundary",
    "create_unicycle_barrier_certificate",
    "create_unicycle_barrier_certificate_with_boundary",
    "create_uni_to_si_dynamics",
    "create_clf_unicycle_position_controller",
    "create_clf_unicycle_pose_controller",
    "create_hybrid_unicycle_pose_controller",
    "generate_initial_conditions",
    "at_pose",
    "at_position",
    "cycle_GL",
    "determine_marker_size",
]

#: V1 name -> its V2 replacement (as the warning states it).
LEGACY_NAMES: dict[str, str] = {
    "call_at_scripts_end": "Robotarium.debug()",
    "Robotarium.figure": "Robotarium._fig",
    "Robotarium.axes": "Robotarium._axes_handle",
    "Robotarium(positional V1 arguments)": (
        "Robotarium(number_of_robots=..., show_figure=..., initial_conditions=..., sim_in_real_time=...)"
    ),
    "create_single_integrator_barrier_certificate": "rps.utilities.barrier_certificates.create_si_barrier_certificate",
    "create_single_integrator_barrier_certificate_with_boundary": (
        "rps.utilities.barrier_certificates.create_si_barrier_certificate_with_boundary"
    ),
    "create_unicycle_barrier_certificate": "rps.utilities.barrier_certificates.create_uni_barrier_certificate",
    "create_unicycle_barrier_certificate_with_boundary": (
        "rps.utilities.barrier_certificates.create_uni_barrier_certificate_with_boundary"
    ),
    "create_uni_to_si_dynamics": "rps.utilities.transformations.create_uni_to_si_mapping (its first function)",
    "create_clf_unicycle_position_controller": (
        "rps.utilities.controllers.create_uni_position_controller (a different control law)"
    ),
    "create_clf_unicycle_pose_controller": "rps.utilities.controllers.create_pose_controller_clf",
    "create_hybrid_unicycle_pose_controller": "rps.utilities.controllers.create_pose_controller_hybrid",
    "generate_initial_conditions": "rps.utilities.misc.generate_random_poses",
    "at_pose": "rps.utilities.misc.create_at_pose(...) (returns a checker giving (done, mask))",
    "at_position": "rps.utilities.misc.create_at_position(...) (returns a checker giving (done, mask))",
    "cycle_GL": "rps.utilities.graph.cycleGL",
    "determine_marker_size": (
        "nothing (removed in V2; compute marker sizes from r._axes_handle, or use determine_font_size)"
    ),
}

_warned: set[str] = set()
_lock = threading.Lock()

_V1_BOUNDARY = (-1.6, 1.6, -1.0, 1.0)
_V1_BOUNDARY_POINTS = np.array(_V1_BOUNDARY)
_V1_BOUNDARY_POINTS.setflags(write=False)  # a shared default: nobody may change it


def warn_legacy(name: str, stacklevel: int = 3) -> None:
    """Warn once per process that the V1 name ``name`` was used, naming its V2 replacement.

    Parameters
    ----------
    name : str
        A key of :data:`LEGACY_NAMES`.
    stacklevel : int
        Passed to :func:`warnings.warn` so the warning points at the script line.
    """
    with _lock:
        if name in _warned:
            return
        _warned.add(name)
    replacement = LEGACY_NAMES[name]
    warnings.warn(
        f"{name} is a V1 (legacy) Robotarium name that no longer runs on the testbed; use {replacement} instead.",
        LegacyNameWarning,
        stacklevel=stacklevel,
    )


def _reset_warnings() -> None:
    """Forget which names have warned (for tests)."""
    with _lock:
        _warned.clear()


# ------------------------------------------------------------ barrier certificates
def create_single_integrator_barrier_certificate(barrier_gain=100, safety_radius=0.17, magnitude_limit=0.2):
    """V1 name of :func:`rps.utilities.barrier_certificates.create_si_barrier_certificate` (V1 defaults)."""
    warn_legacy("create_single_integrator_barrier_certificate")
    from rps.utilities.barrier_certificates import create_si_barrier_certificate

    return create_si_barrier_certificate(
        safety_radius=safety_radius, barrier_gain=barrier_gain, magnitude_limit=magnitude_limit
    )


def create_single_integrator_barrier_certificate_with_boundary(
    barrier_gain=100, safety_radius=0.17, magnitude_limit=0.2, boundary_points=_V1_BOUNDARY_POINTS
):
    """V1 name of :func:`rps.utilities.barrier_certificates.create_si_barrier_certificate_with_boundary`."""
    warn_legacy("create_single_integrator_barrier_certificate_with_boundary")
    from rps.utilities.barrier_certificates import create_si_barrier_certificate_with_boundary

    return create_si_barrier_certificate_with_boundary(
        safety_radius=safety_radius,
        barrier_gain=barrier_gain,
        magnitude_limit=magnitude_limit,
        boundary_points=boundary_points,
    )


def create_unicycle_barrier_certificate(
    barrier_gain=100, safety_radius=0.12, projection_distance=0.05, magnitude_limit=0.2
):
    """V1 name of :func:`rps.utilities.barrier_certificates.create_uni_barrier_certificate` (V1 defaults)."""
    warn_legacy("create_unicycle_barrier_certificate")
    from rps.utilities.barrier_certificates import create_uni_barrier_certificate

    return create_uni_barrier_certificate(
        barrier_gain=barrier_gain,
        safety_radius=safety_radius,
        projection_distance=projection_distance,
        velocity_magnitude_limit=magnitude_limit,
    )


def create_unicycle_barrier_certificate_with_boundary(
    barrier_gain=100,
    safety_radius=0.12,
    projection_distance=0.05,
    magnitude_limit=0.2,
    boundary_points=_V1_BOUNDARY_POINTS,
):
    """V1 name of :func:`rps.utilities.barrier_certificates.create_uni_barrier_certificate_with_boundary`.

    The returned function takes ``(dxu, x)`` like V1's (and the V2 optional ``obstacles``).
    """
    warn_legacy("create_unicycle_barrier_certificate_with_boundary")
    from rps.utilities.barrier_certificates import create_uni_barrier_certificate_with_boundary

    return create_uni_barrier_certificate_with_boundary(
        safety_radius=safety_radius,
        barrier_gain=barrier_gain,
        projection_distance=projection_distance,
        velocity_magnitude_limit=magnitude_limit,
        boundary_points=boundary_points,
    )


# ------------------------------------------------------------ transformations
def create_uni_to_si_dynamics(projection_distance=0.05) -> Callable[[np.ndarray, np.ndarray], np.ndarray]:
    """V1: the unicycle -> SI velocity map alone, ``f(dxu 2xN, poses 3xN) -> dxi 2xN``."""
    warn_legacy("create_uni_to_si_dynamics")
    from rps.utilities.transformations import create_uni_to_si_mapping

    return create_uni_to_si_mapping(projection_distance=projection_distance)[0]


# ------------------------------------------------------------ controllers
def create_clf_unicycle_position_controller(linear_velocity_gain=0.8, angular_velocity_gain=3):
    """V1 position controller: ``v = k_v d cos(a)``, ``omega = k_w d sin(a)``.

    ``d`` is the distance to the goal and ``a`` the bearing of the goal
    relative to the heading. Returns ``f(states 3xN, positions 2xN) -> dxu 2xN``.
    """
    warn_legacy("create_clf_unicycle_position_controller")
    from rps._checks import check_real
    from rps.utilities._controller_kernels import states_and_goals

    kv = check_real("linear_velocity_gain", linear_velocity_gain, 0.0)
    kw = check_real("angular_velocity_gain", angular_velocity_gain, 0.0)

    def position_uni_clf_controller(states: np.ndarray, positions: np.ndarray) -> np.ndarray:
        states, positions = states_and_goals(states, (3,), positions, (2,), "positions")
        err = positions - states[:2]
        dist = np.hypot(err[0], err[1])
        a = np.arctan2(err[1], err[0]) - states[2]
        return np.vstack((kv * dist * np.cos(a), kw * dist * np.sin(a)))

    return position_uni_clf_controller


def create_clf_unicycle_pose_controller(approach_angle_gain=1, desired_angle_gain=2.7, rotation_error_gain=1):
    """V1 name of :func:`rps.utilities.controllers.create_pose_controller_clf` (no wheel limit, as in V1)."""
    warn_legacy("create_clf_unicycle_pose_controller")
    from rps.utilities._controller_kernels import make_clf_pose

    return make_clf_pose(approach_angle_gain, desired_angle_gain, rotation_error_gain, None, 0.016, 0.105)


def create_hybrid_unicycle_pose_controller(
    linear_velocity_gain=1,
    angular_velocity_gain=2,
    velocity_magnitude_limit=0.15,
    angular_velocity_limit=np.pi,
    position_error=0.05,
    position_epsilon=0.02,
    rotation_error=0.05,
):
    """V1 name of :func:`rps.utilities.controllers.create_pose_controller_hybrid`.

    Returns ``f(states 3xN, poses 3xN) -> dxu`` (V1 returned no approach state);
    the rotation phase turns at ``angular_velocity_gain * heading_error``.
    """
    warn_legacy("create_hybrid_unicycle_pose_controller")
    from rps.utilities._controller_kernels import make_hybrid

    ctrl = make_hybrid(
        linear_velocity_gain,
        angular_velocity_limit,
        velocity_magnitude_limit,
        position_error,
        position_epsilon,
        rotation_error,
        parking=False,
        rotation_gain=angular_velocity_gain,
    )

    def hybrid_pose_controller(states: np.ndarray, poses: np.ndarray) -> np.ndarray:
        return ctrl(states, poses)

    return hybrid_pose_controller


# ------------------------------------------------------------ misc
def generate_initial_conditions(N, spacing=0.3, width=3, height=1.8) -> np.ndarray:
    """V1 name of :func:`rps.utilities.misc.generate_random_poses` (V1 defaults)."""
    warn_legacy("generate_initial_conditions")
    from rps.utilities.misc import generate_random_poses

    return generate_random_poses(N, spacing=spacing, width=width, height=height)


def at_pose(states, poses, position_error=0.05, rotation_error=0.2) -> tuple[np.ndarray, ...]:
    """V1 checker: indices of robots within ``position_error`` (m) and ``rotation_error`` (rad) of their poses.

    Returns what V1 returned, ``np.nonzero(mask)`` (a tuple holding one index
    array), so ``np.size(at_pose(x, goals)) == N`` still means "all there".
    """
    warn_legacy("at_pose")
    from rps.utilities.misc import create_at_pose

    _, mask = create_at_pose(position_error=position_error, rotation_error=rotation_error)(states, poses)
    return np.nonzero(mask)


def at_position(states, points, position_error=0.02) -> tuple[np.ndarray, ...]:
    """V1 checker: indices of robots within ``position_error`` (m) of ``points`` (as ``np.nonzero``)."""
    warn_legacy("at_position")
    from rps.utilities.misc import create_at_position

    _, mask = create_at_position(position_error=position_error)(states, points)
    return np.nonzero(mask)


def determine_marker_size(robotarium_instance: Any, marker_size_meters) -> float:
    """V1: scatter marker size (points^2, the ``s`` of ``Axes.scatter``) of a marker ``marker_size_meters`` wide.

    Removed in V2; measured from ``r._axes_handle`` and ``r._fig``.
    """
    warn_legacy("determine_marker_size")
    from rps._drawing import points_per_metre

    return float((marker_size_meters * points_per_metre(robotarium_instance, axis="x")) ** 2)


# ------------------------------------------------------------ graph
def cycle_GL(N) -> np.ndarray:
    """V1 name of :func:`rps.utilities.graph.cycleGL`."""
    warn_legacy("cycle_GL")
    from rps.utilities.graph import cycleGL

    return cycleGL(N)
