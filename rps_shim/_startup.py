"""The Robotarium's start-up (private): charger poses, random goals and the drive from the chargers to the goals.

:meth:`rps.robotarium.Robotarium.initialize` calls :func:`drive`. Every
draw, step and print is the official simulator's (``docs/rps.md``, start-up):
the hybrid pose controller behind the default unicycle barrier certificate
(the testbed's cvxopt problem where the official can run this start-up),
real :meth:`~rps.robotarium.Robotarium.step` calls, deadlock waypoints drawn
from ``np.random`` as the official draws them.
"""

from __future__ import annotations

import math
import os
import sys
import warnings
from pathlib import Path
from typing import Any

import numpy as np
from rps.robotarium_abc import ARobotarium

__all__ = ["GOAL_SPACING", "spaced_poses", "charger_poses", "drive", "straggler_message", "caller_stacklevel",
           "switches"]

#: Spacing of the random goals (m), as the official draws them.
GOAL_SPACING = 0.5
_WAYPOINT_SPACING, _AREA_WIDTH, _AREA_HEIGHT = 0.4, 2.75, 1.75
_SPACING_DECREMENT = 0.025  # m: the extension's spacing shrinks by this until the sampler succeeds
_DEADLOCK_STEPS = 5 * 30
_DEADLOCK_EPSILON = 0.1  # m
_WAYPOINT_REACH = 0.25  # m: half-width of the box a deadlock waypoint is drawn in


def _capacity(spacing: float) -> int:
    """The official sampler's feasibility bound for ``spacing`` in the 2.75 m x 1.75 m area."""
    return int(np.floor((_AREA_WIDTH * _AREA_HEIGHT) / (spacing**2)))


def spaced_poses(n: int, spacing: float) -> np.ndarray:
    """``generate_random_poses(n, spacing, 2.75, 1.75)`` as the official calls it; where it fails, smaller spacings.

    The official call comes first with the official spacing, so its draws are
    the official's. Only where it raises (too many robots for the spacing, or
    no placement found in its 10000 attempts) does the spacing shrink by
    2.5 cm per try, from the largest one the sampler's bound admits.

    Returns
    -------
    numpy.ndarray, shape (3, n)
        Poses (m, rad).
    """
    from rps.utilities.misc import generate_random_poses

    try:
        return generate_random_poses(n, spacing=spacing, width=_AREA_WIDTH, height=_AREA_HEIGHT)
    except AssertionError:
        pass
    s = min(spacing, math.floor(math.sqrt(_AREA_WIDTH * _AREA_HEIGHT / n) / _SPACING_DECREMENT) * _SPACING_DECREMENT)
    while s > 0:
        if s < spacing and _capacity(s) >= n:
            try:
                return generate_random_poses(n, spacing=s, width=_AREA_WIDTH, height=_AREA_HEIGHT)
            except AssertionError:
                pass
        s = round(s - _SPACING_DECREMENT, 10)
    raise RuntimeError(f"no spacing places {n} random poses in {_AREA_WIDTH} m x {_AREA_HEIGHT} m")


def charger_poses(n: int) -> np.ndarray:
    """Charger poses ``(3, n)``: ``generate_initial_poses`` as the official calls it (stdlib ``random``).

    The rows span the arena less a robot diameter. Beyond 22 robots, where
    the official's ``random.sample`` raises, the utility adds rows of
    chargers further in (see :func:`rps.utilities.misc.generate_initial_poses`).
    """
    from rps.utilities.misc import generate_initial_poses

    b = ARobotarium.BOUNDARIES
    poses = generate_initial_poses(
        n, width=b[1] - b[0] - ARobotarium.ROBOT_DIAMETER, height=b[3] - b[2] - ARobotarium.ROBOT_DIAMETER
    )
    return np.asarray(poses, dtype=np.float64).reshape(3, n)


