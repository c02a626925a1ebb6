"""The team: one control step tying parts 1 and 2 together, per script or batched over runs.

One step (:func:`team_step`, pure: state in, state out), for every robot of
one run (arrays ``(N, ...)``) or of a batch of runs (``(B, N, ...)``)::

    y_a, stale  (from the sensor and attack layers)
      -> Kalman filter (estimation.kalman_step, or filterpy's KalmanBank in Team)
      -> disk graph from the true positions (network.disk_adjacency), message delivery
      -> physical layer: DoA bearings and received power (sensing.physical_measurements)
      -> detectors (detection.detect): alarms, own flag
      -> defence:
           "none"      P0 only
           "wmsr"      W-MSR with parameter F (protocols.wmsr_velocity)
           "switching" supervisor (one-hop flags, dwell) -> P0 / P1 / P2 leader / P2 follower
      -> velocity u (N, 2), speed-limited

The physical layer and the detectors run under every defence, so alarm
statistics are comparable across defences and a run draws the same random
numbers whatever its defence (common random numbers).

:class:`Team` is the stateful form for experiment scripts (filterpy's
KalmanBank for the estimates, the same :func:`team_step` for the rest);
:func:`simulate` runs the single-integrator team (no collision avoidance, as
in the paper's simulations) batched over runs in lock-step, or the unicycle
behind rps's barrier certificate (``dynamics="unicycle"``).

This module runs on the testbed: standard library, numpy, and the part-1
modules (filterpy inside :class:`Team`); rps is imported only for
``dynamics="unicycle"``.
"""

from __future__ import annotations

import dataclasses
import logging
from collections.abc import Sequence
from typing import Any, NamedTuple

import numpy as np

from . import network, protocols
from . import supervisor as sv
from ._validate import as_float_array, check_bool, check_choice, check_int, check_probability, check_real
from .attacks import AttackPlan, attack_commands, attack_measurements, init_attack_state
from .constants import DEFENCES, TIME_STEP
from .detection import DetectionConfig, DetectorState, detect, init_detector_state
from .estimation import Innovation, kalman_step
from .metrics import DetectionTally, consensus_error, consensus_held, hold_steps, phi
from .model import LTIModel
from .protocols import ProtocolConfig
from .sensing import ChannelConfig, PhysicalMeasurements, measure, physical_measurements
from .streams import Streams
from .supervisor import SupervisorConfig, SupervisorState

__all__ = [
    "DEFENCES",
    "DYNAMICS",
    "CRITERIA",
    "TeamConfig",
    "TeamState",
    "StepRecord",
    "SimResult",
    "init_team_state",
    "team_step",
    "Team",
    "simulate",
]

logger = logging.getLogger("resilient.team")

#: Plant models of :func:`simulate`.
DYNAMICS = ("si", "unicycle")
#: Consensus criteria: every pair within tol, or every robot within tol of the centroid.
CRITERIA = ("auto", "pairwise", "centroid")



