"""The configuration of the detectors: :class:`DetectionConfig` (thresholds and parameters).

Read by :mod:`resilient.method.detection.detectors`; the
detectors and their equations are in that module's docstring and in
docs/detection.md.
"""

from __future__ import annotations

import dataclasses
import math

from ..validation import check_bool, check_choice, check_int, check_real

__all__ = ["DetectionConfig", "DOA_MODELS"]

#: Uncertainty models of the DoA check (``DetectionConfig.doa_model``; :mod:`resilient.method.detection.doa`).
DOA_MODELS = ("isolation", "legacy")


@dataclasses.dataclass(frozen=True)
class DetectionConfig:
    """Thresholds and parameters of the detectors.

    The defaults are chosen from the tables measured by ``bench/detection.py``
    (``docs/detection.md`` quotes them): false alarms at most 1 per robot per
    27,000 steps, and the shortest detection delay under that constraint.

    Parameters
    ----------
    cusum_bias : float
        ``b`` of the residual CUSUM (dimensionless, units of ``z``; the mean of ``z`` is m = 2).
    cusum_threshold : float
        ``tau`` of the residual CUSUM.
    glr_window : int
        ``W``: onset candidates the bias GLR keeps (steps); the bias signature
        ``(1 - K)^j`` of the default model is below 2 % of its start after 40 steps.
    glr_threshold : float
        ``h_glr`` of the bias GLR (its statistic is chi-square with m degrees
        of freedom per onset candidate without attack). 26: the smallest
        threshold with at most 0.3 false alarms per 27,000 steps on white
        residuals (the filter's own model); 99.5 % of 0.3 m biases found
        from their onset transient within 2 s.
    mu0 : float
        Nominal probability of a stale sample (link loss without attack).
    mu1 : float
        Stale probability the Bernoulli CUSUM is tuned to detect (> mu0).
    bernoulli_threshold : float
        ``h`` of the Bernoulli CUSUM (nats).
    doa_sigma_rad : float
        DoA noise assumed by the consistency check (rad); the channel's 0.1.
    claim_sigma_m : float
        Standard deviation per axis of a broadcast estimate (m) where its
        filter's covariance is not known (``doa_model="legacy"``, or
        :func:`doa_evidence` called without ``claim_var``); ``sqrt(P_post)`` of
        the default model is 0.031.
    doa_cap : float
        ``c``: offsets beyond ``c`` sigmas count as one inconsistent neighbour.
    doa_margin : float
        How many liars (units of ``c^2``) the own-shift explanation must save
        over honesty to count as evidence; 1 is bare parsimony (the shift makes
        me the liar), 2 also absorbs honest neighbours along the shift
        direction, to which a bearing is blind (measured in ``docs/detection.md``).
    doa_bias : float
        ``b_doa`` of the DoA CUSUM (units of ``c^2``-scaled evidence).
    doa_threshold : float
        ``tau_doa`` of the DoA CUSUM.
    doa_iterations : int
        Trimmed least-squares passes per start.
    doa_min_separation_m : float
        Neighbours whose claim is closer than this to the robot's own claim
        (m) are left out of its DoA rows; 0 (the default) keeps them all. At a
        few centimetres a bearing cannot tell whose claim is off, and robots
        that close occur only without collision avoidance. A trade-off, not a
        fix: in the Monte Carlo grid 0.1 m cuts the false alarms under DoS at
        N >= 16 3-4x but raises them under deception at N = 12-16 and costs
        N = 8 deception runs 1 % of consensus (docs/detection.md, "Limits").
    doa_model : {"isolation", "legacy"}
        Uncertainty model of the DoA check (:mod:`resilient.method.detection.doa`).
        ``"isolation"`` (default): each claim carries its filter's variance
        (growing while its samples are stale), a pair's offset its distance
        times the bearing noise, and the own claim's error enters once, as the
        honest hypothesis' prior. ``"legacy"``: the check before 2026-12-17
        (``2 claim_sigma_m^2`` per pair, honesty at zero shift), kept for
        comparisons on the same seeds.
    use_range : bool
        When :func:`detect` gets the received power, add the range it implies
        to the consistency check (bearings see a claim error across the line of
        sight, range along it). Without power the check is bearing-only.
    hold_s : float
        Flag clear time: a flag type stays live this long after its last alarm (s). 2 s, chosen on
        the full 45-cell grid at 1000 runs (docs/detection.md, "The flag hold"): against 1 s, a
        liar's flag no longer drops between its DoA alarms when 6 of 8 robots lie (consensus
        0.903 -> 0.963 of connected starts) and re-alarms merge into one raising (the worst cell's
        false alarms 0.044 -> 0.026 per robot-minute), every other cell within 1 point.
    """

    cusum_bias: float = 6.0
    cusum_threshold: float = 25.0
    glr_window: int = 40
    glr_threshold: float = 26.0
    mu0: float = 0.05
    mu1: float = 0.3
    bernoulli_threshold: float = 10.0
    doa_sigma_rad: float = 0.1
    claim_sigma_m: float = 0.031
    doa_cap: float = 3.0
    doa_margin: float = 2.0
    doa_bias: float = 2.0
    doa_threshold: float = 30.0
    doa_iterations: int = 2
    doa_min_separation_m: float = 0.0
    doa_model: str = "isolation"
    use_range: bool = True
    hold_s: float = 2.0

    def __post_init__(self) -> None:
        check_real("cusum_bias", self.cusum_bias, low=0.0)
        check_real("cusum_threshold", self.cusum_threshold, low=0.0, low_open=True)
        check_int("glr_window", self.glr_window, low=1, high=1000)
        check_real("glr_threshold", self.glr_threshold, low=0.0, low_open=True)
        mu0 = check_real("mu0", self.mu0, low=0.0, high=1.0, low_open=True, high_open=True)
        mu1 = check_real("mu1", self.mu1, low=0.0, high=1.0, low_open=True, high_open=True)
        if mu1 <= mu0:
            raise ValueError(f"mu1: expected a stale rate above mu0 = {mu0}, got {mu1}")
        check_real("bernoulli_threshold", self.bernoulli_threshold, low=0.0, low_open=True)
        check_real("doa_sigma_rad", self.doa_sigma_rad, low=0.0, low_open=True, high=math.pi)
        check_real("claim_sigma_m", self.claim_sigma_m, low=0.0, low_open=True)
        check_real("doa_cap", self.doa_cap, low=0.0, low_open=True)
        check_real("doa_margin", self.doa_margin, low=0.0)
        check_real("doa_bias", self.doa_bias, low=0.0)
        check_real("doa_threshold", self.doa_threshold, low=0.0, low_open=True)
        check_int("doa_iterations", self.doa_iterations, low=0, high=20)
        check_real("doa_min_separation_m", self.doa_min_separation_m, low=0.0)
        check_choice("doa_model", self.doa_model, DOA_MODELS)
        check_bool("use_range", self.use_range)
        check_real("hold_s", self.hold_s, low=0.0, low_open=True)

    @property
    def llr_stale(self) -> float:
        """Bernoulli CUSUM increment of a stale sample, ``ln(mu1/mu0)`` (nats)."""
        return math.log(self.mu1 / self.mu0)

    @property
    def llr_fresh(self) -> float:
        """Bernoulli CUSUM increment of a fresh sample, ``ln((1-mu1)/(1-mu0))`` (nats, negative)."""
        return math.log((1.0 - self.mu1) / (1.0 - self.mu0))