class _Deadlocks:
    """The official's per-robot deadlock logic: timers, last poses, waypoints and who is driving to one."""

    def __init__(self, x: np.ndarray, boundaries: np.ndarray) -> None:
        n = x.shape[1]
        self.timers = np.zeros(n, dtype=int)
        self.last = x.copy()
        self.waypointing = np.zeros(n, dtype=bool)
        self.waypoints = spaced_poses(n, _WAYPOINT_SPACING)
        self.b = boundaries

    def _waypoint(self, x: np.ndarray, i: int) -> np.ndarray:
        # Three scalar draws, x then y then heading; low > high is what the official asks numpy for.
        b = self.b
        wx = np.random.uniform(low=min(x[0, i] + _WAYPOINT_REACH, b[1]), high=max(x[0, i] - _WAYPOINT_REACH, b[0]))
        wy = np.random.uniform(low=min(x[1, i] + _WAYPOINT_REACH, b[3]), high=max(x[1, i] - _WAYPOINT_REACH, b[2]))
        return np.array([wx, wy, np.random.uniform(low=-np.pi, high=np.pi)])

    def command(self, i: int, x: np.ndarray, goals: np.ndarray, dxu: np.ndarray, step: int, controller: Any) -> None:
        """Robot ``i``'s branch of the official loop at ``step``: may set ``dxu[:, i]`` and draw a waypoint."""
        # The controller keeps its approach phase per team size: one-robot calls in this
        # loop reset it, exactly as the official's do, so the calls stay one by one.
        moved = np.linalg.norm(self.last[:2, i] - x[:2, i])
        if self.waypointing[i]:
            dxu[:, i] = controller(x[:, i].reshape(-1, 1), self.waypoints[:, i].reshape(-1, 1)).squeeze(1)
            if moved > _DEADLOCK_EPSILON:
                self.waypointing[i] = False
            elif step - self.timers[i] > _DEADLOCK_STEPS:
                self.waypoints[:, i] = self._waypoint(x, i)
                self.timers[i] = step
        elif step - self.timers[i] > _DEADLOCK_STEPS and moved < _DEADLOCK_EPSILON:
            self.waypointing[i] = True
            self.waypoints[:, i] = self._waypoint(x, i)
            self.timers[i] = step
        elif (
            moved > _DEADLOCK_EPSILON
            or np.linalg.norm(controller(x[:, i].reshape(-1, 1), goals[:, i].reshape(-1, 1)).squeeze(1)) <= 0.1
        ):
            self.timers[i] = step
            self.last[:, i] = x[:, i].copy()

    def commands(self, x: np.ndarray, goals: np.ndarray, dxu: np.ndarray, step: int, controller: Any,
                 active: np.ndarray) -> bool:
        """:meth:`command` for every robot flagged in ``active`` (N,) at once; True if any called the controller.

        The same branches, draws and controller answers as the one-by-one
        loop. The one-robot controller calls of that loop share the
        controller's one-robot approach flag, fresh (1) at the first call of
        a step: here they are one batched call with every called robot's
        flag 1 and, once a call clears the flag, one with flag 0, and a scan
        in robot order picks each robot's answer by its predecessor's flag.
        Every number is computed per robot as in a one-robot call
        (elementwise functions; the 1-D ``norm`` is the square root of the
        sum of two squares), which ``tests/rps_shim/test_coneqp.py`` checks
        against :meth:`command`. Waypoints are drawn in robot order.
        """
        d = self.last[:2] - x[:2]
        moved = np.sqrt(d[0] * d[0] + d[1] * d[1])
        far = moved > _DEADLOCK_EPSILON
        late = step - self.timers > _DEADLOCK_STEPS
        wp = active & self.waypointing
        idle = active & ~self.waypointing
        new_wp = idle & late & (moved < _DEADLOCK_EPSILON)
        rest = idle & ~new_wp
        calls = np.flatnonzero(wp | (rest & ~far))
        reset = rest & far
        if calls.size:
            to_wp = wp[calls]
            targets = np.where(to_wp, self.waypoints[:, calls], goals[:, calls])
            states = x[:, calls]
            k = calls.size
            out, flags1 = controller(states, targets, np.ones(k))
            # Calls up to the first one that clears the flag have flag 1; the answers with flag 0 are
            # needed (a second batched call) only after that.
            off = np.flatnonzero(flags1[:-1] == 0)
            if off.size:
                out0, flags0 = controller(states, targets, np.zeros(k))
                flag = False
                for j in range(int(off[0]) + 1, k):
                    if flag:
                        flag = bool(flags1[j])
                    else:
                        out[:, j] = out0[:, j]
                        flag = bool(flags0[j])
            dxu[:, calls[to_wp]] = out[:, to_wp]
            settled = np.sqrt(out[0] * out[0] + out[1] * out[1]) <= 0.1
            reset[calls[~to_wp & settled]] = True
        self.timers[reset] = step
        self.last[:, reset] = x[:, reset]
        self.waypointing[wp & far] = False
        for i in np.flatnonzero((wp & ~far & late) | new_wp).tolist():
            self.waypoints[:, i] = self._waypoint(x, i)
            self.timers[i] = step
        self.waypointing[new_wp] = True
        return bool(calls.size)


#: Vectorised deadlock logic (:meth:`_Deadlocks.commands`); False runs the one-by-one loop (tests compare).
_VECTORISED = True


