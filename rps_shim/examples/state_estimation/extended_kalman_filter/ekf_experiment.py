"""EKF experiment: one robot drives a rectangle; an extended Kalman filter tracks it from encoders, gyro and GPS fixes.

Two :class:`~rps.examples.state_estimation.extended_kalman_filter.uni_ekf.UnicycleEKF`
filters start at the true pose:

* **encoders only**: each step predicts with the speeds the wheel encoders
  measured (``v = r (w_R + w_L) / 2``, ``w = r (w_R - w_L) / b``), so its
  error grows without bound;
* **encoders + gyro + GPS**: the same prediction, then the gyro's yaw rate
  corrects the heading every step, and a noisy position fix (a simulated GPS:
  the true position plus noise from ``np.random``) arrives every
  ``--gps-interval`` seconds.

The noise given to the filters follows the simulator's: encoder counts have
about ``ENCODER_NOISE_STD`` of noise per step, so a wheel speed has
``ENCODER_NOISE_STD * 2 pi / (counts per wheel turn) / TIME_STEP`` rad/s, and
the gyro's turn over a step ``GYRO_NOISE_STDS[2] * TIME_STEP`` rad.
Both filters' tracks are drawn on the simulator's figure; at the end the
script prints each filter's RMS position and heading errors.

Run::

    python -m rps.examples.state_estimation.extended_kalman_filter.ekf_experiment [--cycles 1]
        [--no-gyro] [--gps-interval 3.0]

``RESILIENT_DURATION_S`` caps the run (default 120 s).
"""

from __future__ import annotations

import argparse

import numpy as np
import rps.robotarium as robotarium
from rps.examples._common import iterations, limit_wheel_speeds
from rps.examples.state_estimation.extended_kalman_filter.uni_ekf import UnicycleEKF, wrap_angle
from rps.utilities.controllers import create_pose_controller_hybrid
from rps.utilities.misc import create_at_pose

__all__ = ["CORNERS", "GPS_STD_M", "PROCESS_NOISE", "DURATION_S", "encoder_speeds", "main"]

#: Corners of the rectangle ``[x; y; theta]`` (m, m, rad), shape (3, 4), visited in turn.
CORNERS = np.array([[-1.0, 1.0, 1.0, -1.0], [-0.6, -0.6, 0.6, 0.6], [0.0, np.pi / 2, np.pi, -np.pi / 2]])
#: Standard deviation of a GPS fix, per axis (m).
GPS_STD_M = 0.02
#: Process noise covariance per second of the filters, shape (3, 3).
PROCESS_NOISE = np.diag([1e-4, 1e-4, 1e-4])
#: Longest time allowed (s).
DURATION_S = 120.0


def encoder_speeds(delta_counts: np.ndarray, counts_per_wheel_turn: float, wheel_radius: float,
                   base_length: float, dt: float) -> tuple[float, float]:
    """Linear (m/s) and angular (rad/s) velocity of a robot from its ``[left, right]`` count changes over ``dt`` (s)."""
    left, right = np.asarray(delta_counts, dtype=float).reshape(2) * (2.0 * np.pi / counts_per_wheel_turn) / dt
    return wheel_radius * (right + left) / 2.0, wheel_radius * (right - left) / base_length


def _parse(argv: list[str] | None) -> argparse.Namespace:
    p = argparse.ArgumentParser(description="EKF on encoders, gyro and GPS fixes, against encoders alone")
    p.add_argument("--cycles", type=int, default=1, help="times round the rectangle (default 1)")
    p.add_argument("--no-gyro", action="store_true", help="no gyro updates")
    p.add_argument("--gps-interval", type=float, default=3.0, help="seconds between GPS fixes (0: none)")
    args = p.parse_args(argv)
    if args.cycles < 1:
        p.error("--cycles: expected at least 1")
    if args.gps_interval < 0:
        p.error("--gps-interval: expected 0 or more seconds")
    return args


