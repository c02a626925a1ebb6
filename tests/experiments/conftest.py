"""Shared dry runs of the five experiment scripts (run once per test session, two at a time)."""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest

from resilient import runner

EXPERIMENTS_DIR = Path(__file__).resolve().parents[2] / "experiments"
SCENARIOS = ("no_attack", "undefended", "deception", "dos", "hybrid")
#: Shortened through the documented parameter RESILIENT_DURATION_S: long enough for the
#: hybrid scenario's DoS period (from 11 s) to be detected (< 0.5 s measured) and consensus to hold 1 s.
TEST_DURATION_S = 13.0


def dry_run(name: str, out: Path, duration_s: float = TEST_DURATION_S, seed: int | None = None) -> dict:
    """Dry-run experiments/<name>.py into ``out``; return its summary."""
    opts = runner.RunOptions(
        seed=seed, echo=False, figures=False, timeout_s=300.0, env=(("RESILIENT_DURATION_S", repr(duration_s)),)
    )
    result = runner.run_script(EXPERIMENTS_DIR / f"{name}.py", out, opts)
    return runner.summarize(result)


@pytest.fixture(scope="session")
def experiment_runs(tmp_path_factory: pytest.TempPathFactory) -> dict[str, dict]:
    """Summaries of the five shortened dry runs, keyed by scenario (subprocesses, two in parallel)."""
    root = tmp_path_factory.mktemp("experiments")
    with ThreadPoolExecutor(max_workers=2) as pool:
        futures = {name: pool.submit(dry_run, name, root / name) for name in SCENARIOS}
        return {name: f.result() for name, f in futures.items()}
