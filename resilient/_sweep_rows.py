"""Old path of :mod:`resilient.sweep.rows` (re-exported; import from there)."""

from .sweep.rows import *  # noqa: F403
from .sweep.rows import __all__  # noqa: F401
