"""The simulated Robotarium (V2 API): start-up drive, get_poses/step, validation, debug and its report.

A script written for the testbed runs here unchanged::

    import rps.robotarium as robotarium
    r = robotarium.Robotarium(number_of_robots=N, show_figure=True, initial_conditions=ic, sim_in_real_time=True)
    for _ in range(steps):
        x = r.get_poses()
        r.set_velocities(np.arange(N), dxu)
        r.step()
    r.debug()

Each ``step()`` is validated as on the testbed (boundaries, collisions per
pair, wheel-speed limits; the start-up drive is not), ``debug()`` prints the
testbed's verdict lines, and :meth:`Robotarium.validation_report` gives the
same tallies as a dict (``RPS_REPORT=path.json`` also writes it to a file).
Randomness (random poses, stuck-robot waypoints, sensor noise) uses numpy's
global ``np.random``, as the official code does: ``np.random.seed(s)`` at the
top of a script makes the whole run reproducible.
"""

from __future__ import annotations

import difflib
import inspect
import json
import math
import time
import warnings
from typing import Any

import numpy as np
from rps._environment import write_report_file
from rps.errors import ArgumentError, CallOrderError
from rps.robotarium_abc import ARobotarium

__all__ = ["Robotarium", "STARTUP_MAX_STEPS", "STARTUP_STUCK_STEPS", "min_cost_assignment"]

#: Steps a robot may go without getting closer to its goal before it gets a random waypoint.
STARTUP_STUCK_STEPS = 150
#: Start-up steps after which the robots not yet in place are put there directly (with a warning).
STARTUP_MAX_STEPS = 3000
_STUCK_PROGRESS = 0.005  # m: getting this much closer to the goal resets the stuck counter
_STUCK_TURN_WEIGHT = 0.05  # m/rad: turning 0.1 rad towards the goal heading counts as 5 mm of progress
_WAYPOINT_MARGIN = 0.25  # m: random waypoints keep this far from the walls
_RELEASE_INTERVAL = 5  # steps between the departures of two robots from the chargers
_WAYPOINT_RADII = (0.2, 0.5)  # m: distance of a random waypoint from the stuck robot
#: Random start poses as on the testbed: 0.5 m apart inside 2.75 m x 1.75 m (shrunk for large N).
_RANDOM_SPACING, _RANDOM_WIDTH, _RANDOM_HEIGHT, _MIN_RANDOM_SPACING = 0.5, 2.75, 1.75, 0.25
#: Charger area (m): the misc default width; rows 0.255 m from the walls, where the
#: start-up certificate (SI points 0.09 m inside the walls) leaves room to turn.
_CHARGER_WIDTH, _CHARGER_HEIGHT = 3.0, 1.6

_PARAMETERS = (
    ("number_of_robots", -1),
    ("show_figure", False),
    ("initial_conditions", np.array([])),
    ("use_distance_sensors", False),
    ("obstacles", None),
    ("sim_in_real_time", True),
    ("skip_initialization", False),
    ("show_arena_boundaries", True),
    ("show_robot_patches", True),
    ("show_distance_endpoints", True),
    ("show_distance_rays", False),
    ("show_obstacles", True),
)
_NAMES = [name for name, _ in _PARAMETERS]
_ERROR_KEYS = ("robots_too_close", "robots_outside_boundaries", "exceeded_actuator_limits")


def _version() -> str:
    try:
        from importlib.metadata import version

        return version("resilient-robotarium")
    except Exception:  # noqa: BLE001 - not installed as a distribution (a source checkout)
        return "unknown"


