"""The ``resilient`` command line: run, check, bundle, report, sweep, replay."""

__all__: list[str] = []