@dataclasses.dataclass(frozen=True)
class TeamConfig:
    """Everything the team step needs.

    Parameters
    ----------
    model : LTIModel
        Robot model (default: the paper's single integrator at dt = 0.033 s).
        The team layer needs planar positions: ``n = m = p = 2``.
    channel : ChannelConfig
        Physical layer (DoA, RSS).
    detection : DetectionConfig
        Detectors.
    protocol : ProtocolConfig
        Protocol gains and limits.
    supervisor : SupervisorConfig
        Switching supervisor (its ``dt`` must equal ``dt``).
    defence : {"none", "wmsr", "switching"}
        Which defence runs.
    radius : float
        Sensing / communication range (m).
    packet_loss : float
        Nominal probability that a message between robots is lost (stream
        ``"packet_loss"``); 0 draws nothing.
    dt : float
        Control step (s).
    process_noise : bool
        :func:`simulate` adds the model's process noise ``w ~ N(0, Q)``
        (stream ``"process"``) to the single-integrator plant.
    consensus_tol_m : float
        Consensus tolerance (m): the paper's 0.4.
    hold_s : float
        Consensus must hold this long (s), after every attack has started.
    criterion : {"auto", "pairwise", "centroid"}
        ``"auto"``: pairwise for ``dynamics="si"``, centroid with the barrier
        certificate (SPEC "Packing check").
    stall_s : float
        Early end of a hopeless run in :func:`simulate` (s): once every
        scheduled attack has started, a run whose largest distance to the
        centroid has not dropped by ``stall_tol_m`` for ``stall_s`` while
        outside the consensus tolerance and while no robot switched
        protocol ends, without consensus
        (``SimResult.stalled``); an attack window opening or closing restarts
        the clock too. 0 disables the rule (runs then last until consensus or
        ``max_steps``). Default 10 s, the shortest window that changed no
        outcome of our defence in the measurement of docs/method.md ("Team
        and simulation").
    stall_tol_m : float
        Smallest decrease of the centroid spread (m) that counts as progress.
    """

    model: LTIModel = dataclasses.field(default_factory=LTIModel.robotarium)
    channel: ChannelConfig = dataclasses.field(default_factory=ChannelConfig)
    detection: DetectionConfig = dataclasses.field(default_factory=DetectionConfig)
    protocol: ProtocolConfig = dataclasses.field(default_factory=ProtocolConfig)
    supervisor: SupervisorConfig = dataclasses.field(default_factory=SupervisorConfig)
    defence: str = "switching"
    radius: float = 0.8
    packet_loss: float = 0.0
    dt: float = TIME_STEP
    process_noise: bool = False
    consensus_tol_m: float = 0.4
    hold_s: float = 1.0
    criterion: str = "auto"
    stall_s: float = 10.0
    stall_tol_m: float = 0.01

    def __post_init__(self) -> None:
        for name, cls in (
            ("model", LTIModel),
            ("channel", ChannelConfig),
            ("detection", DetectionConfig),
            ("protocol", ProtocolConfig),
            ("supervisor", SupervisorConfig),
        ):
            if not isinstance(getattr(self, name), cls):
                raise TypeError(f"{name}: expected a {cls.__name__}, got {type(getattr(self, name)).__name__}")
        m = self.model
        if not (m.n == m.m == m.p == 2):
            raise ValueError(
                f"model: the team needs planar positions and velocities (n = m = p = 2), got n={m.n}, m={m.m}, p={m.p}"
            )
        check_choice("defence", self.defence, DEFENCES)
        object.__setattr__(self, "radius", check_real("radius", self.radius, low=0.0, low_open=True))
        object.__setattr__(self, "packet_loss", check_probability("packet_loss", self.packet_loss))
        object.__setattr__(self, "dt", check_real("dt", self.dt, low=0.0, low_open=True))
        check_bool("process_noise", self.process_noise)
        object.__setattr__(
            self, "consensus_tol_m", check_real("consensus_tol_m", self.consensus_tol_m, low=0.0, low_open=True)
        )
        object.__setattr__(self, "hold_s", check_real("hold_s", self.hold_s, low=0.0))
        check_choice("criterion", self.criterion, CRITERIA)
        object.__setattr__(self, "stall_s", check_real("stall_s", self.stall_s, low=0.0))
        object.__setattr__(self, "stall_tol_m", check_real("stall_tol_m", self.stall_tol_m, low=0.0))
        if abs(self.supervisor.dt - self.dt) > 1e-12:
            raise ValueError(f"supervisor: its dt = {self.supervisor.dt} s differs from the team's dt = {self.dt} s")
        if abs(self.protocol.follower.dt - self.dt) > 1e-12:
            raise ValueError(
                f"protocol: the follower gains were designed for dt = {self.protocol.follower.dt} s, "
                f"the team runs at dt = {self.dt} s (re-run resilient.design.synthesise_gains)"
            )

    @property
    def hold_steps(self) -> int:
        """Consensus hold time in steps (:func:`resilient.metrics.hold_steps`)."""
        return hold_steps(self.hold_s, self.dt)

    @property
    def stall_steps(self) -> int:
        """Stall window in steps (0: the rule is off)."""
        return int(round(self.stall_s / self.dt))

    def check_team_size(self, n_robots: int) -> None:
        """Raise ValueError if the gains do not suit ``n_robots`` (Perron bound, follower design degree)."""
        n_robots = check_int("n_robots", n_robots, low=1)
        self.protocol.check_perron(self.dt, n_robots)
        if n_robots - 1 > self.protocol.follower.max_degree:
            raise ValueError(
                f"n_robots: the follower coupling was designed for at most {self.protocol.follower.max_degree} "
                f"neighbours, a team of {n_robots} can have {n_robots - 1} (re-run synthesise_gains with max_degree)"
            )


class TeamState(NamedTuple):
    """State of the team between steps (leading ``(B,)`` axis in a batch).

    Attributes
    ----------
    k : int
        Steps taken.
    x_post : numpy.ndarray, shape (..., N, 2)
        Kalman estimates after the last step (m).
    u_prev : numpy.ndarray, shape (..., N, 2)
        Velocities of the last step (m/s), for the filter's prediction:
        :func:`team_step` stores the commanded ones; :func:`simulate` replaces
        them with the velocities the plant applied (after the actuator attack,
        and behind the barrier certificate for ``dynamics="unicycle"``).
    detector : DetectorState
    supervisor : SupervisorState
    v_obs : numpy.ndarray, shape (..., N, 2)
        P2 follower protocol states (zero for non-followers).
    """

    k: int
    x_post: np.ndarray
    u_prev: np.ndarray
    detector: DetectorState
    supervisor: SupervisorState
    v_obs: np.ndarray


class StepRecord(NamedTuple):
    """What one step did, per robot (arrays ``(..., N, ...)``): the log of a step.

    Attributes
    ----------
    x_hat, x_prior, residual : numpy.ndarray, shape (..., N, 2)
        Estimate after the update, prediction, innovation (m).
    z, cusum, bernoulli, doa, glr : numpy.ndarray, shape (..., N)
        Detector statistics (``glr``: the bias GLR's ``max_k0 2 ln Lambda``).
    alarm_deception, alarm_dos : numpy.ndarray of bool, shape (..., N)
    flag, mode : numpy.ndarray of int8, shape (..., N)
        Own flag (0/1/2) and protocol run (0 P0, 1 P1, 2 P2 leader, 3 P2 follower, 4 W-MSR).
    u : numpy.ndarray, shape (..., N, 2)
        Commanded velocity (m/s), before any actuator attack.
    n_neighbours : numpy.ndarray of int, shape (..., N)
        Messages received this step.
    tau, h, tau_doa, h_glr : float
        Detector thresholds in force.
    """

    x_hat: np.ndarray
    x_prior: np.ndarray
    residual: np.ndarray
    z: np.ndarray
    cusum: np.ndarray
    bernoulli: np.ndarray
    doa: np.ndarray
    alarm_deception: np.ndarray
    alarm_dos: np.ndarray
    flag: np.ndarray
    mode: np.ndarray
    u: np.ndarray
    n_neighbours: np.ndarray
    tau: float
    h: float
    tau_doa: float
    glr: np.ndarray
    h_glr: float


def _check_config(config: Any) -> TeamConfig:
    if not isinstance(config, TeamConfig):
        raise TypeError(f"config: expected a TeamConfig, got {type(config).__name__}")
    return config


