"""Old path of :mod:`resilient.sweep.io` (re-exported; import from there)."""

from .sweep.io import *  # noqa: F403
from .sweep.io import __all__  # noqa: F401
