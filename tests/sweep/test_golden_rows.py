"""A small seeded grid's runs.csv rows against committed golden rows (speed work must not change a row).

The golden rows (``tests/sweep/golden_rows/<class>.csv``) were made with the code
before the batched-step speed work (commit 1e9333c) and the speed work
reproduces them character for character: the same draws in the same order,
the same arithmetic on every pair that is read. The barrier rows were remade
once, for both classes, when the ``--barrier`` plant's certificate became one
batched call per step (issue 21 item 5: the same exact optimum, its own last
bits; four rows moved in their last digits, the SI rows none). ``<class>`` is the machine's
numeric class (:func:`rps._numerics.numeric_class`): numpy's vectorised
``arctan2``, ``log10``, ``power`` ... and OpenBLAS's ``ddot`` round differently
on AVX2 (``plain``) and AVX-512 (``fused``) machines, which moves one printed
digit of one row of this grid. On an AVX-512 machine the plain rows are
checked too, in a process under ``PLAIN_ENVIRONMENT``. A change that alters
rows on purpose (a new detector, a new definition) regenerates them with::

    python tests/sweep/test_golden_rows.py            # this machine's class
    python tests/sweep/test_golden_rows.py --plain    # the plain class, on an AVX-512 machine

and says so in its commit message.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest
from rps._numerics import PLAIN_ENVIRONMENT, numeric_class

from resilient.method import team_step
from resilient.simulation import kernels
from resilient.sweep import batch, grid
from resilient.sweep.driver import Job
from resilient.sweep.io import format_value

ROWS = Path(__file__).with_name("golden_rows")
GOLDEN = ROWS / f"{numeric_class()}.csv"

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


@pytest.mark.skipif(not GOLDEN.exists(), reason=f"no golden rows committed for numeric class {numeric_class()!r}")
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


@pytest.mark.skipif(numeric_class() != "fused", reason="the plain class is emulated on AVX-512 machines only")
def test_rows_under_plain_numerics_match_the_plain_rows():
    # The same code computing as an AVX2 machine does gives that class's rows, character for character.
    env = dict(os.environ, **PLAIN_ENVIRONMENT, RESILIENT_KERNEL="numpy")
    code = "import sys, test_golden_rows as t; assert t.numeric_class() == 'plain'; sys.stdout.write(t.golden_text())"
    out = subprocess.run([sys.executable, "-c", code], cwd=Path(__file__).parent, env=env, capture_output=True,
                         text=True, check=True, timeout=600).stdout
    assert out == (ROWS / "plain.csv").read_text()


def _main(argv: list[str]) -> None:
    if "--plain" in argv:  # rerun under the plain class's environment
        env = dict(os.environ, **PLAIN_ENVIRONMENT, RESILIENT_KERNEL="numpy")
        subprocess.run([sys.executable, __file__], env=env, check=True)
        return
    GOLDEN.parent.mkdir(exist_ok=True)
    GOLDEN.write_text(golden_text())
    print(f"wrote {GOLDEN} ({len(GOLDEN.read_text().splitlines()) - 1} rows)", file=sys.stderr)


if __name__ == "__main__":  # regenerate: python tests/sweep/test_golden_rows.py [--plain]
    _main(sys.argv[1:])
