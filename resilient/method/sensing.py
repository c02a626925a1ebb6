"""The sensor layer and the physical (radio) layer.

* :func:`measure` - the position sensor ``y = C x + v``, ``v ~ N(0, R)``
  (stream ``"measurement"``), applied to the true single-integrator points.
* :func:`bearings` - direction of arrival (DoA) of robot ``j``'s signal
  measured at robot ``i``: the true bearing plus ``N(0, doa_sigma_rad^2)``
  noise (stream ``"doa"``).
* :func:`received_power` - received signal strength of ``j`` at ``i``:
  log-distance path loss with log-normal shadowing (stream ``"rss"``),
  ``RSS = C0 - 10 n log10(max(s d, 1)) + X``, ``X ~ N(0, shadowing_db^2)``,
  ``P = 1e-3 * 10^(RSS / 10)`` W.
* :func:`physical_measurements` - both of the above, drawn once per step, so
  the detector's DoA check and protocol P1 use the same measured bearings.
* :func:`range_from_power` - the path-loss model inverted: the range a
  received power implies (m), with log-normal error of standard deviation
  ``ChannelConfig.log_range_sigma`` in ``ln`` range (0.307 for the SPEC's
  channel: about +-31 %).

The physical layer is computed from the *true* positions: an attacker that
corrupts the position data cannot change where a radio signal comes from.

Arrays: positions ``(..., N, 2)``; pairwise ``(..., N, N)`` with ``[i, j]``
what robot ``i`` measures about robot ``j``. The diagonal (a robot about
itself) is not a measurement: it is set to 0 rad / 0 W.

This module runs on the testbed: standard library and numpy only.
"""

from __future__ import annotations

import dataclasses
from typing import NamedTuple, cast

import numpy as np

from .model import LTIModel
from .streams import Streams
from .validation import as_float_array, check_real

__all__ = [
    "ChannelConfig",
    "PhysicalMeasurements",
    "measure",
    "measure_kernel",
    "sensor_matrices",
    "true_bearings",
    "bearings",
    "received_power",
    "physical_measurements",
    "range_from_power",
    "range_from_power_kernel",
    "physical_measurements_kernel",
    "wrap_angle",
]


@dataclasses.dataclass(frozen=True)
class ChannelConfig:
    """Radio channel of the physical layer (SPEC: "Protocol 1").

    Parameters
    ----------
    doa_sigma_rad : float
        Standard deviation of the DoA measurement noise (rad); 0.1 per SPEC.
    c0_dbm : float
        Received power at the reference distance (dBm); -20 per SPEC.
    path_loss_exponent : float
        Log-distance path-loss exponent n; 3 per SPEC.
    shadowing_db : float
        Standard deviation of log-normal shadowing (dB); 4 per SPEC.
    distance_scale : float
        Scale s from arena metres to radio metres, ``d_radio = s d``; 50 per SPEC
        (the arena is small: without it all links would be at the reference distance).
    p_tau_w : float
        Received-power threshold of the weights ``1 / (P - P_tau)`` (W); 1e-13 per SPEC.
    """

    doa_sigma_rad: float = 0.1
    c0_dbm: float = -20.0
    path_loss_exponent: float = 3.0
    shadowing_db: float = 4.0
    distance_scale: float = 50.0
    p_tau_w: float = 1e-13

    @property
    def log_range_sigma(self) -> float:
        """Standard deviation of ``ln`` of a range inverted from received power (shadowing / path loss)."""
        return float(self.shadowing_db * np.log(10.0) / (10.0 * self.path_loss_exponent))

    @property
    def range_floor_m(self) -> float:
        """Shortest distance the path-loss model resolves, ``1 / distance_scale`` (m)."""
        return float(1.0 / self.distance_scale)

    def __post_init__(self) -> None:
        check_real("doa_sigma_rad", self.doa_sigma_rad, low=0.0, high=np.pi)
        check_real("c0_dbm", self.c0_dbm, low=-200.0, high=100.0)
        check_real("path_loss_exponent", self.path_loss_exponent, low=0.0, low_open=True, high=10.0)
        check_real("shadowing_db", self.shadowing_db, low=0.0, high=40.0)
        check_real("distance_scale", self.distance_scale, low=0.0, low_open=True)
        check_real("p_tau_w", self.p_tau_w, low=0.0)


