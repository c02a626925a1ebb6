"""Vectorised rps utilities against one-robot-at-a-time references of the official V2's documented rules.

Random configurations, many steps: the hybrid controller's phases and kept
state, the backwards map's branches, and the sensors' geometry (segments and
circles, from the poses moved by the centre offset).
"""

import math

import numpy as np
import pytest
from rps.utilities import _range_sensors as RS
from rps.utilities import controllers as C
from rps.utilities import sensors as S
from rps.utilities import transformations as T


def wrap(a):
    return math.atan2(math.sin(a), math.cos(a))


class HybridReference:
    """The hybrid rule per robot: approach / rotate (2 e) / stop, flags kept per N."""

    def __init__(self, gain=0.8, w=math.pi, vmax=0.15, pe=0.03, eps=0.01, re=0.05):
        self.gain, self.w, self.vmax, self.pe, self.eps, self.re = gain, w, vmax, pe, eps, re
        self.flags = []

    def __call__(self, x, p):
        n = x.shape[1]
        if len(self.flags) != n:
            self.flags = [1] * n
        out = np.zeros((2, n))
        for i in range(n):
            ex, ey = p[0, i] - x[0, i], p[1, i] - x[1, i]
            d = math.hypot(ex, ey)
            e = wrap(p[2, i] - x[2, i])
            if self.flags[i] and d > self.pe - self.eps:
                if d > self.vmax:
                    ex, ey = self.vmax * ex / d, self.vmax * ey / d
                c, s = math.cos(x[2, i]), math.sin(x[2, i])
                along, across = c * ex + s * ey, -s * ex + c * ey
                out[:, i] = self.gain * along, self.w * math.atan2(across, along) / (math.pi / 2)
            elif abs(e) > self.re:
                self.flags[i] = 1 if d > self.pe else 0
                out[:, i] = 0.0, 2 * e
        return out


@pytest.mark.parametrize("seed", range(3))
def test_hybrid_matches_reference_over_a_run(seed):
    g = np.random.default_rng(seed)
    n = 7
    x = np.vstack((g.uniform(-1, 1, (2, n)), g.uniform(-np.pi, np.pi, n)))
    goal = x + np.vstack((g.normal(size=(2, n)) * g.choice([0.01, 0.03, 0.5], n), g.normal(size=n)))
    ours, ref = C.create_pose_controller_hybrid(), HybridReference()
    for step in range(300):
        if step % 50 == 25:  # one-robot calls in between, as the official start-up makes
            np.testing.assert_allclose(ours(x[:, :1], goal[:, :1]), ref(x[:, :1], goal[:, :1]), atol=1e-9)
        dxu = ours(x, goal)
        np.testing.assert_allclose(dxu, ref(x, goal), atol=1e-9, rtol=0)
        x = x + 0.033 * np.vstack((dxu[0] * np.cos(x[2]), dxu[0] * np.sin(x[2]), dxu[1]))
        x[2] = np.arctan2(np.sin(x[2]), np.cos(x[2]))


def test_backwards_map_matches_reference():
    g = np.random.default_rng(1)
    n = 200
    x = np.vstack((np.zeros((2, n)), g.uniform(-7, 7, n)))
    dxi = g.normal(size=(2, n))
    f = T.create_si_to_uni_dynamics_with_backwards_motion(linear_velocity_gain=1.7, angular_velocity_limit=2.0)
    ours = f(dxi, x)
    for i in range(n):
        off = wrap(math.atan2(dxi[1, i], dxi[0, i]) - x[2, i])
        fwd = -math.pi / 2 < off < math.pi / 2
        h = x[2, i] if fwd else wrap(x[2, i] + math.pi)
        v = 1.7 * (math.cos(h) * dxi[0, i] + math.sin(h) * dxi[1, i])
        w = 2.0 * math.atan2(-math.sin(h) * dxi[0, i] + math.cos(h) * dxi[1, i], v) / (math.pi / 2)
        np.testing.assert_allclose(ours[:, i], [v if fwd else -v, w], atol=1e-9)


ORIENT = np.array(
    [[-0.04, 0, 0.04, 0.05, 0.04, 0, -0.04], [0.04, 0.06, 0.05, 0, -0.05, -0.06, -0.04],
     [np.pi, np.pi / 2, np.pi / 4, 0, -np.pi / 4, -np.pi / 2, -np.pi]]
)


def ray_reference(x, segments, diameter, offset, rng):
    """Noise-free distances, one ray at a time (``rng`` where nothing is hit)."""
    x = x.copy()
    x[:2] += offset * np.vstack((np.cos(x[2]), np.sin(x[2])))
    n = x.shape[1]
    out = np.full((7, n), rng)
    for i in range(n):
        c, s = math.cos(x[2, i]), math.sin(x[2, i])
        for j in range(7):
            px = c * ORIENT[0, j] - s * ORIENT[1, j] + x[0, i]
            py = s * ORIENT[0, j] + c * ORIENT[1, j] + x[1, i]
            a = x[2, i] + ORIENT[2, j]
            rx, ry = rng * math.cos(a), rng * math.sin(a)
            best = rng
            for (ax, ay), (bx, by) in segments:
                ox, oy = bx - ax, by - ay
                cross = rx * oy - ry * ox
                if abs(cross) < 1e-10:
                    continue
                t = ((ax - px) * oy - (ay - py) * ox) / cross
                u = ((ax - px) * ry - (ay - py) * rx) / cross
                if 0 <= t <= 1 and 0 <= u <= 1:
                    best = min(best, t * math.hypot(rx, ry))
            length = math.hypot(rx, ry)
            for m in range(n):
                if m == i:
                    continue
                proj = ((x[0, m] - px) * rx + (x[1, m] - py) * ry) / length
                if 0 <= proj <= length:
                    perp = math.hypot(px + proj * rx / length - x[0, m], py + proj * ry / length - x[1, m])
                    if perp <= diameter / 2:
                        dist = proj - math.sqrt((diameter / 2) ** 2 - perp**2)
                        if dist >= 0:
                            best = min(best, dist)
            out[j, i] = best
    return out


@pytest.mark.parametrize("seed", range(4))
def test_sensor_geometry_matches_reference(seed):
    g = np.random.default_rng(seed)
    n = 12
    x = np.vstack((g.uniform(-0.6, 0.6, n), g.uniform(-0.4, 0.4, n), g.uniform(-np.pi, np.pi, n)))
    segments = g.uniform(-1.2, 1.2, (5, 2, 2))
    ours = RS.true_distances(x, segments, ORIENT, 1.2, (0.11, 0.01))
    np.testing.assert_allclose(ours, ray_reference(x, segments, 0.11, 0.01, 1.2), atol=1e-9, rtol=0)
    alone = RS.true_distances(x, segments, ORIENT, 1.2, None)
    np.testing.assert_allclose(alone, ray_reference(x, segments, 0.0, 0.0, 1.2), atol=1e-9, rtol=0)
    # Zero-noise readings are the distances where something is hit, -1 elsewhere.
    readings = S.simulate_distance_sensors(x, segments, ORIENT, 0.11, 0.01, 1.2, 0.0, 0.0, 0.0)
    np.testing.assert_allclose(readings, np.where(ours < 1.2, ours, -1.0), atol=1e-12)
