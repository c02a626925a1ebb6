"""The stealthy deception: a bias that grows as fast as the detectors allow, and how far it can go.

Part of the attack layer (:mod:`resilient.method.attacks` describes the model).
The attacker knows the detectors' parameters (:class:`DetectionConfig`) and the
robot's filter (:class:`LTIModel`). A bias ramp of slope ``s`` (m per step) in
direction ``d`` changes the residual's mean by ``s mu_t``, ``mu_t = sum_{i<=t}
G_i d`` (``G_i`` the filter's answer to a unit bias step, ``(1 - K)^i`` for
the default model, so ``mu_t -> d / K``). :func:`stealthy_bound` derives, from
the detectors' definitions (docs/detection.md, "The stealthy attack's
bound"):

* residual CUSUM, ``E[z] = m + s^2 mu' S^-1 mu``: the drift ``E[z] - b`` stays
  at most ``tau / H`` (``H`` the attack's horizon in steps; 0 for an open end),
  so ``s <= sqrt((b - m + tau / H) / max_t mu_t' S^-1 mu_t)``;
* bias GLR, each onset candidate ``E[2 ln Lambda] = m + s^2 lambda`` (lambda
  the noncentrality of a unit ramp's window in the matched test): at most
  ``h_glr``, so ``s <= sqrt((h_glr - m) / max lambda)`` over every window and
  candidate age;
* DoA check (isolation model), a claim off by ``delta`` with honest
  neighbours: ``X = J_H - J_F`` is a noncentral chi-square with 2 dof and
  noncentrality ``lambda <= |delta|^2 / v`` (``v`` the claim's variance,
  whatever the neighbours' number and geometry), and the CUSUM's increment
  is ``max(0, X - margin c^2) - b_doa``: its drift stays at most
  ``tau_doa / H`` while ``E[max(0, X - margin c^2)] <= b_doa + tau_doa / H``,
  i.e. ``|delta| <= sqrt(v lambda*)`` with ``lambda*`` solving that equality
  (:func:`clipped_mean`): the attack's *reach*.

The attack ramps at the slowest of the two residual rates up to the reach,
then holds (a held bias leaves the residual, the filter absorbs it):
:class:`Stealthy` compiles into the ``"ramp"`` deception profile.

This module runs on the testbed: standard library, numpy and the method's modules.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from typing import NamedTuple

import numpy as np

from ..detection.config import DetectionConfig
from ..detection.doa import claim_variance
from ..model import LTIModel
from ..validation import check_real
from .entry import check_targets, check_window

__all__ = ["StealthyBound", "stealthy_bound", "clipped_mean", "Stealthy"]

# Steps of the ramp's residual response examined (it converges geometrically: (1 - K)^t).
_RESPONSE_STEPS = 1000
# Bias directions examined (the attack draws its direction at onset: the bound holds for all).
_DIRECTIONS = 36


class StealthyBound(NamedTuple):
    """The largest stealthy ramp against a detector configuration (:func:`stealthy_bound`).

    Attributes
    ----------
    rate_m_per_step : float
        Slope of the bias (m per step): the smaller of the two below.
    rate_cusum_m_per_step, rate_glr_m_per_step : float
        The slope each residual detector allows (``inf``: no limit, e.g. a
        CUSUM whose bias is below the null mean fires without any attack).
    reach_m : float
        Largest bias (and so claim error) the DoA check allows (m); ``nan``
        for ``doa_model="legacy"``, whose bound depends on the neighbours'
        geometry.
    ramp_steps : float
        Steps from onset to the reach at that slope (``reach / rate``, at least 1).
    horizon_steps : float
        Attack length the drifts were allowed for (``inf``: open-ended).
    """

    rate_m_per_step: float
    rate_cusum_m_per_step: float
    rate_glr_m_per_step: float
    reach_m: float
    ramp_steps: float
    horizon_steps: float


def _response(model: LTIModel, steps: int) -> np.ndarray:
    """``G_t`` of the steady-state filter, ``(steps, m, m)``: the residual's answer to a unit bias step."""
    st = model.steady_state()
    G = np.empty((steps, model.m, model.m))
    Phi = np.zeros((model.n, model.m))
    for j in range(steps):
        G[j] = np.eye(model.m) - model.C @ Phi
        Phi = model.A @ (Phi + st.K @ G[j])
    return G


def _isotropic(G: np.ndarray, S_inv: np.ndarray) -> bool:
    """Every ``G_t`` and ``S^-1`` a multiple of the identity (the default model): one direction says all."""
    eye = np.eye(S_inv.shape[0])
    return bool(np.allclose(S_inv, S_inv[0, 0] * eye) and np.allclose(G, G[:, :1, :1] * eye))