def main(argv: list[str] | None = None) -> None:
    """Run the experiment (``argv``: the command-line arguments, default ``sys.argv[1:]``)."""
    args = _parse(argv)
    start = CORNERS[:, [3]].copy()
    start[2] = 0.0
    r = robotarium.Robotarium(number_of_robots=1, show_figure=True, initial_conditions=start, sim_in_real_time=True)
    controller = create_pose_controller_hybrid()
    at_pose = create_at_pose(position_error=0.05, rotation_error=0.2)
    dt = r.TIME_STEP
    counts_per_turn = r.ENCODER_COUNTS_PER_REVOLUTION * r.MOTOR_GEAR_RATIO
    wheel_speed_var = (r.ENCODER_NOISE_STD * 2.0 * np.pi / counts_per_turn / dt) ** 2
    gyro_turn_var = (r.GYRO_NOISE_STDS[2] * dt) ** 2

    x = r.get_poses()
    filters = {name: UnicycleEKF(initial_state=x[:, 0], initial_covariance=np.zeros((3, 3)), b=r.BASE_LENGTH,
                                 r=r.WHEEL_RADIUS, M=wheel_speed_var * np.eye(2), Q=PROCESS_NOISE)
               for name in ("encoders only", "encoders + gyro + GPS")}
    pure, ekf = filters.values()
    ax = r._axes_handle
    tracks = {name: ax.plot([], [], style, linewidth=1.5, label=name)[0]
              for name, style in zip(filters, ("m--", "r-"), strict=True)}
    ax.legend(loc="upper left", fontsize=8)
    history: dict[str, list[np.ndarray]] = {name: [] for name in filters}
    trails: dict[str, tuple[list[float], list[float]]] = {name: ([], []) for name in filters}
    truth: list[np.ndarray] = []
    encoders = r.get_encoders()
    next_fix = args.gps_interval
    t = 0.0
    corners = [CORNERS[:, [k % 4]] for k in range(4 * args.cycles)]
    r.step()

    for _ in range(iterations(DURATION_S)):
        x = r.get_poses()
        t += dt
        now = r.get_encoders()
        v, w = encoder_speeds(now[:, 0] - encoders[:, 0], counts_per_turn, r.WHEEL_RADIUS, r.BASE_LENGTH, dt)
        encoders = now
        for f in filters.values():
            f.predict(v, w, dt)
        if not args.no_gyro:
            ekf.update_gyro(r.get_gyros()[2, 0], dt, gyro_turn_var)
        if args.gps_interval > 0 and t >= next_fix:
            fix = x[:2, 0] + GPS_STD_M * np.random.randn(2)
            ekf.update_gps(fix, GPS_STD_M**2 * np.eye(2))
            next_fix += args.gps_interval
        truth.append(x[:, 0].copy())
        for name, f in filters.items():
            history[name].append(f.state.copy())
            xs, ys = trails[name]
            xs.append(f.state[0])
            ys.append(f.state[1])
            tracks[name].set_data(xs, ys)

        while corners and at_pose(x, corners[0])[0]:
            corners.pop(0)
        if not corners:
            r.step()
            break
        dxu = controller(x, corners[0])
        r.set_velocities(np.arange(1), limit_wheel_speeds(dxu, r.WHEEL_RADIUS, r.BASE_LENGTH, r.MAX_WHEEL_VELOCITY))
        r.step()

    gt = np.array(truth)
    for name in filters:
        est = np.array(history[name])
        pos = np.sqrt(np.mean(np.sum((est[:, :2] - gt[:, :2]) ** 2, axis=1)))
        ang = np.sqrt(np.mean(wrap_angle(est[:, 2] - gt[:, 2]) ** 2))
        print(f"RMS error, {name}: position {pos:.4f} m, heading {ang:.4f} rad")
    r.debug()


if __name__ == "__main__":
    main()
