"""The DoA evidence's implementations give the same bits: numpy's stacked and subset searches, the compiled rows.

The compiled rows come in two forms, numba's just-in-time function and the same
function built ahead of time (:mod:`resilient.simulation.doa_ahead`); each test
of the compiled rows runs on both.

Recorded steps (``data/doa_steps.npz``): the inputs of ``doa_evidence`` at steps of a batched
``simulate`` (N = 8, 12 runs and N = 24, 4 runs; mixed deception / DoS / hybrid attacks, our
defence) and of the script loop (``Team``, N = 8), with the evidence and shifts the code before
the speed work (1b4a665) returned.
"""

from __future__ import annotations

import dataclasses
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from resilient.method.detection import config as detection_config
from resilient.method.detection import doa
from resilient.method.model import LTIModel
from resilient.simulation import compiled_rows, doa_ahead, kernels

DATA = Path(__file__).with_name("data") / "doa_steps.npz"
CFG = detection_config.DetectionConfig()
HAVE_NUMBA = kernels.numba_available()
#: The compiled rows, as simulate() passes them (None without numba: those tests are skipped).
NUMBA = kernels.doa_rows("numba") if HAVE_NUMBA else None
needs_numba = pytest.mark.skipif(not HAVE_NUMBA, reason="numba not installed (the 'fast' extra)")


@pytest.fixture(params=["jit", "ahead"])
def compiled(request):
    """The compiled rows: numba's just-in-time function, or the module built ahead of time."""
    if request.param == "jit":
        return NUMBA
    fn = doa_ahead.load(request.getfixturevalue("ahead_folder"))
    assert fn is not None
    return compiled_rows.rows_of(fn)


def _recorded():
    d = np.load(DATA)
    k = 0
    while f"c{k}_claimed" in d:
        p = f"c{k}_"
        los, floor = d[p + "scalars"]
        args = (d[p + "bearings"], d[p + "claimed"], d[p + "adjacency"], d[p + "shift_prev"])
        kw = dict(ranges=d[p + "ranges"], range_log_sigma=float(los), range_floor_m=float(floor),
                  directions=(d[p + "cos"], d[p + "sin"]), claim_var=d[p + "claim_var"])
        yield args, kw, (d[p + "g"], d[p + "shift"])
        k += 1


def _same(a, b):
    return np.array_equal(a[0], b[0]) and np.array_equal(a[1], b[1])


def _variants(args, kw):
    """The recorded call and its variants: legacy model, no range, no previous shift, no variances."""
    yield CFG, args, kw
    yield dataclasses.replace(CFG, doa_model="legacy"), args, kw
    yield CFG, args, {k: v for k, v in kw.items() if k not in ("ranges", "range_log_sigma", "range_floor_m")}
    yield CFG, args[:3] + (None,), kw
    yield CFG, args, {k: v for k, v in kw.items() if k not in ("claim_var", "directions")}
    yield dataclasses.replace(CFG, doa_min_separation_m=0.1, doa_iterations=3), args, kw
    yield dataclasses.replace(CFG, doa_iterations=0), args, kw


def test_numpy_reproduces_the_recorded_steps_bit_for_bit():
    calls = list(_recorded())
    assert len(calls) >= 6
    for args, kw, want in calls:
        got = doa.doa_evidence(CFG, *args, **kw)
        assert _same(got, want)
    assert sum(int((w[0] > 0).sum()) for _, _, w in calls) > 50  # the full search (liars) is exercised


@pytest.mark.parametrize("stacked", [0, 256, 10**9])
def test_stacked_and_subset_searches_give_the_same_bits(monkeypatch, stacked):
    # DOA_STACKED_ELEMENTS picks the search per block: 0 = always the subset search, 10^9 = always stacked.
    ref = [doa.doa_evidence(cfg, *a, **kw) for args, kw, _ in _recorded()
           for cfg, a, kw in _variants(args, kw)]
    monkeypatch.setattr(doa, "DOA_STACKED_ELEMENTS", stacked)
    got = [doa.doa_evidence(cfg, *a, **kw) for args, kw, _ in _recorded()
           for cfg, a, kw in _variants(args, kw)]
    assert all(_same(x, y) for x, y in zip(got, ref, strict=True))


@needs_numba
def test_numba_matches_numpy_on_recorded_steps_and_their_variants(compiled):
    n = 0
    for args, kw, want in _recorded():
        assert _same(doa.doa_evidence(CFG, *args, **kw, rows=compiled), want)
        for cfg, a, k in _variants(args, kw):
            assert _same(doa.doa_evidence(cfg, *a, **k, rows=compiled), doa.doa_evidence(cfg, *a, **k))
            n += 1
    assert n >= 40


