"""The method run here, away from the testbed: batched runs, the model plant, compiled kernels.

``batched`` advances many runs of the team in lock-step over a leading batch
axis (the paper's simulations, the Monte Carlo engine's core); ``plant`` is
the paper's single-integrator plant behind the Robotarium's V2 calls, so the
per-script loop runs on it; ``kernels`` chooses the implementation of the
DoA rows of a batch (numpy, or the compiled ``doa_numba`` of the ``fast``
extra: the same numbers) and lends them to a dry run's teams, built ahead of
time by ``doa_ahead``. Host only: a bundle never carries these.
"""

__all__: list[str] = []
