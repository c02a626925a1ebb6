"""The per-script Team gives the logs it gave before the speed work (golden arrays of seeded runs).

``data/team_golden.npz`` holds the logs of three seeded 8-robot runs of
:func:`resilient.simulation.plant.run_model_loop` (150 steps each). First captured at
commit 1e9333c, before ``Team.step`` and ``KalmanBank`` were made faster
(which left them unchanged); recaptured once, on purpose, when the DoA test
became the isolation model (only ``doa`` and the deception alarms moved).
A change that moves any number by more than 1e-12 fails here; a change
meant to move them recaptures with ``python tests/method/test_team_golden.py``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from resilient.method import scenarios, team_step
from resilient.method.constants import TIME_STEP
from resilient.simulation.plant import run_model_loop

GOLDEN = Path(__file__).parent / "data" / "team_golden.npz"
KEYS = ("x_hat", "residual", "u", "cusum", "bernoulli", "doa", "glr", "flag", "mode", "alarm_deception", "alarm_dos")
CASES = (("switching", "hybrid", 3), ("wmsr", "deception", 4), ("switching", "dos", 5))


def _run(defence: str, kind: str, seed: int) -> dict:
    n = 8
    cfg = team_step.TeamConfig(defence=defence)
    x0 = scenarios.random_initial_positions(n, np.random.default_rng(seed), connected=False)
    plan = scenarios.random_schedule(n, 0.5, kind, np.random.default_rng(seed)).compile(n, TIME_STEP)
    return run_model_loop(cfg, x0, plan, np.random.default_rng(10_000 + seed), 150)


@pytest.mark.parametrize(("defence", "kind", "seed"), CASES)
def test_team_logs_match_golden(defence: str, kind: str, seed: int) -> None:
    golden = np.load(GOLDEN)
    log = _run(defence, kind, seed)
    for key in KEYS:
        want = golden[f"{defence}_{kind}_{key}"]
        got = log[key]
        assert got.shape == want.shape, key
        assert got.dtype == want.dtype, key
        if want.dtype.kind == "f":
            np.testing.assert_allclose(got, want, rtol=0, atol=1e-12, err_msg=key)
        else:
            np.testing.assert_array_equal(got, want, err_msg=key)


if __name__ == "__main__":  # recapture (only for a change meant to move the numbers)
    arrays = {f"{d}_{k}_{key}": _run(d, k, seed)[key] for d, k, seed in CASES for key in KEYS}
    np.savez_compressed(GOLDEN, **arrays)
    print(f"wrote {GOLDEN} ({len(arrays)} arrays)")