class PhysicalMeasurements(NamedTuple):
    """One step of the physical layer.

    Attributes
    ----------
    bearings : ndarray, shape (..., N, N)
        Measured DoA from robot i to robot j (rad, in (-pi, pi]).
    power : ndarray, shape (..., N, N)
        Received power of j at i (W).
    cos, sin : ndarray, shape (..., N, N), or None
        ``cos(bearings)`` and ``sin(bearings)`` (equal up to rounding: made by
        rotating the true direction by the DoA noise, which is cheaper than
        two trigonometric passes over arbitrary angles); diagonal 1 and 0.
        The DoA check and protocol P1 use them (``None`` when made by hand).
    ranges : ndarray, shape (..., N, N), or None
        ``range_from_power(power)`` (m), bit for bit, when the measured pairs
        were given (``within``): inverted on those pairs while they are at
        hand, instead of a second pass over every pair. ``None`` otherwise.
    """

    bearings: np.ndarray
    power: np.ndarray
    cos: np.ndarray | None = None
    sin: np.ndarray | None = None
    ranges: np.ndarray | None = None


def wrap_angle(a: np.ndarray) -> np.ndarray:
    """Wrap angles (rad) to (-pi, pi]."""
    a = np.asarray(a, dtype=float)
    top = np.abs(a).max() if a.size else 0.0  # NaN propagates: the modulo below handles it
    if top < np.pi:
        # Already inside (the usual case for a handful of bearings): the passes below would
        # leave every entry as it is.
        return a.copy()
    if top < 3.0 * np.pi:
        # One turn at most (a bearing plus noise): two compare-and-shift passes, several
        # times cheaper than the modulo, and exact for angles already inside.
        out = np.where(a > np.pi, a - 2.0 * np.pi, a)
        np.add(out, 2.0 * np.pi, out=out, where=out <= -np.pi)
        return out
    out = np.mod(a + np.pi, 2.0 * np.pi) - np.pi
    return np.where(out == -np.pi, np.pi, out)


def _check_layout(name: str, x: np.ndarray, streams: Streams, width: int | None) -> tuple[int, ...]:
    """Check ``x`` is ``(N, width)`` for a single run or ``(B, N, width)`` for a batch; return its leading shape."""
    want_ndim = 2 if streams.batch is None else 3
    if x.ndim != want_ndim or (width is not None and x.shape[-1] != width):
        lead = "" if streams.batch is None else f"{streams.batch}, "
        w = "any" if width is None else str(width)
        raise ValueError(f"{name}: expected shape ({lead}N, {w}) to match the streams, got {x.shape}")
    if streams.batch is not None and x.shape[0] != streams.batch:
        raise ValueError(f"{name}: expected {streams.batch} runs on axis 0 (the streams' batch), got {x.shape[0]}")
    return x.shape[:-1]


def _check_streams(streams: object) -> Streams:
    if not isinstance(streams, Streams):
        raise TypeError(f"streams: expected a resilient.method.streams.Streams, got {type(streams).__name__}")
    return streams


def _check_channel(channel: object) -> ChannelConfig:
    if not isinstance(channel, ChannelConfig):
        raise TypeError(f"channel: expected a ChannelConfig, got {type(channel).__name__}")
    return channel


def measure(x: np.ndarray, model: LTIModel, streams: Streams) -> np.ndarray:
    """Position sensor: ``y = C x + v`` with ``v ~ N(0, R)`` (stream ``"measurement"``).

    Parameters
    ----------
    x : array_like, shape (N, n) or (B, N, n)
        True states (m), batch axis present iff ``streams`` is a batch.
    model : LTIModel
    streams : Streams

    Returns
    -------
    ndarray, shape (..., N, m)
        Measurements (m).
    """
    if not isinstance(model, LTIModel):
        raise TypeError(f"model: expected an LTIModel, got {type(model).__name__}")
    streams = _check_streams(streams)
    x = as_float_array("x", x)
    _check_layout("x", x, streams, model.n)
    return measure_kernel(x, *sensor_matrices(model), streams)


def sensor_matrices(model: LTIModel) -> tuple[np.ndarray, np.ndarray]:
    """``(C', L')`` of the position sensor, ``L L' = R``: what :func:`measure_kernel` needs, built once per sensor."""
    return model.C.T, _chol(model.R).T


def measure_kernel(x: np.ndarray, c_t: np.ndarray, l_t: np.ndarray, streams: Streams) -> np.ndarray:
    """:func:`measure` on a checked float64 ``x`` with :func:`sensor_matrices` (the simulation's form)."""
    z = streams.normal("measurement", (x.shape[-2], c_t.shape[1]))
    return x @ c_t + z @ l_t


def _chol(R: np.ndarray) -> np.ndarray:
    # Diagonal R (the default) gets an exact square root so noise is sqrt(r) * z bit for bit.
    if np.count_nonzero(R - np.diag(np.diagonal(R))) == 0:
        return np.diag(np.sqrt(np.diagonal(R)))
    return np.linalg.cholesky(R)


