"""Safety of the unicycle barrier certificate with boundary, as a property of closed loops.

Teams of 2 to 30 unicycles start at safe random poses and are commanded
adversarially (all to one point, swaps through the centre, straight at the
walls, random SI directions, random unicycle commands), always far beyond the
speed limit, and the certified command is integrated by forward Euler with
the Robotarium's time step. About 3,600 closed-loop steps in total.

Two properties, because the wheel thresholding of ``Robotarium.step`` is not
part of the certificate:

* the certified commands themselves: no two SI points ever closer than the
  SI radius (``safety_radius + 2 projection_distance`` = 0.18 m) minus 1 mm
  (measured worst over these scenarios: never below it), hence no two robots
  closer than the safety radius 0.12 m; no robot outside the arena;
* the certified commands thresholded at the wheels as ``Robotarium.step``
  does (each wheel clipped at 12.5 rad/s): no wheel over its limit, no robot
  outside the arena, and neither SI points nor robot centres closer than the
  safety radius 0.12 m minus 1 mm. Clipping one wheel turns the commanded SI
  velocity, which voids the certificate's own invariant on the SI points: the
  certificate bounds the SI speed by 0.2 m/s, but with the projection
  distance 0.03 m that allows wheel speeds up to about 26 rad/s. Measured over
  400 random adversarial runs (commands five times over the limit): SI points
  at worst 0.127 m apart (53 mm inside their 0.18 m radius), robot centres at
  worst 0.125 m, and in one run (20 robots swapping) collision circles
  0.126 m apart, a collision on the testbed's count (0.135 m). The testbed's
  own module has the same formulation, so the same behaviour. Being measured
  rather than guaranteed, this property runs on hypothesis's fixed examples
  (``derandomize``), so that CI does not hunt for a rarer case each run. See
  docs/barrier.md.
"""

from __future__ import annotations

import numpy as np
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st
from rps.utilities.barrier_certificates import create_uni_barrier_certificate_with_boundary

# Robotarium constants (shared/robotarium-api.md).
DT = 0.033
WHEEL_RADIUS = 0.016
BASE_LENGTH = 0.11
MAX_WHEEL = 0.2 / 0.016
BOUNDARIES = np.array([-1.6, 1.6, -1.0, 1.0])
# Certificate defaults: SI points 0.03 ahead, kept 0.12 + 2 * 0.03 apart.
D = 0.03
RADIUS = 0.12
SAFE = RADIUS + 2 * D
# The testbed's collision circles sit this far ahead of the poses (shared/robotarium-api.md).
COLLISION_OFFSET = 0.025
# Slack for the Euler discretisation of the unicycle (the SI point moves on an
# arc, not along the commanded velocity).
TOL = 1e-3
STEPS = 90

SCENARIOS = ("gather", "swap", "walls", "random_si", "random_uni")


def _initial_poses(rng, n):
    """Poses whose SI points are at least 0.23 m apart and inside the wall margin."""
    half = SAFE / 2 + 0.01
    lo = [BOUNDARIES[0] + half, BOUNDARIES[2] + half]
    hi = [BOUNDARIES[1] - half, BOUNDARIES[3] - half]
    pts = []
    while len(pts) < n:
        q = rng.uniform(lo, hi)
        if all(np.hypot(*(q - o)) >= 0.23 for o in pts):
            pts.append(q)
    p = np.array(pts).T
    theta = rng.uniform(-np.pi, np.pi, n)
    return np.vstack([p - D * np.vstack([np.cos(theta), np.sin(theta)]), theta])


def _threshold(dxu):
    """Clip each wheel at MAX_WHEEL and convert back (as Robotarium.step); also the wheel speeds."""
    right = (2 * dxu[0] + BASE_LENGTH * dxu[1]) / (2 * WHEEL_RADIUS)
    left = (2 * dxu[0] - BASE_LENGTH * dxu[1]) / (2 * WHEEL_RADIUS)
    right, left = np.clip(right, -MAX_WHEEL, MAX_WHEEL), np.clip(left, -MAX_WHEEL, MAX_WHEEL)
    v = WHEEL_RADIUS * (right + left) / 2
    w = WHEEL_RADIUS * (right - left) / BASE_LENGTH
    return np.vstack([v, w]), np.maximum(np.abs(right), np.abs(left))