def _random_step(rng, b, n, liars):
    x = rng.uniform(-0.5, 0.5, (b, n, 2)) * rng.choice([0.1, 1.0])
    d = x[:, None, :, :] - x[:, :, None, :]
    beta = np.arctan2(d[..., 1], d[..., 0]) + rng.normal(0, 0.1, (b, n, n))
    var = doa.claim_variance(LTIModel.robotarium()).of(rng.integers(0, 40, (b, n)))
    claimed = x + rng.normal(0, 1.0, x.shape) * np.sqrt(var)[..., None]
    claimed[:, :liars] += rng.normal(0, 0.3, (b, liars, 2))
    adj = ~np.eye(n, dtype=bool) & (rng.random((b, n, n)) < 0.8)
    dist = np.linalg.norm(d, axis=-1)
    ranges = np.where(rng.random((b, n, n)) < 0.9, dist * np.exp(rng.normal(0, 0.3, (b, n, n))), 0.0)
    prev = np.where(rng.random((b, n, 1)) < 0.4, rng.normal(0, 0.2, (b, n, 2)), 0.0)
    return beta, claimed, adj, ranges, var, prev


@needs_numba
@pytest.mark.parametrize("n", [2, 5, 8, 13, 24])
def test_numba_matches_numpy_on_random_steps(n, compiled):
    rng = np.random.default_rng(n)
    for trial in range(6):
        beta, claimed, adj, ranges, var, prev = _random_step(rng, 5, n, liars=int(rng.integers(0, n // 2 + 1)))
        cfg = dataclasses.replace(CFG, doa_model=("isolation", "legacy")[trial % 2], doa_iterations=trial % 4)
        kw = dict(ranges=ranges, claim_var=var) if trial % 3 else dict(claim_var=var)
        want = doa.doa_evidence(cfg, beta, claimed, adj, prev if trial % 2 else None, **kw)
        got = doa.doa_evidence(cfg, beta, claimed, adj, prev if trial % 2 else None, **kw, rows=compiled)
        assert _same(got, want)


@needs_numba
def test_numba_matches_numpy_with_non_finite_inputs(compiled):
    # numpy's minimum / maximum propagate NaN: a NaN direction or an infinite range on a few pairs
    # gives the same numbers (NaN where numpy has NaN) from both kernels.
    for k, (args, kw, _) in enumerate(_recorded()):
        rng = np.random.default_rng(k)
        cos, sin = (np.array(v) for v in kw["directions"])
        rr = np.array(kw["ranges"])
        cos.reshape(-1)[rng.integers(0, cos.size, 3)] = np.nan
        rr.reshape(-1)[rng.integers(0, rr.size, 3)] = np.inf
        kw2 = dict(kw, directions=(cos, sin), ranges=rr)
        with np.errstate(all="ignore"):
            x = doa.doa_evidence(CFG, *args, **kw2)
            y = doa.doa_evidence(CFG, *args, **kw2, rows=compiled)
        assert np.array_equal(x[0], y[0], equal_nan=True) and np.array_equal(x[1], y[1], equal_nan=True)


def _numpy_sum_model(row):
    # numpy's float64 add.reduce over a contiguous row, as measured: +0.0 plus the pairwise sum
    # (one running sum from -0.0 below 8 terms, 8 accumulators up to 128, halves beyond).
    def pw(a):
        m = len(a)
        if m < 8:
            r = -0.0
            for v in a:
                r += v
            return r
        if m <= 128:
            acc = list(a[:8])
            i = 8
            while i < m - m % 8:
                for j in range(8):
                    acc[j] += a[i + j]
                i += 8
            r = ((acc[0] + acc[1]) + (acc[2] + acc[3])) + ((acc[4] + acc[5]) + (acc[6] + acc[7]))
            for v in a[i:]:
                r += v
            return r
        h = m // 2
        h -= h % 8
        return pw(a[:h]) + pw(a[h:])

    return 0.0 + pw([float(v) for v in row])


def _rows(rng, n, count):
    x = rng.standard_normal((count, n)) * 10.0 ** rng.integers(-12, 12, (count, n))
    x[rng.random(x.shape) < 0.15] = 0.0
    x[rng.random(x.shape) < 0.05] = -0.0
    x[: count // 10] = rng.choice([0.0, -0.0], (count // 10, n))  # rows of signed zeros only
    return x


def _bits(v):
    return np.float64(v).tobytes()


def test_the_summation_model_is_numpys_for_every_length():
    rng = np.random.default_rng(0)
    for n in list(range(1, 65)) + [127, 128, 129, 136, 300]:
        x = _rows(rng, n, 40)
        s = x.sum(-1)
        assert all(_bits(_numpy_sum_model(x[k])) == _bits(s[k]) for k in range(len(x))), n


@needs_numba
def test_compiled_row_sum_is_numpys_bit_for_bit_for_every_length():
    from resilient.simulation.doa_numba import row_sum

    rng = np.random.default_rng(1)
    for n in list(range(1, 65)) + [127, 128, 129, 136, 300, 1000, 4099]:
        x = _rows(rng, n, 60)
        s = x.sum(-1)
        assert all(_bits(row_sum(np.ascontiguousarray(x[k]))) == _bits(s[k]) for k in range(len(x))), n


@needs_numba
def test_the_fits_vectorised_row_sums_are_numpys_bit_for_bit_for_every_length():
    # The fit's and the cost's sums hold a block's eight accumulators as one array (a vector add);
    # the rows sit in a wider buffer, as in the kernel.
    from resilient.simulation.doa_numba import _row_sums

    rng = np.random.default_rng(3)
    for n in list(range(1, 65)) + [127, 128, 129, 136, 300]:
        x = _rows(rng, n, 60)
        buf = np.full((60, n + 5), np.nan)
        buf[:, :n] = x
        out = np.empty(60)
        _row_sums(buf, 60, n, np.empty((60, 8)), out)
        s = x.sum(-1)
        assert all(_bits(out[k]) == _bits(s[k]) for k in range(len(x))), n


def test_negative_control_a_reassociated_sum_differs():
    # The comparisons above can fail: a left-to-right sum (what a naive loop or a reassociating
    # compiler gives) differs from numpy's in the last bits on many rows of 9 or more terms.
    rng = np.random.default_rng(2)
    x = rng.standard_normal((200, 24)) * 10.0 ** rng.integers(-6, 6, (200, 24))
    s = x.sum(-1)
    left = [_bits(float(np.cumsum(r)[-1])) for r in x]
    assert sum(a != _bits(b) for a, b in zip(left, s, strict=True)) > 20


@needs_numba
def test_negative_control_a_compiled_left_to_right_sum_is_caught():
    # The same comparison on a compiled sum in the naive order (one accumulator) fails on many rows.
    from numba import njit

    @njit
    def left_sum(a):
        r = 0.0
        for v in a:
            r += v
        return r

    rng = np.random.default_rng(3)
    x = rng.standard_normal((200, 24)) * 10.0 ** rng.integers(-6, 6, (200, 24))
    s = x.sum(-1)
    assert sum(_bits(left_sum(x[k])) != _bits(s[k]) for k in range(len(x))) > 20


def test_negative_control_the_evidence_sees_one_ulp():
    # Bit-for-bit agreement means something here: one ulp more on every direction changes the evidence.
    args, kw, want = next(iter(_recorded()))
    tx, ty = kw["directions"]
    changed = dict(kw, directions=(tx * (1.0 + 2.0**-52), ty))
    got = doa.doa_evidence(CFG, *args, **changed)
    assert not np.array_equal(got[0], want[0])
    np.testing.assert_allclose(got[0], want[0], rtol=1e-6, atol=1e-6)


def test_kernel_choice(monkeypatch):
    monkeypatch.setenv("RESILIENT_KERNEL", "numpy")
    assert kernels.doa_kernel() == "numpy"
    monkeypatch.setenv("RESILIENT_KERNEL", "auto")
    assert kernels.doa_kernel() == ("numba" if HAVE_NUMBA else "numpy")
    monkeypatch.setenv("RESILIENT_KERNEL", "fortran")
    with pytest.raises(ValueError, match="RESILIENT_KERNEL"):
        kernels.doa_kernel()
    with pytest.raises(ValueError, match="kernel"):
        kernels.doa_rows("fortran")
    assert kernels.doa_rows("numpy") is None  # the method's own search
    if not HAVE_NUMBA:
        monkeypatch.setenv("RESILIENT_KERNEL", "numba")
        with pytest.raises(ValueError, match="not installed"):
            kernels.doa_kernel()


def test_asking_for_numba_without_it_names_the_argument(monkeypatch):
    monkeypatch.setattr(kernels, "numba_available", lambda: False)
    with pytest.raises(ValueError, match="kernel: 'numba' needs numba"):
        kernels.doa_rows("numba")
    assert kernels.doa_rows("auto") is None  # auto falls back to numpy


def test_a_single_team_never_imports_numba():
    # A script's step (one team, claimed (N, 2)) stays on numpy even when numba is asked for.
    code = (
        "import sys, numpy as np\n"
        "from resilient.method.detection import config as dn, doa\n"
        "d = np.load(sys.argv[1])\n"
        "assert d['c6_claimed'].shape == (8, 2)\n"
        "kw = dict(ranges=d['c6_ranges'], directions=(d['c6_cos'], d['c6_sin']), claim_var=d['c6_claim_var'],\n"
        "          range_log_sigma=float(d['c6_scalars'][0]), range_floor_m=float(d['c6_scalars'][1]))\n"
        "g, s = doa.doa_evidence(dn.DetectionConfig(), d['c6_bearings'], d['c6_claimed'], d['c6_adjacency'],\n"
        "                        d['c6_shift_prev'], **kw)\n"
        "assert np.array_equal(g, d['c6_g']) and np.array_equal(s, d['c6_shift'])\n"
        "assert 'numba' not in sys.modules, 'numba imported'\n"
    )
    env = dict(os.environ, RESILIENT_KERNEL="numba")
    res = subprocess.run([sys.executable, "-c", code, str(DATA)], env=env, capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stderr
