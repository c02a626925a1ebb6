"""Helpers of the experiment tests: where the scripts are, and one shortened dry run."""

from __future__ import annotations

from pathlib import Path

from resilient.run import dry_run as runner

EXPERIMENTS_DIR = Path(__file__).resolve().parents[2] / "experiments"
SCENARIOS = ("no_attack", "undefended", "deception", "dos", "hybrid")
#: Shortened through the documented parameter RESILIENT_DURATION_S: long enough for the
#: hybrid scenario's DoS period (from 11 s) to be detected (< 0.5 s measured) and consensus to hold 1 s.
TEST_DURATION_S = 13.0


def dry_run(
    name: str, out: Path, duration_s: float = TEST_DURATION_S, seed: int | None = None, script: Path | None = None
) -> dict:
    """Dry-run experiments/<name>.py (or ``script``) into ``out``; return its summary."""
    opts = runner.RunOptions(
        seed=seed, echo=False, figures=False, timeout_s=300.0, env=(("RESILIENT_DURATION_S", repr(duration_s)),)
    )
    result = runner.run_script(script or EXPERIMENTS_DIR / f"{name}.py", out, opts)
    return runner.summarize(result)
