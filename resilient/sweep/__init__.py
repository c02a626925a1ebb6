"""The Monte Carlo study: grids of batched team simulations, parallel and resumable.

A sweep runs every *cell* of a grid (team size ``n``, compromised
``fraction``, ``attack`` kind, ``defence``) ``runs`` times. Runs of one cell
are cut into batches; each batch is one task that advances its runs in
lock-step through the batched simulation (:func:`resilient.simulation.batched.simulate`).
Tasks are spread over local processes or a Dask cluster; the driver process
alone writes the results:

``DIR/config.json``
    The :class:`SweepConfig` and the team configuration (``resilient.method.config_io``).
``DIR/runs.csv``
    One row per run (:data:`RUN_COLUMNS`), appended batch by batch, each append
    flushed to disk before its runs count as done; rewritten in canonical
    order when the sweep completes.
``DIR/summary.csv``
    One row per cell (:data:`SUMMARY_COLUMNS`) with 95 % Wilson intervals.
``DIR/figures/``
    Consensus rate against N (PNG and PDF).

Reproducibility. Every run has a key (:func:`run_key`) and a seed derived by
:class:`numpy.random.SeedSequence` from the root seed and the run's *scenario*
key (the run key without the defence): all of a run's randomness (initial
positions, attack targets, times and types, sensor noise, DoS draws, ...)
comes from that seed, so a run gives the same row whatever the batch size,
the worker count or the engine, and the three defences face the very same
scenarios (common random numbers: the differences between defences are not
blurred by different draws).
"""

__all__: list[str] = []
