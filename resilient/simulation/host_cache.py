"""The host's per-user cache folder of ``resilient`` (what a dry run keeps between runs on one machine).

One folder for every cache of the host side (the DoA rows built ahead of
time, :mod:`.doa_ahead`, and the solved filter equations, :mod:`.dare_memo`).
``RESILIENT_CACHE_DIR`` moves it; else it is ``<platform cache
folder>/resilient-robotarium``, by the rule rps's start-up cache follows
(``rps._environment.default_cache_dir``). The testbed never reads it.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from pathlib import Path

__all__ = ["ENV_CACHE_DIR", "cache_dir"]

#: Environment variable that moves the cache folder.
ENV_CACHE_DIR = "RESILIENT_CACHE_DIR"


def cache_dir(environ: Mapping[str, str] | None = None) -> Path | None:
    """The cache folder: ``RESILIENT_CACHE_DIR``, else the per-user cache folder; None if there is none."""
    from rps._environment import default_cache_dir

    env = os.environ if environ is None else environ
    chosen = env.get(ENV_CACHE_DIR, "").strip()
    if chosen:
        return Path(chosen).expanduser().absolute()
    return default_cache_dir(env, app="resilient-robotarium")
