"""``resilient check``: the pre-flight check of a script for the testbed.

``testbed`` says what the testbed offers a script (limits, the rps V2
modules, its packages, how imports are read), ``static`` reads a script's
source for what it cannot run there, ``preflight`` adds a dry run's findings
and makes the report.
"""

__all__: list[str] = []