def _unit_ramp_stats(model: LTIModel, window: int) -> tuple[float, float]:
    """``max_t mu_t' S^-1 mu_t`` and the GLR's largest noncentrality for a unit-slope ramp (worst direction)."""
    st = model.steady_state()
    m = model.m
    G = _response(model, _RESPONSE_STEPS + window)
    # The response decays geometrically: past its last non-negligible term the ramp's statistics are flat.
    big = np.nonzero(np.abs(G).max(axis=(1, 2)) > 1e-12)[0]
    steps = min(G.shape[0], (int(big[-1]) + 1 if big.size else 1) + 2 * window)
    G = G[:steps]
    W = min(window, steps)
    H = np.einsum("jba,bc->jac", G[:W], st.S_inv)  # G_j' S^-1: the GLR's matched weights
    M_inv = np.linalg.inv(np.cumsum(H @ G[:W], axis=0))
    n_dir = 1 if _isotropic(G, st.S_inv) else _DIRECTIONS
    ang = np.linspace(0.0, np.pi, n_dir, endpoint=False)  # d and -d give the same statistics
    q_max, lam_max = 0.0, 0.0
    for a in ang:
        d = np.zeros(m)
        d[:2] = np.cos(a), np.sin(a)
        mu = np.cumsum(G @ d, axis=0)  # (steps, m): residual mean of the unit ramp at age t
        q_max = max(q_max, float(np.einsum("ta,ab,tb->t", mu, st.S_inv, mu).max()))
        padded = np.concatenate([np.zeros((W, m)), mu])  # windows may start before the onset
        for age in range(1, W + 1):
            win = np.lib.stride_tricks.sliding_window_view(padded, age, axis=0)  # (T', m, age)
            b = np.einsum("jab,tbj->ta", H[:age], win, optimize=True)
            lam = np.einsum("ta,ab,tb->t", b, M_inv[age - 1], b)
            lam_max = max(lam_max, float(lam.max()))
    return q_max, lam_max


def clipped_mean(noncentrality: float, threshold: float) -> float:
    """``E[max(0, X - threshold)]`` for ``X`` noncentral chi-square, 2 dof (the DoA CUSUM's mean evidence).

    ``X = |Z + mu|^2``, ``Z ~ N(0, I_2)``, ``|mu|^2 = noncentrality``; by quadrature of the Rice
    density of ``|Z + mu|`` (relative error below 1e-6 in the range the bound uses).
    """
    lam = check_real("noncentrality", noncentrality, low=0.0)
    t = check_real("threshold", threshold, low=0.0)
    nu = math.sqrt(lam)
    r = np.linspace(math.sqrt(t), max(math.sqrt(t), nu) + 14.0, 20001)
    # Rice density r exp(-(r^2 + nu^2) / 2) I0(r nu), written with exp(-(r - nu)^2 / 2) to keep I0 in range.
    with np.errstate(over="ignore"):
        f = r * np.exp(-0.5 * (r - nu) ** 2) * (np.i0(r * nu) * np.exp(-r * nu))
    f = np.nan_to_num(f)  # I0 beyond float range only where the density is ~0 anyway
    g = (r * r - t) * f
    return float(np.sum(0.5 * (g[1:] + g[:-1]) * np.diff(r)))


def _doa_noncentrality(room: float, threshold: float) -> float:
    """Largest ``lambda`` with ``clipped_mean(lambda, threshold) <= room`` (bisection; it increases in lambda)."""
    if clipped_mean(0.0, threshold) >= room:
        return 0.0
    lo, hi = 0.0, 1.0
    while clipped_mean(hi, threshold) < room:
        hi *= 2.0
        if hi > 1e6:
            return math.inf
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if clipped_mean(mid, threshold) <= room else (lo, mid)
    return lo


@functools.lru_cache(maxsize=64)
def _bound(detection: DetectionConfig, model: LTIModel, horizon: float) -> StealthyBound:
    m = float(model.m)
    q_max, lam_max = _unit_ramp_stats(model, detection.glr_window)
    per_step = 0.0 if math.isinf(horizon) else 1.0 / horizon
    cusum_room = detection.cusum_bias - m + detection.cusum_threshold * per_step
    glr_room = detection.glr_threshold - m
    rate_c = math.sqrt(cusum_room / q_max) if cusum_room > 0.0 and q_max > 0.0 else math.inf
    rate_g = math.sqrt(glr_room / lam_max) if glr_room > 0.0 and lam_max > 0.0 else math.inf
    if detection.doa_model == "isolation":
        v = float(claim_variance(model, 1).table[0])
        margin = detection.doa_margin * detection.doa_cap**2
        lam = _doa_noncentrality(detection.doa_bias + detection.doa_threshold * per_step, margin)
        reach = math.sqrt(v * lam)
    else:
        reach = math.nan
    rate = min(rate_c, rate_g)
    ramp = max(1.0, reach / rate) if math.isfinite(reach) and rate > 0.0 else 1.0
    return StealthyBound(rate, rate_c, rate_g, reach, ramp, horizon)