def init_team_state(config: TeamConfig, x0: np.ndarray) -> TeamState:
    """The team's state before the first step.

    Parameters
    ----------
    config : TeamConfig
    x0 : array_like, shape (..., N, 2)
        Initial estimates (m): where the robots are known to start.

    Returns
    -------
    TeamState
    """
    config = _check_config(config)
    x0 = as_float_array("x0", x0, min_ndim=2, trailing=(None, 2))
    if x0.ndim > 3:
        raise ValueError(f"x0: expected shape (N, 2) or (B, N, 2), got {x0.shape}")
    batch, n = x0.shape[:-2], x0.shape[-2]
    config.check_team_size(n)
    return TeamState(
        k=0,
        x_post=x0.copy(),
        u_prev=np.zeros_like(x0),
        detector=init_detector_state(config.detection, batch, n, dt=config.dt, model=config.model),
        supervisor=sv.init_supervisor_state(batch, n),
        v_obs=np.zeros_like(x0),
    )


def _rows_with(mask: np.ndarray) -> np.ndarray | None:
    """Runs of a batch with any robot in ``mask`` (``None`` for one run: it pays as a whole)."""
    return np.nonzero(mask.any(axis=-1))[0] if mask.ndim == 2 else None


def _velocities(
    config: TeamConfig, sup_state: SupervisorState, modes: np.ndarray, x_hat: np.ndarray, received: np.ndarray,
    phys: PhysicalMeasurements, v_obs: np.ndarray,
) -> tuple[np.ndarray, np.ndarray | None]:
    """Velocities of every robot for the modes chosen, before limits (unchecked kernel).

    Returns the velocities and the P2 follower mask (``None`` when no robot
    follows); the followers' observer states are advanced by the caller with
    the velocity finally commanded (after the speed limit and the link guard).
    """
    pc = config.protocol
    if config.defence == "none":
        return protocols.consensus_kernel(x_hat, x_hat, received, pc.kappa), None
    if config.defence == "wmsr":
        return protocols.wmsr_kernel(x_hat, x_hat, received, pc.wmsr_f, pc.kappa), None
    u = protocols.consensus_kernel(x_hat, x_hat, received, pc.kappa)
    p1 = modes == sv.P1
    if p1.any():
        live = sv.own_flags_live(config.supervisor, sup_state)[..., 0]
        rows = _rows_with(p1)
        if rows is not None:
            # Only the runs with a robot in P1 pay for the bearing protocol.
            rec = received[rows]
            flagged = rec & live[rows][:, None, :]  # [i, j]: j broadcasts a live deception flag
            u1 = protocols.bearing_kernel(
                (phys.cos[rows], phys.sin[rows]), phys.power[rows], rec, flagged, pc.trust, pc.v_b, config.channel.p_tau_w
            )
            u[rows] = np.where(p1[rows][..., None], u1, u[rows])
        else:
            flagged = received & live[None, :]
            u1 = protocols.bearing_kernel((phys.cos, phys.sin), phys.power, received, flagged, pc.trust, pc.v_b, config.channel.p_tau_w)
            u = np.where(p1[..., None], u1, u)
    follower = modes == sv.P2_FOLLOWER
    if not follower.any():
        return u, None
    # P2 leaders: P0 over their leader neighbours at weight 1 and their follower
    # neighbours at leader_follower_weight (0 is the paper's "leaders only"; see
    # docs/method.md for why the default keeps a weak link).
    rows = _rows_with(follower)
    sub = (slice(None),) if rows is None else (rows,)
    fol, rec, xh = follower[sub], received[sub], x_hat[sub]
    w_f = pc.leader_follower_weight
    if w_f > 0.0:
        links = np.where(rec, np.where(fol[..., None, :], w_f, 1.0), 0.0)
    else:
        links = rec & ~fol[..., None, :]
    u2 = protocols.consensus_kernel(xh, xh, links, pc.kappa)
    u2 = np.where((modes[sub] == sv.P2_LEADER)[..., None], u2, u[sub])
    uf = protocols.follower_input_kernel(v_obs[sub], fol, pc.follower, pc.v_max)
    u[sub] = np.where(fol[..., None], uf, u2)
    return u, follower


def _step_core(
    config: TeamConfig,
    state: TeamState,
    y_a: np.ndarray,
    stale: np.ndarray,
    x_true: np.ndarray,
    streams: Streams,
    innovation: Innovation | None,
) -> tuple[np.ndarray, TeamState, StepRecord]:
    model = config.model
    steady = model.steady_state()
    inn = innovation if innovation is not None else kalman_step(steady, model, state.x_post, state.u_prev, y_a, stale)
    x_hat = inn.x_post
    adjacency = network.disk_adjacency(x_true, config.radius)
    received = network.deliver(adjacency, streams, config.packet_loss)
    phys = physical_measurements(x_true, streams, config.channel)
    det_state, det = detect(
        config.detection, state.detector, inn.r, steady.S_inv, stale, phys.bearings, x_hat, received,
        power=phys.power, channel=config.channel, directions=(phys.cos, phys.sin),
    )
    if config.defence == "switching":
        sup_state, modes = sv.supervise_kernel(config.supervisor.dwell_steps, state.supervisor, det.flag, received)
    else:
        sup_state = state.supervisor
        modes = np.full(det.flag.shape, sv.P0 if config.defence == "none" else sv.WMSR, dtype=np.int8)
    u, follower = _velocities(config, sup_state, modes, x_hat, received, phys, state.v_obs)
    u = protocols.limit_kernel(u, config.protocol.v_max)
    if config.protocol.link_margin >= 0.0:
        # Keep links of every position-based protocol; P1 (bearings) keeps its own
        # far-neighbour weighting and must not read exchanged positions.
        guarded = protocols.preserve_kernel(u, x_hat, received, config.radius - config.protocol.link_margin, config.dt)
        u = np.where((modes == sv.P1)[..., None], u, guarded)
    if follower is None:
        v_next = np.zeros_like(state.v_obs)
    else:
        # The observer integrates what was finally commanded (after limit and guard).
        m = config.model
        v_next = protocols.follower_update_kernel(
            state.v_obs, u, x_hat @ m.C.T, received, follower, m.A, m.B, m.C, config.protocol.follower
        )
    if not np.all(np.isfinite(u)):
        bad = np.argwhere(~np.isfinite(u))[0]
        where = f"run {bad[0]}, robot {bad[1]}" if u.ndim == 3 else f"robot {bad[0]}"
        raise FloatingPointError(f"u: non-finite velocity for {where} at step {state.k}")
    new = TeamState(
        k=state.k + 1, x_post=x_hat, u_prev=u, detector=det_state, supervisor=sup_state, v_obs=v_next
    )
    rec = StepRecord(
        x_hat=x_hat,
        x_prior=inn.x_prior,
        residual=inn.r,
        z=det.z,
        cusum=det.cusum,
        bernoulli=det.bernoulli,
        doa=det.doa,
        alarm_deception=det.alarm_deception,
        alarm_dos=det.alarm_dos,
        flag=det.flag,
        mode=modes,
        u=u,
        n_neighbours=received.sum(axis=-1),
        tau=det.tau,
        h=det.h,
        tau_doa=det.tau_doa,
        glr=det.glr,
        h_glr=det.h_glr,
    )
    return u, new, rec


