"""A small seeded grid's runs.csv rows against committed golden rows (speed work must not change a row).

The golden rows (``tests/sweep/golden_rows.csv``) were made with the code
before the batched-step speed work (commit 1e9333c) and the speed work
reproduces them character for character: the same draws in the same order,
the same arithmetic on every pair that is read. A change that alters rows on
purpose (a new detector, a new definition) regenerates them with::

    python tests/sweep/test_golden_rows.py

and says so in its commit message.
"""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

from resilient.method import team_step
from resilient.simulation import kernels
from resilient.sweep import batch, grid
from resilient.sweep.driver import Job
from resilient.sweep.io import format_value

GOLDEN = Path(__file__).with_name("golden_rows.csv")

#: SI plant: P0, W-MSR and switching (P1 under deception, P2 under DoS) at two team sizes.
SI = grid.SweepConfig(
    sizes=(8, 12), fractions=(0.5,), attacks=("deception", "dos", "hybrid"), defences=("none", "wmsr", "switching"),
    runs=2, seed=5, max_duration_s=6.0, attack_start_s=(0.5, 2.0),
)
#: Unicycles behind the barrier certificate.
BARRIER = grid.SweepConfig(
    sizes=(6,), fractions=(0.5,), attacks=("deception", "hybrid"), defences=("none", "switching"),
    runs=2, seed=5, max_duration_s=3.0, attack_start_s=(0.5, 1.0), barrier=True,
)


def golden_text() -> str:
    """The CSV text (header and one line per run, sorted by key) of the two grids with this code."""
    rows = []
    for cfg in (SI, BARRIER):
        for task in grid.plan_tasks(cfg, team_step.TeamConfig()):
            rows.extend(Job(batch.run_task)(task))  # with the identity columns, as the driver writes them
    rows.sort(key=lambda r: r["key"])
    cols = list(grid.RUN_COLUMNS)
    lines = [",".join(cols)] + [",".join(format_value(r[c]) for c in cols) for r in rows]
    return "\n".join(lines) + "\n"


@pytest.mark.skipif(not GOLDEN.exists(), reason="no golden rows committed")
@pytest.mark.parametrize(
    "kernel",
    [
        "numpy",
        pytest.param("numba", marks=pytest.mark.skipif(not kernels.numba_available(), reason="no numba (fast extra)")),
    ],
)
def test_rows_match_the_golden_rows(kernel, monkeypatch):
    # The same rows with and without the compiled DoA rows (issue 14: a compiled kernel must not change a number).
    monkeypatch.setenv("RESILIENT_KERNEL", kernel)
    want = GOLDEN.read_text().splitlines()
    got = golden_text().splitlines()
    assert got[0] == want[0], "columns changed"
    assert len(got) == len(want)
    diff = [(w, g) for w, g in zip(want, got, strict=True) if w != g]
    assert not diff, f"{len(diff)} rows differ, first:\n  golden {diff[0][0]}\n  now    {diff[0][1]}"


if __name__ == "__main__":  # regenerate: python tests/sweep/test_golden_rows.py
    GOLDEN.write_text(golden_text())
    print(f"wrote {GOLDEN} ({len(GOLDEN.read_text().splitlines()) - 1} rows)", file=sys.stderr)