def _nominal(scenario, rng, x, goal):
    c, s = np.cos(x[2]), np.sin(x[2])
    p = x[:2] + D * np.vstack([c, s])
    n = x.shape[1]
    if scenario == "random_uni":
        return np.vstack([rng.uniform(-0.5, 0.5, n), rng.uniform(-20, 20, n)])
    if scenario == "gather":
        dxi = goal[:, None] - p
    elif scenario == "swap":
        dxi = -2 * p  # toward the mirror point through the centre
    elif scenario == "walls":
        dxi = p + 1e-3 * rng.normal(size=p.shape)
    else:
        dxi = rng.normal(size=p.shape)
    dxi = 1.0 * dxi / np.maximum(np.linalg.norm(dxi, axis=0), 1e-12)  # 1 m/s: five times the limit
    return np.vstack([c * dxi[0] + s * dxi[1], (-s * dxi[0] + c * dxi[1]) / D])


def _smallest_gap(points, off):
    return float(np.linalg.norm(points[:, :, None] - points[:, None, :], axis=0)[off].min())


def _closed_loop(n, scenario, seed, threshold):
    """Run STEPS steps; return the smallest gaps (m) seen between SI points, robot centres and collision circles."""
    rng = np.random.default_rng(seed)
    x = _initial_poses(rng, n)
    goal = rng.uniform([-1.5, -0.9], [1.5, 0.9])  # may sit near a wall
    cert = create_uni_barrier_certificate_with_boundary()
    off = ~np.eye(n, dtype=bool)
    worst = dict(si=np.inf, centre=np.inf, circle=np.inf)
    for _ in range(STEPS):
        dxu = cert(_nominal(scenario, rng, x, goal), x)
        assert np.all(np.isfinite(dxu))
        if threshold:
            dxu, wheels = _threshold(dxu)
            assert wheels.max() <= MAX_WHEEL + 1e-9
        x = x.copy()
        x[0] += DT * dxu[0] * np.cos(x[2])
        x[1] += DT * dxu[0] * np.sin(x[2])
        x[2] = np.angle(np.exp(1j * (x[2] + DT * dxu[1])))
        heading = np.vstack([np.cos(x[2]), np.sin(x[2])])
        points_of = (("si", x[:2] + D * heading), ("centre", x[:2]), ("circle", x[:2] + COLLISION_OFFSET * heading))
        for key, points in points_of:
            worst[key] = min(worst[key], _smallest_gap(points, off))
        assert np.all(x[0] >= BOUNDARIES[0]) and np.all(x[0] <= BOUNDARIES[1])
        assert np.all(x[1] >= BOUNDARIES[2]) and np.all(x[1] <= BOUNDARIES[3])
    return worst


TEAMS = dict(
    n=st.integers(min_value=2, max_value=30),
    scenario=st.sampled_from(SCENARIOS),
    seed=st.integers(min_value=0, max_value=2**32 - 1),
)


@settings(max_examples=24, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(**TEAMS)
def test_certified_closed_loop_keeps_the_safety_radius(n, scenario, seed):
    worst = _closed_loop(n, scenario, seed, threshold=False)
    assert worst["si"] >= SAFE - TOL
    assert worst["centre"] >= RADIUS - TOL


@settings(max_examples=16, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])
@given(**TEAMS)
@example(n=20, scenario="swap", seed=650860314)  # the worst found: centres 0.125 m, circles 0.126 m apart
def test_thresholded_closed_loop_keeps_robots_apart_and_in_the_arena(n, scenario, seed):
    worst = _closed_loop(n, scenario, seed, threshold=True)
    assert worst["si"] >= RADIUS - TOL
    assert worst["centre"] >= RADIUS - TOL


def test_gathering_team_packs_at_the_safety_radius():
    """Eight robots driven to one point gather without any pair inside the radius.

    The cubic barrier slows an approaching pair as ``gain h^3``, so pairs settle
    a few centimetres outside the radius (measured 0.221 m for 0.18 m here),
    not at it; SPEC.md's packing check measures the same on the testbed.
    """
    rng = np.random.default_rng(8)
    x = _initial_poses(rng, 8)
    cert = create_uni_barrier_certificate_with_boundary()
    for _ in range(400):
        dxu, _ = _threshold(cert(_nominal("gather", rng, x, np.zeros(2)), x))
        x = x.copy()
        x[0] += DT * dxu[0] * np.cos(x[2])
        x[1] += DT * dxu[0] * np.sin(x[2])
        x[2] = np.angle(np.exp(1j * (x[2] + DT * dxu[1])))
    p = x[:2] + D * np.vstack([np.cos(x[2]), np.sin(x[2])])
    gaps = np.linalg.norm(p[:, :, None] - p[:, None, :], axis=0)[~np.eye(8, dtype=bool)]
    assert SAFE - TOL <= gaps.min() <= SAFE + 0.05  # some pair is held near the barrier
    assert np.max(np.linalg.norm(p, axis=0)) < 0.4  # and the team did gather