def team_step(
    config: TeamConfig,
    state: TeamState,
    y_a: np.ndarray,
    stale: np.ndarray,
    x_true: np.ndarray,
    streams: Streams,
    *,
    innovation: Innovation | None = None,
) -> tuple[np.ndarray, TeamState, StepRecord]:
    """One control step of every robot (pure: returns the new state).

    Parameters
    ----------
    config : TeamConfig
    state : TeamState
        From :func:`init_team_state` or the previous step.
    y_a : array_like, shape (..., N, 2)
        Samples delivered by the attack layer (m).
    stale : numpy.ndarray of bool, shape (..., N)
        Which samples are stale (sequence numbers).
    x_true : array_like, shape (..., N, 2)
        True positions (m): the physical layer (disk graph, bearings, power)
        only; no protocol reads them.
    streams : Streams
        Draws ``"doa"``, ``"rss"`` (and ``"packet_loss"`` if enabled).
    innovation : Innovation, optional
        This step's filter output computed elsewhere (:class:`Team` passes
        filterpy's); by default :func:`resilient.estimation.kalman_step`.

    Returns
    -------
    u : numpy.ndarray, shape (..., N, 2)
        Commanded single-integrator velocities (m/s).
    state : TeamState
    record : StepRecord

    Raises
    ------
    FloatingPointError
        If a velocity is not finite (naming run, robot and step).
    """
    config = _check_config(config)
    if not isinstance(state, TeamState):
        raise TypeError(f"state: expected a TeamState (init_team_state), got {type(state).__name__}")
    shape = state.x_post.shape
    y_a = as_float_array("y_a", y_a, shape=shape)
    x_true = as_float_array("x_true", x_true, shape=shape)
    stale = np.asarray(stale)
    if stale.dtype != np.bool_ or stale.shape != shape[:-1]:
        raise ValueError(f"stale: expected a bool array of shape {shape[:-1]}, got {stale.dtype} {stale.shape}")
    if not isinstance(streams, Streams):
        raise TypeError(f"streams: expected a Streams, got {type(streams).__name__}")
    want = None if len(shape) == 2 else shape[0]
    if streams.batch != want:
        raise ValueError(f"streams: expected batch {want} to match the state, got {streams.batch}")
    if innovation is not None and not isinstance(innovation, Innovation):
        raise TypeError(f"innovation: expected an Innovation, got {type(innovation).__name__}")
    return _step_core(config, state, y_a, stale, x_true, streams, innovation)


# ---------------------------------------------------------------------------
# Per-script form


_LOG_FIELDS = (
    "x_hat", "residual", "u", "cusum", "bernoulli", "doa", "glr", "alarm_deception", "alarm_dos", "flag", "mode"
)


