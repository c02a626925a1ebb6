"""Attack-resilient multi-robot consensus (Lee & Min) for the Robotarium.

Data flow of one control step (one module per arrow; see docs/architecture.md):

    true poses -> sensing -> attacks -> estimation -> detection -> network
    -> supervisor -> protocols -> (actuator attack) -> rps barrier certificate

Importing this package imports nothing heavy: submodules are imported by name
(``from resilient import team``).
"""

__version__ = "0.1.0"

__all__ = ["__version__"]
