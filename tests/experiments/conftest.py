"""Shared dry runs of the five experiment scripts (run once per test session, two at a time)."""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor

import pytest
from _experiment_helpers import SCENARIOS, dry_run


@pytest.fixture(scope="session")
def experiment_runs(tmp_path_factory: pytest.TempPathFactory) -> dict[str, dict]:
    """Summaries of the five shortened dry runs, keyed by scenario (subprocesses, two in parallel)."""
    root = tmp_path_factory.mktemp("experiments")
    with ThreadPoolExecutor(max_workers=2) as pool:
        futures = {name: pool.submit(dry_run, name, root / name) for name in SCENARIOS}
        return {name: f.result() for name, f in futures.items()}
