"""Old home of the sweep's per-script run: ``run_script`` is :func:`resilient.script_loop.run_model_loop`."""

from __future__ import annotations

from .script_loop import run_model_loop as run_script

__all__ = ["run_script"]