class Team:
    """The team of one run, stateful, for an experiment script.

    Parameters
    ----------
    config : TeamConfig
    n_robots : int
    x0 : array_like, shape (N, 2)
        Initial estimates (m), e.g. the SI points of the initial poses.
    rng : numpy.random.Generator or Streams
        Randomness of the physical layer (streams ``"doa"``, ``"rss"``,
        ``"packet_loss"``); pass the run's :class:`Streams` to share it with
        the sensor and attack layers.

    Notes
    -----
    Estimation uses filterpy's :class:`resilient.estimation.KalmanBank`; every
    other piece is :func:`team_step`, the code the batched :func:`simulate` runs.
    """

    def __init__(self, config: TeamConfig, n_robots: int, x0: np.ndarray, rng: np.random.Generator | Streams):
        from .estimation import KalmanBank

        self.config = _check_config(config)
        n = check_int("n_robots", n_robots, low=1)
        x0 = as_float_array("x0", x0, shape=(n, 2))
        if isinstance(rng, Streams):
            if rng.batch is not None:
                raise ValueError(f"rng: expected a single-run Streams, got a batch of {rng.batch}")
            self.streams = rng
        else:
            self.streams = Streams(rng)
        self.state = init_team_state(config, x0)
        self.bank = KalmanBank(config.model, x0)
        self._records: list[StepRecord] = []
        self._inputs: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []

    @property
    def n_robots(self) -> int:
        """N."""
        return int(self.state.x_post.shape[0])

    @property
    def modes(self) -> np.ndarray:
        """Modes of the last step ``(N,)`` int8 (zeros before the first step)."""
        return self._records[-1].mode if self._records else np.zeros(self.n_robots, np.int8)

    def step(
        self, y_a: np.ndarray, stale: np.ndarray, x_true: np.ndarray, u_applied: np.ndarray | None = None
    ) -> np.ndarray:
        """Advance one step.

        Parameters
        ----------
        y_a : array_like, shape (N, 2)
            Samples from the attack layer (m).
        stale : array_like of bool, shape (N,)
        x_true : array_like, shape (N, 2)
            True SI points (physical layer only).
        u_applied : array_like, shape (N, 2), optional
            The single-integrator velocity each robot actually applied since
            the previous step (m/s): the previous command after the actuator
            attack and, behind the barrier certificate, the certified unicycle
            command mapped back to the SI point (``uni_to_si``, or the SI
            point's displacement over the step divided by ``dt``). The filter
            predicts with it. Default: the velocity this object returned at
            the previous step (zero at the first), right only when nothing
            between the team and the wheels changes the command; behind the
            certificate, predicting with the command raises the false-alarm
            rate (measured in docs/detection.md).

        Returns
        -------
        numpy.ndarray, shape (N, 2)
            Commanded SI velocities (m/s).
        """
        n = self.n_robots
        y_a = as_float_array("y_a", y_a, shape=(n, 2))
        x_true = as_float_array("x_true", x_true, shape=(n, 2))
        stale = np.asarray(stale)
        if stale.dtype != np.bool_ or stale.shape != (n,):
            raise ValueError(f"stale: expected a bool array of shape ({n},), got {stale.dtype} {stale.shape}")
        if u_applied is not None:
            u_applied = as_float_array("u_applied", u_applied, shape=(n, 2))
            self.state = self.state._replace(u_prev=u_applied.copy())
        inn = self.bank.step(y_a, self.state.u_prev, stale)
        u, self.state, rec = team_step(self.config, self.state, y_a, stale, x_true, self.streams, innovation=inn)
        self._records.append(rec)
        self._inputs.append((y_a.copy(), stale.copy(), x_true.copy()))
        return u.copy()

    def log(self) -> dict[str, np.ndarray]:
        """Everything logged so far, stacked over steps (keys of the ``.npz`` log schema).

        Returns
        -------
        dict of str to numpy.ndarray
            ``t (K,)``, ``x``, ``y``, ``x_hat``, ``residual``, ``u`` ``(K, N, 2)``;
            ``stale``, ``cusum``, ``bernoulli``, ``doa``, ``glr``, ``alarm_deception``,
            ``alarm_dos``, ``flag``, ``mode``, ``phi`` ``(K, N)``; ``extra_phi_mean (K,)``
            (the team mean of ``phi``, an ``extra_`` key of the schema);
            ``threshold_cusum``, ``threshold_bernoulli``, ``threshold_doa``,
            ``threshold_glr`` scalars.
        """
        n = self.n_robots
        k = len(self._records)
        out: dict[str, np.ndarray] = {"t": np.arange(k) * self.config.dt}
        if k == 0:
            for name in ("x", "y", "x_hat", "residual", "u"):
                out[name] = np.zeros((0, n, 2))
            for name in ("cusum", "bernoulli", "doa", "glr", "phi"):
                out[name] = np.zeros((0, n))
            for name in ("stale", "alarm_deception", "alarm_dos"):
                out[name] = np.zeros((0, n), bool)
            out["flag"] = np.zeros((0, n), np.int8)
            out["mode"] = np.zeros((0, n), np.int8)
            out["extra_phi_mean"] = np.zeros(0)
        else:
            out["x"] = np.stack([i[2] for i in self._inputs])
            out["y"] = np.stack([i[0] for i in self._inputs])
            out["stale"] = np.stack([i[1] for i in self._inputs])
            for name in _LOG_FIELDS:
                out[name] = np.stack([getattr(r, name) for r in self._records])
            out["phi"] = phi(out["x_hat"], out["x"])
            out["extra_phi_mean"] = out["phi"].mean(axis=-1)
        last = self._records[-1] if self._records else None
        det = self.config.detection
        out["threshold_cusum"] = np.array(last.tau if last else det.cusum_threshold)
        out["threshold_bernoulli"] = np.array(last.h if last else det.bernoulli_threshold)
        out["threshold_doa"] = np.array(last.tau_doa if last else det.doa_threshold)
        out["threshold_glr"] = np.array(last.h_glr if last else det.glr_threshold)
        return out


# ---------------------------------------------------------------------------
# Batched simulation


