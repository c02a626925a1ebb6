"""Old home of the sweep's per-script run: ``run_script`` is :func:`resilient.plant.run_model_loop`."""

from __future__ import annotations

from .plant import run_model_loop as run_script

__all__ = ["run_script"]