def switches() -> dict[str, Any]:
    """This module's switches that choose how the drive computes (part of the start-up cache's key)."""
    return {"vectorised": _VECTORISED}


def drive(r: Any, goals: np.ndarray, *, official: bool, cap: int) -> None:
    """Drive the robots of ``r`` to ``goals`` (3, N) with real steps, as the official start-up (prints two lines).

    Parameters
    ----------
    r : rps.robotarium.Robotarium
        During its construction (``r.initializing`` true).
    goals : numpy.ndarray, shape (3, N)
        Goal poses (m, rad).
    official : bool
        Solve the certificate as the testbed does (cvxopt); else with our exact solver.
    cap : int
        Loop iterations after which the robots still away are placed at their goals (RuntimeWarning).
    """
    from rps.utilities.barrier_certificates import create_uni_barrier_certificate
    from rps.utilities.controllers import create_pose_controller_hybrid
    from rps.utilities.misc import create_at_pose

    n = r.number_of_robots
    print(f"Initializing {n} robots to initial conditions...")
    label = None
    if r._figure is not None and not r._figure.headless:
        label = r._figure.startup_label()

    # The testbed's own QP wherever the official can run this start-up (so steps and draws are its);
    # for the teams it cannot seat or give goals to, our exact solver (same certificate, faster).
    barrier = create_uni_barrier_certificate(solver="testbed" if official else None)
    controller = create_pose_controller_hybrid(
        angular_velocity_limit=np.pi / 3.0, position_epsilon=0.03, position_error=0.05, rotation_error=0.1
    )
    at_pose = create_at_pose(position_error=0.05, rotation_error=0.2)

    x = r.get_poses()
    step = 0
    deadlocks = _Deadlocks(x, r.BOUNDARIES)
    robots = np.arange(n)

    vectorised = _VECTORISED and n > 1
    # With one robot the team call and the one-robot calls share the controller's state: one by one.
    team = np.ones(n)  # the team's approach flags, as the controller keeps them for team size n
    called = False
    active = np.ones(n, dtype=bool)

    r.step()
    # The loop condition looks at the poses read before the previous step, as the official's does:
    # the check of the poses of the previous iteration, kept from there (at_pose is pure).
    done = at_pose(x, goals)[0]
    while not done:
        if step >= cap:
            _place_stragglers(r, goals, at_pose, cap)
            break
        x = r.get_poses()
        if not vectorised:
            dxu = controller(x, goals)
        else:
            if called:  # a one-robot call resized the controller's state: the team call starts afresh
                team = np.ones(n)
            dxu, team = controller(x, goals, team)
        done, mask = at_pose(x, goals)
        # The official tests membership of the robot ids in the boolean mask, i.e. in {0, 1}
        # as numbers: robots 0 and 1 are skipped when their values occur, all others always run.
        # Kept as is, since it decides every later pose and draw.
        present = set(mask.tolist())
        if vectorised:
            active[0] = 0 not in present
            active[1] = 1 not in present
            called = deadlocks.commands(x, goals, dxu, step, controller, active)
        else:
            for i in range(n):
                if i > 1 or i not in present:
                    deadlocks.command(i, x, goals, dxu, step, controller)
        step += 1
        r.set_velocities(robots, barrier(dxu, x))
        r.step()

    print("At initial conditions... Starting Experiment")
    if label is not None:
        label.remove()


def straggler_message(placed: list[int], cap: int) -> str:
    """The RuntimeWarning's text when the robots ``placed`` were put at their goals after ``cap`` iterations."""
    return (
        f"Robotarium start-up: robots {placed} did not reach their initial conditions in "
        f"{cap} steps (the official would keep trying for ever); they were placed there directly"
    )


_PACKAGE = str(Path(__file__).resolve().parent) + os.sep


def caller_stacklevel() -> int:
    """The ``stacklevel`` of :func:`warnings.warn`, called from the caller of this, that names the first frame
    outside the rps package: the script's line that built the Robotarium (or called ``initialize``)."""
    frame = sys._getframe(1)
    level = 1
    while frame.f_back is not None and str(Path(frame.f_code.co_filename).resolve()).startswith(_PACKAGE):
        frame = frame.f_back
        level += 1
    return level


def _place_stragglers(r: Any, goals: np.ndarray, at_pose: Any, cap: int) -> None:
    """Ours: put the robots that are not at their goals there (after the cap), with a warning."""
    away = np.flatnonzero(~at_pose(r._poses, goals)[1])
    r._startup_placed = [int(i) for i in away]
    warnings.warn(straggler_message(r._startup_placed, cap), RuntimeWarning, stacklevel=caller_stacklevel())
    r._poses[:, away] = goals[:, away]