def min_cost_assignment(cost: np.ndarray) -> np.ndarray:
    """Exact minimum-cost assignment of rows to distinct columns (shortest augmenting paths).

    The Jonker-Volgenant style method Crouse describes ("On implementing 2D
    rectangular assignment algorithms", IEEE TAES 2016): rows are added one
    at a time along a shortest augmenting path (Dijkstra on reduced costs
    with row and column potentials), ``O(n^2 m)``, the scan over columns
    vectorised with numpy. It takes the place of
    ``scipy.optimize.linear_sum_assignment`` in the start-up drive because
    importing ``scipy.optimize`` costs 0.2-0.4 s of wall time, more than an
    8-robot start-up drive itself; for the <= 50 robots of a Robotarium it
    takes a few milliseconds. Columns are scanned in the same order and ties
    broken the same way as scipy's implementation of that method (an equal
    shortest path that ends at a free column wins), so the start-up paths
    stay the ones scipy gave; tests compare the two on random and on
    tie-heavy integer costs.

    Parameters
    ----------
    cost : numpy.ndarray
        ``n x m`` finite costs with ``n <= m`` (any unit; here m^2).

    Returns
    -------
    numpy.ndarray
        ``(n,)`` int array: the column assigned to each row.
    """
    cost = np.asarray(cost, dtype=np.float64)
    if cost.ndim != 2 or cost.shape[0] > cost.shape[1]:
        raise ArgumentError(f"cost: expected a 2-D array with at most as many rows as columns, got shape {cost.shape}")
    if not np.isfinite(cost).all():
        raise ArgumentError("cost: expected finite values")
    n, m = cost.shape
    u = np.zeros(n)
    v = np.zeros(m)
    col4row = np.full(n, -1, dtype=np.intp)
    row4col = np.full(m, -1, dtype=np.intp)
    path = np.full(m, -1, dtype=np.intp)
    for cur in range(n):
        shortest = np.full(m, np.inf)
        in_sr = np.zeros(n, dtype=bool)
        in_sc = np.zeros(m, dtype=bool)
        remaining = np.arange(m - 1, -1, -1, dtype=np.intp)  # scan order: last column first
        count = m
        min_val = 0.0
        i = cur
        sink = -1
        while sink == -1:
            in_sr[i] = True
            rem = remaining[:count]
            reduced = min_val + cost[i, rem] - u[i] - v[rem]
            better = reduced < shortest[rem]
            path[rem[better]] = i
            shortest[rem[better]] = reduced[better]
            costs = shortest[rem]
            lowest = costs.min()
            ties = np.flatnonzero(costs == lowest)
            free = ties[row4col[rem[ties]] == -1]
            # A scan keeps the first minimum unless a later equal one ends at a free column.
            index = int(free[-1]) if free.size else int(ties[0])
            min_val = float(lowest)
            j = int(remaining[index])
            if row4col[j] == -1:
                sink = j
            else:
                i = int(row4col[j])
            in_sc[j] = True
            count -= 1
            remaining[index] = remaining[count]
        u[cur] += min_val
        others = np.flatnonzero(in_sr)
        others = others[others != cur]
        u[others] += min_val - shortest[col4row[others]]
        v[in_sc] -= min_val - shortest[in_sc]
        j = sink
        while True:  # augment along the path back to the new row
            i = int(path[j])
            row4col[j] = i
            col4row[i], j = j, int(col4row[i])
            if i == cur:
                break
    return col4row


def _is_bool(value: Any) -> bool:
    return isinstance(value, (bool, np.bool_))


