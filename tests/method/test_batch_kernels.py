"""The batched step's faster kernels give the plain formulas' numbers bit for bit (issue 14).

* the physical layer computed on the pairs in range only
  (``physical_measurements(within=...)``) against every pair computed;
* ``range_from_power`` on the measured entries only against the plain
  formula over every entry;
* the unicycle plant's batched wheel saturation and integration against
  the per-run formula (odd and even team sizes).
"""

from __future__ import annotations

import numpy as np
import pytest

from resilient.method import sensing
from resilient.method.network import disk_adjacency
from resilient.method.streams import Streams


def _positions(seed: int, B: int, N: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    x = rng.uniform(-1.5, 1.5, (B, N, 2)) * np.array([1.0, 0.6])
    x[0, 1] = x[0, 0]  # two robots on the same spot (atan2(0, 0) and d = 0)
    return x


def _streams(B: int) -> Streams:
    return Streams([np.random.default_rng(100 + b) for b in range(B)])


@pytest.mark.parametrize("seed, B, N, radius", [(0, 7, 8, 0.8), (1, 3, 24, 0.8), (2, 5, 12, 3.0), (3, 4, 6, 0.05)])
def test_pairs_in_range_have_the_full_layers_numbers(seed, B, N, radius):
    x = _positions(seed, B, N)
    within = disk_adjacency(x, radius)
    ch = sensing.ChannelConfig()
    full = sensing.physical_measurements(x, _streams(B), ch)
    part = sensing.physical_measurements(x, _streams(B), ch, within=within)
    off = ~within
    for name, none_value in (("bearings", 0.0), ("power", 0.0), ("cos", 1.0), ("sin", 0.0)):
        a, b = getattr(full, name), getattr(part, name)
        assert np.array_equal(a[within], b[within]), name  # bit for bit, not allclose
        assert np.all(b[off] == none_value), name  # no measurement, as the diagonal


def test_within_draws_the_same_numbers_and_the_next_step_agrees():
    B, N = 4, 8
    x = _positions(5, B, N)
    within = disk_adjacency(x, 0.8)
    s_full, s_part = _streams(B), _streams(B)
    for _ in range(20):  # across the streams' block refills
        a = sensing.physical_measurements(x, s_full)
        b = sensing.physical_measurements(x, s_part, within=within)
        assert np.array_equal(a.power[within], b.power[within])
        assert np.array_equal(a.cos[within], b.cos[within])


def test_within_single_run_and_bad_mask():
    x = _positions(6, 1, 8)[0]
    within = disk_adjacency(x, 0.8)
    a = sensing.physical_measurements(x, Streams(np.random.default_rng(1)))
    b = sensing.physical_measurements(x, Streams(np.random.default_rng(1)), within=within)
    assert np.array_equal(a.bearings[within], b.bearings[within])
    with pytest.raises(ValueError, match="within"):
        sensing.physical_measurements(x, Streams(np.random.default_rng(1)), within=within.astype(int))
    with pytest.raises(ValueError, match="within"):
        sensing.physical_measurements(x, Streams(np.random.default_rng(1)), within=within[:4])


def _range_plain(p: np.ndarray, ch: sensing.ChannelConfig) -> np.ndarray:
    """The path-loss inversion over every entry, as it was written before (zero where nothing was heard)."""
    heard = p > 0.0
    n = ch.path_loss_exponent
    ln_k = (ch.c0_dbm - 30.0) * np.log(10.0) / (10.0 * n) - np.log(ch.distance_scale)
    rho = np.log(np.where(heard, p, 1.0))
    rho *= -1.0 / n
    rho += ln_k
    np.exp(rho, out=rho)
    rho[~heard] = 0.0
    return rho


@pytest.mark.parametrize("seed", range(4))
def test_range_from_power_equals_the_plain_formula(seed):
    B, N = 5, 10
    x = _positions(seed, B, N)
    ch = sensing.ChannelConfig(shadowing_db=4.0 + seed)
    pm = sensing.physical_measurements(x, _streams(B), ch, within=disk_adjacency(x, 0.8))
    p = pm.power.copy()
    p[0, 2, 3] = -1.0  # not a measurement either
    assert np.array_equal(sensing.range_from_power(p, ch), _range_plain(p, ch))
    full = sensing.physical_measurements(x, _streams(B), ch).power
    assert np.array_equal(sensing.range_from_power(full, ch), _range_plain(full, ch))


@pytest.mark.parametrize("N", [5, 6])
def test_unicycle_plant_equals_the_certificate_run_by_run(N, monkeypatch):
    pytest.importorskip("rps")
    # The per-run certificate path (the sweep's default certifies the batch at once, its own
    # bits: tests/simulation/test_barrier_batched.py); what is checked here is the batched plant.
    monkeypatch.setenv("RESILIENT_BARRIER", "per-run")
    from rps.utilities.barrier_certificates import create_uni_barrier_certificate_with_boundary
    from rps.utilities.transformations import create_si_to_uni_mapping

    from resilient.simulation.batched import _Unicycle

    B, dt = 3, 0.033
    rng = np.random.default_rng(9)
    x0 = rng.uniform(-1.0, 1.0, (B, N, 2)) * np.array([1.2, 0.7])
    plant = _Unicycle(x0, dt)
    si_to_uni, _ = create_si_to_uni_mapping(projection_distance=plant.d)
    barriers = [create_uni_barrier_certificate_with_boundary() for _ in range(B)]  # one per run, as the plant
    R, L, wheel = plant._R, plant._L, plant._WHEEL
    poses = plant.poses.copy()
    for _ in range(15):
        u = rng.normal(0.0, 0.2, (B, N, 2))
        plant.advance(u)
        for b in range(B):  # the plain per-run formula
            pose = poses[b].T
            v, w = barriers[b](si_to_uni(u[b].T, pose), pose)
            wr = np.clip((2 * v + L * w) / (2 * R), -wheel, wheel)
            wl = np.clip((2 * v - L * w) / (2 * R), -wheel, wheel)
            v, w = R * (wr + wl) / 2, R * (wr - wl) / L
            th = pose[2]
            new = np.vstack([pose[0] + dt * v * np.cos(th), pose[1] + dt * v * np.sin(th), th + dt * w])
            new[2] = np.mod(new[2] + np.pi, 2 * np.pi) - np.pi
            poses[b] = new.T
        assert np.array_equal(plant.poses, poses)