def stealthy_bound(
    detection: DetectionConfig | None = None, model: LTIModel | None = None, *, horizon_steps: float = math.inf
) -> StealthyBound:
    """How fast and how far a deception bias may grow with every detector under its threshold in expectation.

    The derivation is in the module docstring and docs/detection.md. For the
    default configuration: 0.0112 m per step (0.34 m/s, the bias GLR
    binds; the residual CUSUM allows 0.020) up to 0.113 m (the DoA check),
    reached in 10 steps (0.33 s).

    Parameters
    ----------
    detection : DetectionConfig, optional
        The detectors the attacker knows (default ``DetectionConfig()``).
    model : LTIModel, optional
        The robot's filter model (default ``LTIModel.robotarium()``); the bias acts on outputs 0 and 1.
    horizon_steps : float
        How long the attack lasts (steps); ``inf`` (an open end) keeps every CUSUM's drift at or below
        0, a finite horizon allows the drift that reaches the threshold only at its end.

    Returns
    -------
    StealthyBound
    """
    detection = DetectionConfig() if detection is None else detection
    model = LTIModel.robotarium() if model is None else model
    if not isinstance(detection, DetectionConfig):
        raise TypeError(f"detection: expected a DetectionConfig, got {type(detection).__name__}")
    if not isinstance(model, LTIModel):
        raise TypeError(f"model: expected an LTIModel, got {type(model).__name__}")
    if model.m < 2:
        raise ValueError(f"model: expected at least two outputs (the planar position), got m = {model.m}")
    if isinstance(horizon_steps, (int, float)) and not isinstance(horizon_steps, bool) and horizon_steps == math.inf:
        horizon = math.inf
    else:
        horizon = check_real("horizon_steps", horizon_steps, low=0.0, low_open=True)
    return _bound(detection, model, horizon)


@dataclasses.dataclass(frozen=True)
class Stealthy:
    """A stealthy deception (type 1): a ramp at the largest rate the detectors allow, up to their reach.

    Parameters
    ----------
    targets : sequence of int
        0-based robot indices; each draws its own direction at onset.
    start_s : float
        Onset (s).
    end_s : float or None
        End (s, exclusive); ``None`` lasts to the end of the run. A finite window lets the attack use
        the CUSUMs' thresholds over its length (:func:`stealthy_bound`'s ``horizon_steps``).
    detection : DetectionConfig
        The detectors the attacker knows (the team's).
    model : LTIModel
        The robots' filter model.
    fraction : float
        Share of the bound used, in (0, 1]: rate and reach are both ``fraction`` times the bound's.
    reach_m : float or None
        Largest bias (m) instead of the DoA check's reach (required with ``doa_model="legacy"``).
    """

    targets: tuple[int, ...]
    start_s: float
    end_s: float | None = None
    detection: DetectionConfig = dataclasses.field(default_factory=DetectionConfig)
    model: LTIModel = dataclasses.field(default_factory=LTIModel.robotarium)
    fraction: float = 1.0
    reach_m: float | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "targets", check_targets(self.targets))
        start, end = check_window(self.start_s, self.end_s)
        object.__setattr__(self, "start_s", start)
        object.__setattr__(self, "end_s", end)
        if not isinstance(self.detection, DetectionConfig):
            raise TypeError(f"detection: expected a DetectionConfig, got {type(self.detection).__name__}")
        if not isinstance(self.model, LTIModel):
            raise TypeError(f"model: expected an LTIModel, got {type(self.model).__name__}")
        object.__setattr__(self, "fraction", check_real("fraction", self.fraction, low=0.0, high=1.0, low_open=True))
        if self.reach_m is not None:
            object.__setattr__(self, "reach_m", check_real("reach_m", self.reach_m, low=0.0, low_open=True, high=10.0))
        elif self.detection.doa_model != "isolation":
            raise ValueError(
                f"reach_m: the DoA reach is derived for doa_model='isolation' (the 'legacy' check's depends on the "
                f"neighbours' geometry), got doa_model={self.detection.doa_model!r} and no reach_m"
            )

    def bound(self, dt: float) -> StealthyBound:
        """The bound this attack runs at (its window's horizon at control step ``dt`` s)."""
        dt = check_real("dt", dt, low=0.0, low_open=True)
        horizon = math.inf if self.end_s is None else max(1.0, (self.end_s - self.start_s) / dt)
        return stealthy_bound(self.detection, self.model, horizon_steps=horizon)

    def ramp(self, dt: float) -> tuple[float, float]:
        """``(magnitude_m, ramp_steps)`` of the ramp it compiles into at control step ``dt`` s."""
        b = self.bound(dt)
        reach = self.fraction * b.reach_m if self.reach_m is None else self.reach_m
        if not math.isfinite(reach):
            raise ValueError(
                f"reach_m: the detectors {self.detection} set no finite reach (the DoA check fires without "
                "attack in expectation); give reach_m"
            )
        rate = self.fraction * b.rate_m_per_step
        return reach, (max(1.0, reach / rate) if rate > 0.0 else 1.0)