class Robotarium(ARobotarium):
    """The Robotarium simulator (V2 API).

    Parameters
    ----------
    number_of_robots : int
        Robots, 0..50 (the testbed takes 1..20). The default -1 takes N from
        ``initial_conditions`` (an error without them).
    show_figure : bool
        Draw the arena (overridden by ``RPS_SHOW_FIGURE`` / ``RPS_VIDEO``;
        ``RPS_HEADLESS=1`` draws without a window).
    initial_conditions : numpy.ndarray
        Empty (random poses), or ``3 x N`` poses (m, rad; integers accepted).
    use_distance_sensors : bool
        Simulate the 7 range sensors each step.
    obstacles : numpy.ndarray, optional
        ``M x 2 x 2`` line segments (m) seen by the range sensors and drawn.
    sim_in_real_time : bool
        Pace ``step()`` to TIME_STEP of wall time (overridden by ``RPS_REALTIME``).
    skip_initialization : bool
        Put the robots at ``initial_conditions`` directly instead of driving them there.
    show_arena_boundaries, show_robot_patches, show_distance_endpoints, show_distance_rays, show_obstacles : bool
        What the figure shows.

    Notes
    -----
    The V1 positional call ``Robotarium(N, show_figure, sim_in_real_time,
    initial_conditions)`` is recognised by its third argument being a bool
    (V2's third parameter is the ``initial_conditions`` array) and mapped to
    the V2 keywords with a :class:`rps.errors.LegacyNameWarning`. Unknown
    keyword arguments raise :class:`rps.errors.ArgumentError` naming them.
    """

    def __init__(self, *args: Any, **kwargs: Any) -> None:  # signature: see __signature__ below
        values = self._bind(args, kwargs)
        super().__init__(**values)
        self._called_get_poses = False
        self._startup_steps = 0
        self._startup_wall_s = 0.0
        self._startup_placed: list[int] = []
        self._errors = dict.fromkeys(_ERROR_KEYS, 0)
        self._first_error: dict[str, int | None] = dict.fromkeys(_ERROR_KEYS, None)
        self._compute_s: list[float] = []
        self._first_step_t: float | None = None
        self._last_step_end: float | None = None
        self._tick: float | None = None
        self._pairs: tuple[np.ndarray, np.ndarray] | None = None

        n = self.number_of_robots
        goals = self.initial_conditions if self.initial_conditions.size else self._random_poses(n)
        self.initial_conditions = goals
        if self.skip_initialization:
            self._poses = goals.copy()
        else:
            from rps.utilities.misc import generate_initial_poses

            self._poses = self._assign_chargers(generate_initial_poses(n, width=_CHARGER_WIDTH, height=_CHARGER_HEIGHT), goals)
        # A headless figure nobody looks at costs a matplotlib import and a figure (about 0.3 s):
        # build it when the script reaches for r._fig / r._axes_handle. A video needs it from the start.
        if self.show_figure and not (self._settings.draw_headless and self._settings.video is None):
            self._figure = self._make_figure(headless=self._settings.draw_headless)
        if not self.skip_initialization:
            self._drive_to(goals)
        self._velocities[:] = 0.0
        self._applied[:] = 0.0
        self._applied_prev[:] = 0.0
        self._wheel_angles[:] = 0.0  # encoders count from the start of the experiment
        if self._figure is not None:
            self._figure.update(self._poses)
            if not self._figure.headless:
                self._figure.refresh()

    # ---------------------------------------------------------------- arguments
    @classmethod
    def _bind(cls, args: tuple, kwargs: dict) -> dict:
        unknown = [k for k in kwargs if k not in _NAMES]
        if unknown:
            key = unknown[0]
            close = difflib.get_close_matches(key, _NAMES, n=1)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            raise ArgumentError(
                f"{key}: unknown keyword argument of Robotarium{hint}; the keywords are {', '.join(_NAMES)}"
            )
        if len(args) > len(_NAMES):
            raise ArgumentError(f"Robotarium: expected at most {len(_NAMES)} positional arguments, got {len(args)}")
        values = dict(_PARAMETERS)
        values["initial_conditions"] = np.array([])
        for name, value in zip(_NAMES, args):
            if name in kwargs:
                raise ArgumentError(f"{name}: given both by position and by keyword")
            values[name] = value
        values.update(kwargs)
        # V1 order was (number_of_robots, show_figure, sim_in_real_time, initial_conditions):
        # a bool in the third place can only be V1's sim_in_real_time.
        if len(args) >= 3 and _is_bool(args[2]) and "sim_in_real_time" not in kwargs:
            from rps.compat import warn_legacy

            warn_legacy("Robotarium(positional V1 arguments)", stacklevel=4)
            values["sim_in_real_time"] = args[2]
            values["initial_conditions"] = args[3] if len(args) >= 4 else kwargs.get("initial_conditions", np.array([]))
            if len(args) >= 4 and "use_distance_sensors" not in kwargs:
                values["use_distance_sensors"] = False
            if len(args) > 4:
                raise ArgumentError(f"Robotarium: the V1 positional form takes at most 4 arguments, got {len(args)}")
        return values

    # ---------------------------------------------------------------- start-up
    def _random_poses(self, n: int) -> np.ndarray:
        """Random start poses 0.5 m apart in 2.75 m x 1.75 m; the spacing shrinks (0.05 m at a time) when N does not fit."""
        from rps.utilities.misc import generate_random_poses, random_pose_capacity

        spacing = _RANDOM_SPACING
        while random_pose_capacity(spacing, _RANDOM_WIDTH, _RANDOM_HEIGHT) < n and spacing > _MIN_RANDOM_SPACING:
            spacing = round(spacing - 0.05, 10)
        return generate_random_poses(n, spacing=spacing, width=_RANDOM_WIDTH, height=_RANDOM_HEIGHT)

    @staticmethod
    def _assign_chargers(chargers: np.ndarray, goals: np.ndarray) -> np.ndarray:
        """Start each robot at the charger that makes the start-up paths shortest (least total squared distance).

        Which robot sits on which charger is invisible to the script (the
        start-up is not validated), and short, non-crossing paths let 50
        robots reach a dense set of goals without jamming.
        """
        if goals.shape[1] < 2:
            return chargers
        cost = ((goals[:2, :, None] - chargers[:2, None, :]) ** 2).sum(axis=0)
        return chargers[:, min_cost_assignment(cost)].copy()

    def _drive_to(self, goals: np.ndarray) -> None:
        """Drive from the chargers to ``goals`` (hybrid pose controller behind the unicycle barrier certificate).

        Not validated. A robot that has not got 5 mm closer to its goal (or
        turned 0.1 rad closer to its heading) for STARTUP_STUCK_STEPS steps
        drives to a random waypoint 0.2-0.5 m away first; after
        STARTUP_MAX_STEPS the robots still away are placed directly (warning).
        """
        from rps.utilities.barrier_certificates import create_uni_barrier_certificate_with_boundary
        from rps.utilities.controllers import create_pose_controller_hybrid
        from rps.utilities.misc import create_at_pose

        n = self.number_of_robots
        t0 = time.perf_counter()
        if n == 0:
            return
        controller = create_pose_controller_hybrid(
            angular_velocity_limit=np.pi / 3, position_epsilon=0.03, position_error=0.05, rotation_error=0.1
        )
        barrier = create_uni_barrier_certificate_with_boundary()
        at_goal = create_at_pose(position_error=0.05, rotation_error=0.2)
        targets = goals.copy()
        detour = np.zeros(n, dtype=bool)
        best = np.full(n, np.inf)
        stuck = np.zeros(n, dtype=int)
        b = self.BOUNDARIES
        # Farthest-travelling robots leave first, one every _RELEASE_INTERVAL steps, so that
        # robots bound for nearby goals do not block the lanes of those going deeper.
        travel = np.hypot(*(goals[:2] - self._poses[:2]))
        release = np.empty(n, dtype=int)
        release[np.argsort(-travel, kind="stable")] = np.arange(n) * _RELEASE_INTERVAL
        steps = 0
        redraw = self._figure is not None and not self._figure.headless
        while True:
            done, mask = at_goal(self._poses, goals)
            if done or steps >= STARTUP_MAX_STEPS:
                break
            dist = np.hypot(*(targets[:2] - self._poses[:2]))
            # Back to the real goal once a waypoint is reached.
            reached = detour & (dist <= 0.05)
            if reached.any():
                targets[:, reached] = goals[:, reached]
                detour &= ~reached
                best[reached] = np.inf
                dist = np.hypot(*(targets[:2] - self._poses[:2]))
            # Progress counts turning too: a robot turning in place at its goal is not stuck.
            heading = np.abs(np.arctan2(np.sin(targets[2] - self._poses[2]), np.cos(targets[2] - self._poses[2])))
            progress = dist + _STUCK_TURN_WEIGHT * heading
            improved = progress < best - _STUCK_PROGRESS
            best = np.where(improved, progress, best)
            stuck = np.where(improved | mask | (release > steps), 0, stuck + 1)
            trapped = stuck >= STARTUP_STUCK_STEPS
            if trapped.any():
                # A waypoint robot that is stuck again goes back to its goal.
                back = trapped & detour
                fresh = trapped & ~detour
                targets[:, back] = goals[:, back]
                k = int(fresh.sum())
                if k:
                    # Near the robot (0.2-0.5 m away), so a detour does not cross the arena.
                    radius = np.random.uniform(_WAYPOINT_RADII[0], _WAYPOINT_RADII[1], k)
                    angle = np.random.uniform(-np.pi, np.pi, k)
                    wx = self._poses[0, fresh] + radius * np.cos(angle)
                    wy = self._poses[1, fresh] + radius * np.sin(angle)
                    targets[0, fresh] = np.clip(wx, b[0] + _WAYPOINT_MARGIN, b[1] - _WAYPOINT_MARGIN)
                    targets[1, fresh] = np.clip(wy, b[2] + _WAYPOINT_MARGIN, b[3] - _WAYPOINT_MARGIN)
                detour = (detour & ~back) | fresh
                stuck[trapped] = 0
                best[trapped] = np.inf
            dxu = controller(self._poses, targets)
            dxu[:, (mask & ~detour) | (release > steps)] = 0.0
            dxu = barrier(dxu, self._poses)
            self._integrate(dxu)
            steps += 1
            if redraw:
                self._figure.update(self._poses)
                self._figure.refresh()
            if self.sim_in_real_time:
                self._pace()
        done, mask = at_goal(self._poses, goals)
        if not done:
            left = np.flatnonzero(~mask)
            self._startup_placed = [int(i) for i in left]
            warnings.warn(
                f"Robotarium start-up: robots {self._startup_placed} did not reach their initial conditions in "
                f"{STARTUP_MAX_STEPS} steps (too close to a wall or to each other?); they were placed there directly",
                RuntimeWarning,
                stacklevel=3,
            )
            self._poses[:, left] = goals[:, left]
        self._startup_steps = steps
        self._startup_wall_s = time.perf_counter() - t0
        self._tick = None

    # ---------------------------------------------------------------- the loop
    def _pace(self) -> None:
        """Sleep (never busy-wait) until TIME_STEP of wall time has passed since the previous step."""
        now = time.perf_counter()
        if self._tick is not None:
            wait = self._tick + self.TIME_STEP - now
            if wait > 0:
                time.sleep(wait)
                now = time.perf_counter()
        self._tick = now

    def get_poses(self) -> np.ndarray:
        """The poses of the robots, ``3 x N`` ``[x; y; theta]`` (m, rad), a copy.

        Raises
        ------
        rps.errors.CallOrderError
            Called twice without a ``step()`` in between.
        """
        if self._called_get_poses:
            raise CallOrderError("get_poses: called twice without step() in between; call step() after each get_poses()")
        self._called_get_poses = True
        return self._poses.copy()

    def step(self) -> None:
        """Validate the commanded velocities and poses, then advance the robots one TIME_STEP.

        In order: validation tallies (boundaries, collisions per pair, wheel
        limits), iteration count, wheel-speed thresholding, forward-Euler
        integration with heading wrap, sensors, drawing, real-time pacing.

        Raises
        ------
        rps.errors.CallOrderError
            Called without a ``get_poses()`` since the previous step.
        """
        now = time.perf_counter()
        if not self._called_get_poses:
            raise CallOrderError("step: called without get_poses() since the previous step; call get_poses() first")
        self._called_get_poses = False
        if self._first_step_t is None:
            self._first_step_t = now
        elif self._last_step_end is not None:
            self._compute_s.append(now - self._last_step_end)
        self._validate()
        self._iterations += 1
        self._integrate(self._velocities)
        self._update_sensors()
        if self._figure is not None:
            endpoints = self._endpoints if self.use_distance_sensors else None
            origins = None
            if endpoints is not None and self._figure.rays is not None:
                from rps.utilities.sensors import _rays

                origins = _rays(self._poses, self.DISTANCE_SENSORS_ORIENTATION)[0]
            self._figure.update(self._poses, endpoints, origins)
            self._figure.refresh()
        if self.sim_in_real_time:
            self._pace()
        self._last_step_end = time.perf_counter()

    def _count(self, key: str, amount: int) -> None:
        if amount:
            self._errors[key] += amount
            if self._first_error[key] is None:
                self._first_error[key] = self._iterations

    def _validate(self) -> None:
        p = self._poses
        b = self.BOUNDARIES
        outside = (p[0] < b[0]) | (p[0] > b[1]) | (p[1] < b[2]) | (p[1] > b[3])
        self._count("robots_outside_boundaries", int(outside.any()))
        n = p.shape[1]
        if n > 1:
            cx = p[0] + self.COLLISION_OFFSET * np.cos(p[2])
            cy = p[1] + self.COLLISION_OFFSET * np.sin(p[2])
            if self._pairs is None:  # N is fixed: the pair indices are built once
                self._pairs = np.triu_indices(n, k=1)
            i, j = self._pairs
            close = np.hypot(cx[i] - cx[j], cy[i] - cy[j]) < self.COLLISION_DIAMETER
            self._count("robots_too_close", int(close.sum()))
        self._count("exceeded_actuator_limits", int(self._exceeds_wheel_limit(self._velocities)))

    # ---------------------------------------------------------------- verdict
    def validation_report(self) -> dict:
        """The validation tallies of the run so far, as plain JSON types.

        Returns
        -------
        dict
            ``n_robots``, ``iterations``, ``duration_s`` (iterations * TIME_STEP),
            ``verdict`` (``"ok"``, ``"warnings"`` or ``"errors"``), ``errors``
            (counts ``robots_too_close`` per pair and step,
            ``robots_outside_boundaries`` and ``exceeded_actuator_limits`` per
            step), ``actuator_limit_fraction``, ``first_error_step`` (step of
            the first count, or None), ``wall_time_s`` (first validated step to
            the end of the last), ``step_compute_s`` (``median``, ``p99``,
            ``max`` of the script's time between steps, pacing excluded; None
            before two steps), ``startup`` (steps, wall time, robots placed
            directly), ``rps`` (``"local-shim"``) and ``rps_version``.
        """
        it = self._iterations
        errors = dict(self._errors)
        if errors["robots_too_close"] or errors["robots_outside_boundaries"]:
            verdict = "errors"
        elif errors["exceeded_actuator_limits"]:
            verdict = "warnings"
        else:
            verdict = "ok"
        if self._compute_s:
            c = np.asarray(self._compute_s)
            compute = {"median": float(np.median(c)), "p99": float(np.percentile(c, 99)), "max": float(c.max())}
        else:
            compute = {"median": None, "p99": None, "max": None}
        wall = 0.0
        if self._first_step_t is not None and self._last_step_end is not None:
            wall = self._last_step_end - self._first_step_t
        return {
            "n_robots": self.number_of_robots,
            "iterations": it,
            "duration_s": it * self.TIME_STEP,
            "verdict": verdict,
            "errors": errors,
            "actuator_limit_fraction": errors["exceeded_actuator_limits"] / it if it else 0.0,
            "first_error_step": dict(self._first_error),
            "wall_time_s": wall,
            "step_compute_s": compute,
            "startup": {
                "steps": self._startup_steps,
                "wall_time_s": self._startup_wall_s,
                "robots_placed_directly": list(self._startup_placed),
            },
            "sim_in_real_time": self.sim_in_real_time,
            "show_figure": self.show_figure,
            "rps": "local-shim",
            "rps_version": _version(),
        }

    def validation_report_json(self) -> str:
        """:meth:`validation_report` as indented JSON text."""
        return json.dumps(self.validation_report(), indent=2) + "\n"

    def debug(self) -> None:
        """Print the testbed's verdict on the run (duration, then the verdict lines); tallies are unchanged.

        Also finishes a video being recorded (``RPS_VIDEO``) and writes the
        report to ``RPS_REPORT`` when set.
        """
        report = self.validation_report()
        e = report["errors"]
        print("##### DEBUG OUTPUT #####")
        print(
            "Your simulation will take approximately {0} real seconds when deployed on the Robotarium. \n".format(
                math.ceil(report["duration_s"])
            )
        )
        actuator_line = "{0} steps ({1:.2f}% of {2}) had velocity commands over the actuator limits.".format(
            e["exceeded_actuator_limits"], 100.0 * report["actuator_limit_fraction"], report["iterations"]
        )
        if report["verdict"] == "ok":
            print("No errors or warnings in your simulation!  Your script will run on the Robotarium!")
        elif report["verdict"] == "warnings":
            print("No hard errors detected, your script will run on the Robotarium!")
            print("\tWarning: " + actuator_line + " They were clipped at the wheels.")
        else:
            print("Errors detected, your script will NOT run on the Robotarium!")
            if e["robots_too_close"]:
                print("\tSimulation had {0} times robots were too close (collisions).".format(e["robots_too_close"]))
            if e["robots_outside_boundaries"]:
                print(
                    "\tSimulation had {0} steps with robots outside the boundaries.".format(e["robots_outside_boundaries"])
                )
            if e["exceeded_actuator_limits"]:
                print("\tWarning: " + actuator_line)
        if self._figure is not None:
            self._figure.close_video()
        path = self._settings.report
        if path is not None:
            write_report_file(path, json.dumps(report, indent=2) + "\n")

    def call_at_scripts_end(self) -> None:
        """V1 name of :meth:`debug` (warns once)."""
        from rps.compat import warn_legacy

        warn_legacy("call_at_scripts_end")
        self.debug()


Robotarium.__init__.__signature__ = inspect.Signature(
    [inspect.Parameter("self", inspect.Parameter.POSITIONAL_OR_KEYWORD)]
    + [inspect.Parameter(name, inspect.Parameter.POSITIONAL_OR_KEYWORD, default=d) for name, d in _PARAMETERS]
)
