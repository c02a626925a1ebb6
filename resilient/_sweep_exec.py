"""Old path of :mod:`resilient.sweep.engines` (re-exported; import from there)."""

from .sweep.engines import *  # noqa: F403
from .sweep.engines import __all__  # noqa: F401
