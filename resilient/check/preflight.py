"""Pre-flight check of a Robotarium script before it is submitted to the testbed.

Two parts, each finding named, given a severity and located (file, line):

*Static* (reads the source, runs nothing):

- imports the testbed cannot satisfy: anything outside the standard library,
  the testbed's package list (``resilient/data/testbed_libraries.txt``, a copy
  of the project's ``shared/testbed/libraries.txt``), ``rps`` (only the
  modules of the official V2 layout) and files that travel with the script
  (sibling modules of the script's folder, checked in turn, or modules
  embedded by ``resilient bundle``). cvxpy and filterpy are not on the testbed;
  ``resilient`` itself is not either (bundle the script). Imports guarded by
  ``try: ... except ImportError`` are reported as warnings;
- V1 (legacy) names of the Robotarium API and positional ``Robotarium(...)``
  arguments, each a blocker (V1 no longer runs on the testbed);
- no ``debug()`` call;
- a robot count outside 1-20 when it is known statically (a literal, a
  module-level constant, or the columns of a literal ``initial_conditions``);
- reading standard input (the testbed has none).

*Dynamic* (a dry run on our ``rps`` through :mod:`resilient.run.dry_run`):
collisions and boundary exits (errors), actuator-limit warnings (warning),
a run still going after 900 s of simulated time - too long, or a loop that
does not end; the dry run is stopped there - (error ``duration``), a run that
stops stepping and hangs until the wall-clock timeout (error
``no-termination``), the script raising (error), and the per-step compute time
against the testbed's 0.5 s stop limit (error at or above 0.5 s, warning
above half of it or when the median step is slower than ``TIME_STEP``).

A script is *ready* when no finding has severity ``"error"``.
"""

from __future__ import annotations

import dataclasses
import os
import re
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from resilient.method.constants import TIME_STEP

from .static import Finding, sorted_findings, static_findings
from .testbed import (
    TESTBED_MAX_DURATION_S,
    TESTBED_STOP_LIMIT_S,
)

__all__ = [
    "CheckReport",
    "dynamic_findings",
    "check_script",
]


@dataclasses.dataclass(frozen=True)
class CheckReport:
    """All findings on one script, with the dry run's validation numbers when it ran.

    Attributes
    ----------
    script : str
        The checked script.
    findings : tuple of Finding
        Sorted by file and line.
    dry_run : dict or None
        The dry run's summary (see :func:`resilient.run.dry_run.summarize`), or None.
    """

    script: str
    findings: tuple[Finding, ...]
    dry_run: dict[str, Any] | None = None

    @property
    def ready(self) -> bool:
        """True when no finding is an error."""
        return not any(f.severity == "error" for f in self.findings)

    def to_dict(self) -> dict[str, Any]:
        """A JSON-compatible dict (``--json`` output)."""
        return {
            "script": self.script,
            "ready": self.ready,
            "findings": [dataclasses.asdict(f) for f in self.findings],
            "dry_run": self.dry_run,
        }

    def format_text(self) -> str:
        """Human-readable report: one finding a line, what the dry run did in words, then the verdict."""
        from resilient.run.words import outcome_in_words

        lines = [f.format() for f in self.findings]
        d = self.dry_run
        if d is not None:
            comp = d.get("step_compute_s") or {}
            timing = ""
            if comp.get("median") is not None:
                timing = f"; step compute median {1e3 * comp['median']:.1f} ms, max {1e3 * comp['max']:.1f} ms"
            wall = d.get("wall_time_s")
            wall_text = f"; {wall:.1f} s wall" if isinstance(wall, (int, float)) else ""
            lines.append(f"dry run: {outcome_in_words(d)}{wall_text}{timing}")
        n_err = sum(f.severity == "error" for f in self.findings)
        n_warn = sum(f.severity == "warning" for f in self.findings)
        if self.ready:
            lines.append(f"{self.script}: ready for the testbed ({n_warn} warning(s))")
        else:
            lines.append(f"{self.script}: NOT ready for the testbed: {n_err} error(s), {n_warn} warning(s)")
        return "\n".join(lines)



# ----------------------------------------------------------------------------- dynamic check


def _first_line(path: Path, pattern: str) -> int | None:
    """Line of the first call matching ``pattern`` (e.g. ``.step(``) to locate dry-run findings."""
    try:
        for i, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1):
            if re.search(pattern, line.split("#", 1)[0]):
                return i
    except OSError:
        pass
    return None


def _ending_findings(summary: Mapping[str, Any], limit_s: float, file: str, step_line: int | None,
                     debug_line: int | None) -> list[Finding]:
    """How the run ended: too long, hung, or raised."""
    out: list[Finding] = []
    if summary.get("step_limit_hit"):
        msg = (f"still running after {limit_s:.0f} s of simulated time ({summary.get('steps')} steps): "
               "the testbed stops experiments there; make the loop end sooner")
        out.append(Finding("duration", "error", msg, file, step_line))
    elif summary.get("timed_out"):
        msg = "the dry run did not finish within its wall-clock timeout (a loop without r.step(), or blocking code?)"
        out.append(Finding("no-termination", "error", msg, file, step_line))
    sim = summary.get("sim_time_s")
    if isinstance(sim, (int, float)) and sim > limit_s and not summary.get("step_limit_hit"):
        msg = f"runs {sim:.1f} s; the testbed allows at most {limit_s:.0f} s"
        out.append(Finding("duration", "error", msg, file, debug_line))
    rc = summary.get("returncode")
    if rc not in (0, None) and not summary.get("step_limit_hit") and not summary.get("timed_out"):
        exc = summary.get("exception") or f"exit status {rc}"
        out.append(Finding("script-error", "error", f"the dry run failed: {exc}", file, summary.get("exception_line")))
    if summary.get("verdict") is None and rc == 0:
        msg = "the dry run gave no validation report (no Robotarium stepped?)"
        out.append(Finding("no-validation", "warning", msg, file, None))
    return out