@dataclasses.dataclass(frozen=True, eq=False)
class SimResult:
    """Per-run results of :func:`simulate` (arrays over the B runs, in input order).

    Attributes
    ----------
    criterion : str
        Consensus criterion used ("pairwise" or "centroid"), with ``tol_m``.
    tol_m, hold_s, dt : float
    consensus : numpy.ndarray of bool, shape (B,)
        :func:`resilient.metrics.consensus_held` at the last step (the run ends there).
    time_to_consensus_s : numpy.ndarray, shape (B,)
        Start of the within-tolerance stretch (s); NaN without consensus
        (:func:`resilient.metrics.time_to_consensus` of the positions logged).
    max_pairwise_final_m, max_centroid_final_m : numpy.ndarray, shape (B,)
        Largest pairwise distance / distance to the centroid of the true
        positions at the end (m).
    end_step : numpy.ndarray of int, shape (B,)
        Steps simulated.
    duration_s : numpy.ndarray, shape (B,)
    attacked : numpy.ndarray of bool, shape (B, N)
    n_attacked : numpy.ndarray of int, shape (B,)
    detection_delay_s, detected, first_flag_type, wrong_type : numpy.ndarray, shape (B, N)
        ``delay_s``, ``detected``, ``first_flag_type``, ``wrong_type`` of
        :class:`resilient.metrics.DetectionOutcome` (the definitions are in
        :class:`resilient.metrics.DetectionTally`).
    n_detected : numpy.ndarray of int, shape (B,)
    false_alarms, observed_robot_min, false_alarms_per_robot_min : numpy.ndarray, shape (B,)
        ``false_alarms``, ``exposure_robot_min``, ``false_alarms_per_robot_min`` of the outcome.
    isolated_followers : numpy.ndarray of int, shape (B,)
        P2 followers with no path to a leader at the last step.
    connected_at_start : numpy.ndarray of bool, shape (B,)
    stalled : numpy.ndarray of bool, shape (B,)
        The run was ended early by the stall rule (``TeamConfig.stall_s``):
        no consensus, no progress.
    traces : dict of str to numpy.ndarray or None
        With ``record_traces``: ``x``, ``x_hat`` ``(B, T, N, 2)``, ``flag``,
        ``mode`` ``(B, T, N)``, ``alarm_deception``, ``alarm_dos``, ``stale``
        ``(B, T, N)``, ``criterion_value`` ``(B, T)``; steps after a run ended
        hold NaN / -1 / False.
    """

    criterion: str
    tol_m: float
    hold_s: float
    dt: float
    consensus: np.ndarray
    time_to_consensus_s: np.ndarray
    max_pairwise_final_m: np.ndarray
    max_centroid_final_m: np.ndarray
    end_step: np.ndarray
    duration_s: np.ndarray
    attacked: np.ndarray
    n_attacked: np.ndarray
    detection_delay_s: np.ndarray
    detected: np.ndarray
    first_flag_type: np.ndarray
    wrong_type: np.ndarray
    n_detected: np.ndarray
    false_alarms: np.ndarray
    observed_robot_min: np.ndarray
    false_alarms_per_robot_min: np.ndarray
    isolated_followers: np.ndarray
    connected_at_start: np.ndarray
    traces: dict | None = None
    stalled: np.ndarray | None = None

    @property
    def batch(self) -> int:
        """B."""
        return int(self.consensus.shape[0])

    @property
    def consensus_rate(self) -> float:
        """Fraction of runs with consensus."""
        return float(np.mean(self.consensus)) if self.batch else float("nan")


def _take(tree: Any, idx: np.ndarray) -> Any:
    """Index the leading (batch) axis of every array in a NamedTuple tree; scalars pass through."""
    if isinstance(tree, np.ndarray):
        return tree[idx]
    if isinstance(tree, tuple) and hasattr(tree, "_fields"):
        return type(tree)(*(_take(v, idx) for v in tree))
    return tree


