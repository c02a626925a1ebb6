"""Local drop-in for the Robotarium Python simulator (V2 API).

Installed from the folder ``rps_shim/`` as the import package ``rps`` so that
testbed scripts (``import rps.robotarium as robotarium``) run unchanged.
Importing it has no side effects: no figures, no global solver options.
"""

__all__ = ["robotarium", "robotarium_abc", "utilities", "errors", "compat"]