def true_bearings(x_true: np.ndarray) -> np.ndarray:
    """Noise-free bearing from robot i to robot j (rad), ``atan2(y_j - y_i, x_j - x_i)``.

    Parameters
    ----------
    x_true : array_like, shape (..., N, 2)

    Returns
    -------
    ndarray, shape (..., N, N)
        Diagonal set to 0.
    """
    x = as_float_array("x_true", x_true, trailing=(None, 2), min_ndim=2)
    d = x[..., None, :, :] - x[..., :, None, :]  # [i, j] = x_j - x_i
    th = np.arctan2(d[..., 1], d[..., 0])
    n = x.shape[-2]
    th[..., np.arange(n), np.arange(n)] = 0.0
    return th


def bearings(x_true: np.ndarray, streams: Streams, channel: ChannelConfig = ChannelConfig()) -> np.ndarray:
    """Measured DoA from robot i to robot j: true bearing + ``N(0, doa_sigma_rad^2)`` (stream ``"doa"``).

    Parameters
    ----------
    x_true : array_like, shape (N, 2) or (B, N, 2)
        True positions (m).
    streams : Streams
    channel : ChannelConfig

    Returns
    -------
    ndarray, shape (..., N, N)
        Bearings (rad) in (-pi, pi]; diagonal 0.
    """
    return physical_measurements(x_true, streams, channel, power=False).bearings


def received_power(x_true: np.ndarray, streams: Streams, channel: ChannelConfig = ChannelConfig()) -> np.ndarray:
    """Received power of robot j's signal at robot i (W), log-distance path loss with shadowing (stream ``"rss"``).

    Parameters
    ----------
    x_true : array_like, shape (N, 2) or (B, N, 2)
        True positions (m).
    streams : Streams
    channel : ChannelConfig

    Returns
    -------
    ndarray, shape (..., N, N)
        Power (W); diagonal 0.
    """
    return physical_measurements(x_true, streams, channel, doa=False).power


def physical_measurements(
    x_true: np.ndarray,
    streams: Streams,
    channel: ChannelConfig = ChannelConfig(),
    *,
    doa: bool = True,
    power: bool = True,
    within: np.ndarray | None = None,
) -> PhysicalMeasurements:
    """Draw one step of the physical layer: DoA bearings and received power.

    Parameters
    ----------
    x_true : array_like, shape (N, 2) or (B, N, 2)
        True positions (m).
    streams : Streams
        Draws from ``"doa"`` and ``"rss"`` (one ``(N, N)`` normal each per call).
    channel : ChannelConfig
    doa, power : bool
        Compute (and draw) only the parts needed; the other field is ``None``.
    within : numpy.ndarray of bool, shape (..., N, N), optional
        The pairs that are measured (e.g. the disk graph of ``x_true``): only
        they are computed, the others hold "no measurement" as the diagonal
        does (0 rad, cos 1, sin 0, 0 W). The draws are the same either way
        (every pair's noise is drawn), and a measured pair's numbers are the
        same bit for bit as without ``within``.

    Returns
    -------
    PhysicalMeasurements
    """
    streams = _check_streams(streams)
    channel = _check_channel(channel)
    x = as_float_array("x_true", x_true)
    _check_layout("x_true", x, streams, 2)
    n = x.shape[-2]
    if within is not None:
        within = np.asarray(within)
        if within.dtype != np.bool_ or within.shape != x.shape[:-1] + (n,):
            raise ValueError(
                f"within: expected a bool array of shape {x.shape[:-1] + (n,)}, got {within.dtype} {within.shape}"
            )
        within = within & ~np.eye(n, dtype=bool)  # a robot never measures itself
    return physical_measurements_kernel(x, streams, channel, doa=doa, power=power, within=within)