class _Unicycle:
    """The unicycle plant behind rps's barrier certificate (imported lazily: rps is not a runtime dependency)."""

    # ARobotarium constants (m, m/s): wheel radius, base length, wheel speed limit.
    _R, _L, _WHEEL = 0.016, 0.11, 0.2 / 0.016

    def __init__(self, x0: np.ndarray, dt: float):
        from rps.utilities.barrier_certificates import create_uni_barrier_certificate_with_boundary
        from rps.utilities.transformations import create_si_to_uni_mapping

        self.d = 0.05  # projection distance of the SI point (m), rps's default mapping
        self.si_to_uni, self.uni_to_si = create_si_to_uni_mapping(projection_distance=self.d)
        self.barrier = create_uni_barrier_certificate_with_boundary()
        self.dt = dt
        # Start heading +x; the pose sits d behind the SI point.
        self.poses = np.concatenate([x0 - np.array([self.d, 0.0]), np.zeros(x0.shape[:-1] + (1,))], axis=-1)

    def si_points(self) -> np.ndarray:
        th = self.poses[..., 2]
        return self.poses[..., :2] + self.d * np.stack([np.cos(th), np.sin(th)], axis=-1)

    def take(self, idx: np.ndarray) -> None:
        self.poses = self.poses[idx]

    def advance(self, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Certify and apply SI velocities ``u (B, N, 2)``; return the new SI points and the SI velocity applied.

        The applied SI velocity is the SI point's displacement over the step
        divided by ``dt``: with ``x+ = x + dt u`` it reproduces the plant's
        motion exactly, so the filter's prediction sees what the robot did.
        """
        before = self.si_points()
        for b in range(self.poses.shape[0]):
            pose = self.poses[b].T
            dxu = self.barrier(self.si_to_uni(u[b].T, pose), pose)
            # Wheel saturation as on the robot: convert, clip, convert back.
            v, w = dxu
            wr = np.clip((2 * v + self._L * w) / (2 * self._R), -self._WHEEL, self._WHEEL)
            wl = np.clip((2 * v - self._L * w) / (2 * self._R), -self._WHEEL, self._WHEEL)
            v, w = self._R * (wr + wl) / 2, self._R * (wr - wl) / self._L
            th = pose[2]
            new = np.vstack([pose[0] + self.dt * v * np.cos(th), pose[1] + self.dt * v * np.sin(th), th + self.dt * w])
            new[2] = np.mod(new[2] + np.pi, 2 * np.pi) - np.pi
            self.poses[b] = new.T
        after = self.si_points()
        return after, (after - before) / self.dt


def simulate(
    config: TeamConfig,
    x0: np.ndarray,
    plans: AttackPlan,
    rngs: Sequence[np.random.Generator],
    max_steps: int,
    dynamics: str = "si",
    record_traces: bool = False,
    *,
    compact_every: int = 16,
) -> SimResult:
    """Simulate B runs of the team in lock-step.

    Each step: true positions -> ``sensing.measure`` -> ``attacks.attack_measurements``
    -> :func:`team_step` -> ``attacks.attack_commands`` -> plant. The plant is
    the model ``x+ = A x + B u_a + w`` (``dynamics="si"``, no collision
    avoidance, as in the paper's simulations) or the unicycle behind rps's
    barrier certificate with boundary (``"unicycle"``; the attacked command
    goes through the certificate, so an attack never bypasses it).

    A run ends when the consensus criterion has held for ``hold_s`` with every
    scheduled attack already started (consensus), when it has stalled (no
    progress for ``config.stall_s`` after its last onset; no consensus), or at
    ``max_steps``. Finished runs are dropped from the batch (every
    ``compact_every`` steps, or as soon as a quarter of the batch has
    finished) so they stop costing work.

    Parameters
    ----------
    config : TeamConfig
    x0 : array_like, shape (B, N, 2)
        Initial true positions (m), also the initial estimates.
    plans : AttackPlan
        Stacked plans, batch shape ``(B,)``.
    rngs : sequence of numpy.random.Generator
        One per run (its seed makes the run replayable).
    max_steps : int
        Longest run (steps).
    dynamics : {"si", "unicycle"}
    record_traces : bool
        Keep per-step traces (memory ``~ B * max_steps * N * 60`` bytes).
    compact_every : int
        Steps between batch compactions.

    Returns
    -------
    SimResult
    """
    config = _check_config(config)
    x0 = as_float_array("x0", x0, ndim=3, trailing=(None, 2))
    B, N = x0.shape[0], x0.shape[1]
    if not isinstance(plans, AttackPlan):
        raise TypeError(f"plans: expected a stacked AttackPlan (AttackPlan.stack), got {type(plans).__name__}")
    if plans.batch_shape != (B,) or plans.n_robots != N:
        raise ValueError(f"plans: expected batch shape ({B},) and {N} robots like x0, got {plans.batch_shape} and {plans.n_robots}")
    if abs(plans.dt - config.dt) > 1e-12:
        raise ValueError(f"plans: compiled for dt = {plans.dt} s, the team runs at dt = {config.dt} s")
    rngs = list(rngs)
    if len(rngs) != B:
        raise ValueError(f"rngs: expected {B} generators (one per run), got {len(rngs)}")
    max_steps = check_int("max_steps", max_steps, low=1)
    dynamics = check_choice("dynamics", dynamics, DYNAMICS)
    record_traces = check_bool("record_traces", record_traces)
    compact_every = check_int("compact_every", compact_every, low=1)
    criterion = config.criterion
    if criterion == "auto":
        criterion = "pairwise" if dynamics == "si" else "centroid"

    streams = Streams(rngs)
    model = config.model
    dt = config.dt
    state = init_team_state(config, x0)
    atk = init_attack_state(plans, model.m, model.p)
    plan = plans
    x = x0.copy()
    plant = _Unicycle(x0, dt) if dynamics == "unicycle" else None
    if plant is not None:
        x = plant.si_points()
        state = state._replace(x_post=x.copy())
    chol_q = np.linalg.cholesky(model.Q)
    hold = config.hold_steps
    tol = config.consensus_tol_m

    # Per-run bookkeeping, indexed by original run id.
    # Start of the last scheduled attack window of each run (-1: no attack). Not the
    # robots' first onsets: a hybrid robot's DoS window starts after its deception one.
    last_onset = np.maximum(
        np.where(plans.has_deception, plans.dec_start, -1), np.where(plans.has_dos, plans.dos_start, -1)
    ).max(axis=-1)
    attacked = plans.attacked.copy()
    connected_at_start = network.is_connected(network.disk_adjacency(x, config.radius))
    # Detection outcome (metrics.DetectionTally: the one definition), copied out per run as it ends.
    tally = DetectionTally((B, N), dt)
    delay = np.full((B, N), np.nan)
    detected = np.zeros((B, N), bool)
    first_flag_type = np.zeros((B, N), np.int8)
    wrong_type = np.zeros((B, N), bool)
    false_alarms = np.zeros(B, np.int64)
    observed_min = np.zeros(B)
    fa_rate = np.full(B, np.nan)
    end_step = np.full(B, max_steps, np.int64)
    consensus = np.zeros(B, bool)
    t_cons = np.full(B, np.nan)
    final_pair = np.full(B, np.nan)
    final_centroid = np.full(B, np.nan)
    isolated = np.zeros(B, np.int64)
    traces = None
    if record_traces:
        traces = {
            "x": np.full((B, max_steps, N, 2), np.nan),
            "x_hat": np.full((B, max_steps, N, 2), np.nan),
            "flag": np.full((B, max_steps, N), -1, np.int8),
            "mode": np.full((B, max_steps, N), -1, np.int8),
            "alarm_deception": np.zeros((B, max_steps, N), bool),
            "alarm_dos": np.zeros((B, max_steps, N), bool),
            "stale": np.zeros((B, max_steps, N), bool),
            "criterion_value": np.full((B, max_steps), np.nan),
        }

    stall = config.stall_steps
    stall_tol = config.stall_tol_m
    stalled = np.zeros(B, bool)
    ids = np.arange(B)  # original run ids of the live batch
    # Live copies of per-run arrays, compacted with the batch (no fancy indexing per step).
    last_onset_l = last_onset.copy()
    held = np.zeros(B, np.int64)
    ref = np.full(B, np.inf)  # centroid spread at the last progress (m)
    ref_k = np.zeros(B, np.int64)  # step of the last progress
    finished_pending = np.zeros(B, bool)
    n_pending = 0
    phase_prev = np.zeros((B, N), np.int8)  # mode and active attack kinds of each robot
    for k in range(max_steps):
        y = measure(x, model, streams)
        y_a, stale, atk = attack_measurements(plan, k, y, atk, streams)
        u, state, rec = _step_core(config, state, y_a, stale, x, streams, None)
        u_a, atk = attack_commands(plan, k, u, atk, stale)
        modes = rec.mode

        # Detection (runs that ended are read out when they end; what the tally adds to
        # them until the next compaction is never read).
        dec_on, dos_on = plan.active(k)
        tally.update(rec.flag, plan.kind_at(k))
        if traces is not None:
            lv = ~finished_pending
            tid = ids[lv]
            traces["x"][tid, k] = x[lv]
            traces["x_hat"][tid, k] = rec.x_hat[lv]
            traces["flag"][tid, k] = rec.flag[lv]
            traces["mode"][tid, k] = rec.mode[lv]
            traces["alarm_deception"][tid, k] = rec.alarm_deception[lv]
            traces["alarm_dos"][tid, k] = rec.alarm_dos[lv]
            traces["stale"][tid, k] = stale[lv]

        # Consensus on the positions at the start of this step (the samples a log holds,
        # metrics.consensus_held). The centroid spread is a cheap lower bound of the
        # pairwise one: only runs within tol of it pay for pairs.
        spread = consensus_error(x, "centroid")
        value = spread
        if criterion == "pairwise":
            near = slice(None) if traces is not None else spread <= tol
            value = spread.copy()
            if traces is not None or near.any():
                value[near] = consensus_error(x[near], "pairwise")
        if traces is not None:
            traces["criterion_value"][ids[~finished_pending], k] = value[~finished_pending]
        ok = value <= tol
        held = np.where(ok, held + 1, 0)
        started = k > last_onset_l  # every scheduled attack has acted on x
        done = consensus_held(held, k, last_onset_l, hold)
        if stall:
            # Progress = the centroid spread fell by stall_tol below its value at the last
            # progress. The clock restarts until the last attack window has opened and
            # whenever a robot switches protocol (new dynamics: measured, a late
            # deception alarm sends a split team to P1, which can merge it).
            # An attack window opening or closing changes the dynamics too.
            phase = modes + np.int8(8) * dec_on + np.int8(16) * dos_on
            switched = (phase != phase_prev).any(axis=-1)
            phase_prev = phase
            progress = ~started | switched | (spread < ref - stall_tol)
            ref = np.where(progress, spread, ref)
            ref_k = np.where(progress, k, ref_k)
            stuck = started & ~ok & (k - ref_k >= stall)
        else:
            stuck = np.zeros_like(done)
        last = k == max_steps - 1
        newly = (done | stuck | last) & ~finished_pending
        if newly.any():
            r_ = np.nonzero(newly)[0]
            rid = ids[r_]
            end_step[rid] = k + 1
            consensus[rid] = done[r_]
            stalled[rid] = stuck[r_] & ~done[r_]
            t_cons[rid] = np.where(done[r_], (k + 1 - held[r_]) * dt, np.nan)
            out = tally.outcome(r_)
            delay[rid], detected[rid], first_flag_type[rid], wrong_type[rid] = (
                out.delay_s, out.detected, out.first_flag_type, out.wrong_type
            )
            false_alarms[rid], observed_min[rid], fa_rate[rid] = (
                out.false_alarms, out.exposure_robot_min, out.false_alarms_per_robot_min
            )
            final_pair[rid] = consensus_error(x[r_], "pairwise")
            final_centroid[rid] = spread[r_]
            fol = modes[r_] == sv.P2_FOLLOWER
            if fol.any():
                adj = network.disk_adjacency(x[r_], config.radius)
                reach = network.reachable_from(~fol, adj)
                isolated[rid] = (fol & ~reach).sum(axis=-1)
            finished_pending |= newly
            n_pending += r_.size
        if last or n_pending == finished_pending.size:
            break
        # Plant (runs that just ended move too, until the next compaction). The filter predicts
        # the next step with the velocity the plant applied (after the actuator attack, behind
        # the certificate), not the one commanded.
        if plant is None:
            x = x @ model.A.T + u_a @ model.B.T
            if config.process_noise:
                x = x + streams.normal("process", (N, model.n)) @ chol_q.T
            state = state._replace(u_prev=u_a)
        else:
            x, u_si = plant.advance(u_a)
            state = state._replace(u_prev=u_si)

        if n_pending and ((k + 1) % compact_every == 0 or 4 * n_pending >= finished_pending.size):
            keep = np.nonzero(~finished_pending)[0]
            ids = ids[keep]
            state = _take(state, keep)
            atk = _take(atk, keep)
            plan = plan.take(keep)
            streams = streams.take(keep)
            x = x[keep]
            held, ref, ref_k, phase_prev = held[keep], ref[keep], ref_k[keep], phase_prev[keep]
            last_onset_l = last_onset_l[keep]
            tally.take(keep)
            finished_pending = finished_pending[keep]
            n_pending = 0
            if plant is not None:
                plant.take(keep)

    return SimResult(
        criterion=criterion,
        tol_m=tol,
        hold_s=config.hold_s,
        dt=dt,
        consensus=consensus,
        time_to_consensus_s=t_cons,
        max_pairwise_final_m=final_pair,
        max_centroid_final_m=final_centroid,
        end_step=end_step,
        duration_s=end_step * dt,
        attacked=attacked,
        n_attacked=attacked.sum(axis=-1),
        detection_delay_s=delay,
        detected=detected,
        first_flag_type=first_flag_type,
        wrong_type=wrong_type,
        n_detected=(detected & attacked).sum(axis=-1),
        false_alarms=false_alarms,
        observed_robot_min=observed_min,
        false_alarms_per_robot_min=fa_rate,
        isolated_followers=isolated,
        connected_at_start=connected_at_start,
        traces=traces,
        stalled=stalled,
    )
