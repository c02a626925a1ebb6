"""Attack detection: residual CUSUM, Bernoulli CUSUM, the bias GLR and the direction-of-arrival check.

``config`` holds the detectors' parameters (:class:`DetectionConfig`),
``detectors`` the detector state and the step that turns residuals, stale
marks and bearings into alarms and flags (:func:`detect`), ``glr`` the bias
GLR, ``doa`` the direction-of-arrival consistency evidence, computed by
``doa_stacked`` (a script's small blocks) or ``doa_subsets`` (batches), the
same numbers from both. The method is in ``detectors``' docstring and in
docs/detection.md.
"""

__all__: list[str] = []
