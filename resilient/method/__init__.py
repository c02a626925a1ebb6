"""The method of Lee & Min: what a bundle ships to the testbed.

Everything an experiment script imports from :mod:`resilient` at run time
lives here, and nothing else: one module per step of the data flow of one
control step (see docs/architecture.md)::

    true poses -> sensing -> attacks -> estimation -> detection -> network
    -> supervisor -> protocols -> (actuator attack) -> rps barrier certificate

with the team that ties them together (``team_step``, ``team``), the loop of
a script (``script_loop``), the metrics and the log's writer. These modules
use only the standard library, numpy and filterpy (which ``resilient bundle``
embeds), and import nothing from the rest of :mod:`resilient` (the host's
tools): ``resilient bundle`` embeds this folder, exactly, into the main file
it writes. Modules are imported by name; this package re-exports nothing.
"""

__all__: list[str] = []
