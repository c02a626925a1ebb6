"""Old home of the sweep's per-script run: :func:`resilient.script_loop.run_model_loop` (re-exported as ``run_script``)."""

from __future__ import annotations

from .script_loop import run_model_loop as run_script

__all__ = ["run_script"]