def _validation_findings(summary: Mapping[str, Any], file: str, step_line: int | None) -> list[Finding]:
    """The testbed validator's counts: collisions, boundary exits (errors), actuator limits (warning)."""
    errors = summary.get("errors") or {}
    first = summary.get("first_error_step")
    at = f" (first at step {first})" if first is not None else ""
    out: list[Finding] = []
    n = int(errors.get("robots_too_close", 0) or 0)
    if n:
        msg = f"{n} collision count(s): robots closer than the collision diameter{at}"
        out.append(Finding("collision", "error", msg, file, step_line))
    n = int(errors.get("robots_outside_boundaries", 0) or 0)
    if n:
        out.append(
            Finding("boundary", "error", f"{n} step(s) with a robot outside the arena boundaries{at}", file, step_line)
        )
    n = int(errors.get("exceeded_actuator_limits", 0) or 0)
    if n:
        frac = summary.get("actuator_limit_fraction")
        pct = f" ({100 * frac:.1f} % of steps)" if isinstance(frac, (int, float)) else ""
        msg = f"{n} step(s) with wheel speeds over the actuator limits{pct}"
        out.append(Finding("actuator-limit", "warning", msg, file, step_line))
    return out


def _compute_findings(summary: Mapping[str, Any], file: str, step_line: int | None) -> list[Finding]:
    """Per-step compute time against the testbed's stop limit and TIME_STEP."""
    comp = summary.get("step_compute_s") or {}
    mx, med = comp.get("max"), comp.get("median")
    out: list[Finding] = []
    if isinstance(mx, (int, float)) and mx >= TESTBED_STOP_LIMIT_S:
        msg = (f"slowest step computes {mx:.3f} s: "
               f"robots stop when no command comes within {TESTBED_STOP_LIMIT_S} s")
        out.append(Finding("step-compute", "error", msg, file, step_line))
    elif isinstance(mx, (int, float)) and mx >= TESTBED_STOP_LIMIT_S / 2:
        msg = f"slowest step computes {mx:.3f} s, near the testbed's {TESTBED_STOP_LIMIT_S} s stop limit"
        out.append(Finding("step-compute", "warning", msg, file, step_line))
    if isinstance(med, (int, float)) and med > TIME_STEP:
        msg = (f"median step computes {med:.3f} s, slower than TIME_STEP ({TIME_STEP} s): "
               "the testbed runs slower than real time")
        out.append(Finding("step-compute", "warning", msg, file, step_line))
    return out


def dynamic_findings(
    summary: Mapping[str, Any], script: str | os.PathLike[str], *, limit_s: float = TESTBED_MAX_DURATION_S
) -> list[Finding]:
    """Findings from a dry run's summary (:func:`resilient.run.dry_run.summarize`).

    ``limit_s`` is the simulated-time limit the dry run was stopped at (s).

    Collisions and boundary exits are located at the script's first
    ``.step()`` call, compute-time findings likewise, the end of the run
    (exception, duration) at the ``debug()`` call or the file.
    """
    path = Path(script)
    file = str(path)
    step_line = _first_line(path, r"\.step\(\s*\)")
    debug_line = _first_line(path, r"\.debug\(\s*\)")
    # Reports sort findings by place (sorted_findings): the order here does not matter.
    return (_ending_findings(summary, limit_s, file, step_line, debug_line)
            + _validation_findings(summary, file, step_line) + _compute_findings(summary, file, step_line))


def check_script(
    script: str | os.PathLike[str],
    *,
    dynamic: bool = True,
    out_dir: str | os.PathLike[str] | None = None,
    seed: int | None = None,
    timeout_s: float | None = 600.0,
    travelling: Sequence[str] = (),
    libraries_file: str | os.PathLike[str] | None = None,
    max_duration_s: float = TESTBED_MAX_DURATION_S,
) -> CheckReport:
    """Run the static check and (unless ``dynamic=False``) a dry run; return every finding.

    Parameters
    ----------
    script : path-like
        The main file to submit.
    dynamic : bool
        Also dry-run the script on our ``rps`` (headless, no pacing), stopped
        after 900 s of simulated time.
    out_dir : path-like, optional
        Working directory of the dry run (default: a temporary folder, removed after).
    seed : int, optional
        Passed to the script as ``RESILIENT_SEED``.
    timeout_s : float or None
        Wall-clock limit of the dry run (s).
    travelling, libraries_file
        See :func:`static_findings`.
    max_duration_s : float
        Simulated-time limit of the dry run (s); the testbed's 900 s by default.
    """
    path = Path(script)
    findings = static_findings(path, travelling=travelling, libraries_file=libraries_file)
    dry: dict[str, Any] | None = None
    if dynamic and not any(f.code == "syntax-error" for f in findings):
        import tempfile

        from resilient.run import dry_run as runner

        opts = runner.RunOptions(
            seed=seed, timeout_s=timeout_s, max_sim_time_s=max_duration_s, echo=False, figures=False
        )
        if out_dir is None:
            with tempfile.TemporaryDirectory(prefix="resilient-check-") as tmp:
                result = runner.run_script(path, tmp, opts)
                dry = runner.summarize(result)
        else:
            result = runner.run_script(path, out_dir, opts)
            dry = runner.summarize(result)
        findings += dynamic_findings(dry, path, limit_s=max_duration_s)
    return CheckReport(script=str(path), findings=tuple(sorted_findings(findings)), dry_run=dry)