def physical_measurements_kernel(
    x: np.ndarray,
    streams: Streams,
    channel: ChannelConfig,
    *,
    doa: bool = True,
    power: bool = True,
    within: np.ndarray | None = None,
) -> PhysicalMeasurements:
    """:func:`physical_measurements` on checked arguments (the team step's form).

    ``x`` float64 ``(N, 2)`` or ``(B, N, 2)`` matching ``streams``; ``within``
    a bool ``(..., N, N)`` without self pairs (a disk graph), or None. The
    same draws and numbers.
    """
    n = x.shape[-2]
    # Draws first (whole batch, so the numbers do not depend on the blocks below).
    doa_noise = streams.normal("doa", (n, n)) if doa else None
    rss_noise = streams.normal("rss", (n, n)) if power else None
    if within is not None:
        return _physical_pairs(x, doa_noise, rss_noise, channel, within)
    shape = x.shape[:-1] + (n,)
    beta = np.empty(shape) if doa else None
    c = np.empty(shape) if doa else None
    s = np.empty(shape) if doa else None
    pw = np.empty(shape) if power else None
    if x.ndim == 2:
        _physical_block(x, doa_noise, rss_noise, channel, beta, c, s, pw)
    else:
        # Blocks of runs whose (runs, N, N) temporaries stay in cache: this runs every
        # step on every pair of every run of a sweep batch.
        block = max(1, _BLOCK_ELEMENTS // (n * n))
        for lo in range(0, x.shape[0], block):
            b = slice(lo, lo + block)
            _physical_block(
                x[b], None if doa_noise is None else doa_noise[b], None if rss_noise is None else rss_noise[b],
                channel, *(None if a is None else a[b] for a in (beta, c, s, pw)),
            )
    # None where the caller asked for no bearings / no power.
    return PhysicalMeasurements(bearings=cast(np.ndarray, beta), power=cast(np.ndarray, pw), cos=c, sin=s)


# Pairwise entries per block of runs (256 KiB of float64 per temporary).
_BLOCK_ELEMENTS = 32768


def _physical_pairs(x, doa_noise, rss_noise, channel, within) -> PhysicalMeasurements:
    """The physical layer on the pairs of ``within`` only (unchecked kernel of ``physical_measurements``).

    The same operations in the same order as :func:`_physical_block`, on the
    measured pairs gathered into flat arrays (a sweep's disk graph holds a
    quarter to all of the pairs): elementwise the numbers are the same bit for
    bit; the transcendental passes (the cost) run on those pairs only.
    Integer gathers (``take``/``put``), several times cheaper than boolean masks.
    """
    n = x.shape[-2]
    shape = x.shape[:-1] + (n,)
    idx = np.flatnonzero(within)  # no self pairs (the caller's contract)
    row, j = np.divmod(idx, n)  # row: flat (run, i), the measuring robot
    col = j if x.ndim == 2 else row - row % n + j  # flat (run, j): the robot measured
    xy = x.reshape(-1, 2)
    d = xy.take(col, axis=0)  # x_j - x_i
    d -= xy.take(row, axis=0)
    dx, dy = d.T.copy()  # contiguous rows: every pass below runs on contiguous arrays, as before
    dist = dx * dx
    dist += dy * dy
    np.sqrt(dist, out=dist)
    beta = c = s = pw = None
    if doa_noise is not None:
        noise = doa_noise.take(idx)  # take on the flattened (C-order) draws
        noise *= channel.doa_sigma_rad
        th = np.arctan2(dy, dx)
        th += noise
        beta = np.zeros(shape)
        beta.ravel()[idx] = wrap_angle(th)
        cv, sv = _bearing_units(dx, dy, dist, noise)
        c, s = np.ones(shape), np.zeros(shape)
        c.ravel()[idx] = cv
        s.ravel()[idx] = sv
    rho = None
    if rss_noise is not None:
        shadow = rss_noise.take(idx)
        shadow *= channel.shadowing_db
        pw = np.zeros(shape)
        pw_heard = _received_power(dist, shadow, channel)
        pw.ravel()[idx] = pw_heard
        # The detector's ranges from these powers, on the same flat pairs. range_from_power
        # inverts the entries > 0 W: every measured pair unless its power underflowed (then
        # the full pass decides, as it would).
        if (pw_heard > 0.0).all():
            rho = np.zeros(shape)
            rho.ravel()[idx] = _ranges_of(pw_heard, channel)
        else:
            rho = range_from_power_kernel(pw, channel)
    return PhysicalMeasurements(bearings=cast(np.ndarray, beta), power=cast(np.ndarray, pw), cos=c, sin=s, ranges=rho)


def _physical_block(x, doa_noise, rss_noise, channel, beta, c, s, pw) -> None:
    """Physical layer of a block of runs into the preallocated outputs (unchecked kernel)."""
    n = x.shape[-2]
    diag = (np.arange(n), np.arange(n))
    dx = x[..., None, :, 0] - x[..., :, None, 0]  # [i, j] = x_j - x_i
    dy = x[..., None, :, 1] - x[..., :, None, 1]
    dist = dx * dx
    dist += dy * dy
    np.sqrt(dist, out=dist)
    if beta is not None:
        noise = channel.doa_sigma_rad * doa_noise
        th = np.arctan2(dy, dx)
        th += noise
        beta[...] = wrap_angle(th)
        beta[..., diag[0], diag[1]] = 0.0
        # Unit vector of the measured bearing: the true direction (dx, dy) / d rotated by
        # the noise (small angles: cheap cos/sin). Coincident robots point along +x, as
        # atan2(0, 0) = 0 does.
        c[...], s[...] = _bearing_units(dx, dy, dist, noise)
        c[..., diag[0], diag[1]] = 1.0
        s[..., diag[0], diag[1]] = 0.0
    if pw is not None:
        _received_power(dist, channel.shadowing_db * rss_noise, channel, out=pw)
        pw[..., diag[0], diag[1]] = 0.0


def _bearing_units(dx, dy, dist, noise):
    """Unit vectors ``(cos, sin)`` of the measured bearings: the true direction rotated by the noise (rad).

    The true direction is ``(dx, dy) / dist``, rotated with the noise's cos/sin
    (cheaper than trigonometry of the noisy angle). Coincident robots point
    along +x, as ``atan2(0, 0) = 0`` does. New arrays of the inputs' shape.
    """
    apart = dist > 0.0
    # No coincident pair (the usual case): the plain quotient, the same numbers as the masked one.
    inv = 1.0 / dist if apart.all() else np.divide(1.0, dist, out=np.zeros_like(dist), where=apart)
    ux = dx * inv
    ux += ~apart
    uy = dy * inv
    cn, sn = np.cos(noise), np.sin(noise)
    cv = ux * cn
    cv -= uy * sn
    sv = uy * cn
    sv += ux * sn
    return cv, sv


def _received_power(dist, shadow_db, channel, out=None):
    """Received power (W) at distances ``dist`` (m, overwritten) with shadowing ``shadow_db`` (dB)."""
    dist *= channel.distance_scale
    np.maximum(dist, 1.0, out=dist)
    rss = np.log10(dist, out=dist)
    rss *= -10.0 * channel.path_loss_exponent
    rss += channel.c0_dbm
    rss += shadow_db
    # P = 1e-3 10^(RSS / 10) W, through exp (several times cheaper than a power of 10).
    rss *= np.log(10.0) / 10.0
    pw = np.exp(rss, out=rss if out is None else out)
    pw *= 1e-3
    return pw


def range_from_power(power: np.ndarray, channel: ChannelConfig = ChannelConfig()) -> np.ndarray:
    """Invert the path-loss model: the range (m) a received power implies.

    ``rho = 10^((C0 - RSS) / (10 n)) / s`` with ``RSS = 10 log10(P / 1 mW)``
    dBm, so that ``ln rho = ln max(d, 1/s) + X ln(10) / (10 n)`` with the
    shadowing ``X ~ N(0, shadowing_db^2)``: unbiased in log range, with
    standard deviation ``channel.log_range_sigma``.

    Parameters
    ----------
    power : array_like, shape (..., N, N)
        Received power (W), e.g. ``physical_measurements(...).power``; entries
        ``<= 0`` (the diagonal: no measurement) give 0.
    channel : ChannelConfig

    Returns
    -------
    ndarray, shape (..., N, N)
        Ranges (m); 0 where there was no measurement.
    """
    channel = _check_channel(channel)
    p = as_float_array("power", power, min_ndim=2)
    if p.shape[-1] != p.shape[-2]:
        raise ValueError(f"power: expected a pairwise array (..., N, N), got {p.shape}")
    return range_from_power_kernel(p, channel)


def range_from_power_kernel(p: np.ndarray, channel: ChannelConfig) -> np.ndarray:
    """:func:`range_from_power` on a checked float64 pairwise ``p`` (the detector's form)."""
    # rho = 10^((C0 - 10 log10(P / 1 mW)) / (10 n)) / s, as exp(ln K - ln(P) / n): one log, one exp,
    # on the measured entries only (a sweep's pairs out of range hold 0 W).
    idx = np.flatnonzero(p > 0.0)
    rho = np.zeros(p.shape)
    rho.ravel()[idx] = _ranges_of(np.ascontiguousarray(p).ravel().take(idx), channel)
    return rho


def _ranges_of(p_heard: np.ndarray, channel: ChannelConfig) -> np.ndarray:
    """Ranges (m) of flat, contiguous powers ``> 0`` W: ``exp(ln K - ln(P) / n)``, into a new array."""
    n = channel.path_loss_exponent
    ln_k = (channel.c0_dbm - 30.0) * np.log(10.0) / (10.0 * n) - np.log(channel.distance_scale)
    rho_heard = np.log(p_heard)
    rho_heard *= -1.0 / n
    rho_heard += ln_k
    np.exp(rho_heard, out=rho_heard)
    return rho_heard
