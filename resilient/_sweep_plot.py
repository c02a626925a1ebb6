"""Old path of :mod:`resilient.sweep.plot` (re-exported; import from there)."""

from .sweep.plot import *  # noqa: F403
from .sweep.plot import __all__  # noqa: F401
