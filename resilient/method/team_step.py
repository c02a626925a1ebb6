"""One control step of the team, tying parts 1 and 2 together: configuration, state, :func:`team_step`.

One step (pure: state in, state out), for every robot of one run (arrays
``(N, ...)``) or of a batch of runs (``(B, N, ...)``)::

    y_a, stale  (from the sensor and attack layers)
      -> Kalman filter (estimation.kalman_step, or filterpy's KalmanBank in team.Team)
      -> disk graph from the true positions (network.disk_adjacency), message delivery
      -> physical layer: DoA bearings and received power (sensing.physical_measurements)
      -> detectors (detection.detect): alarms, own flag
      -> defence:
           "none"      P0 only
           "wmsr"      W-MSR with parameter F (protocols.wmsr_kernel)
           "switching" supervisor (one-hop flags, dwell) -> P0 / P1 / P2 leader / P2 follower
      -> velocity u (N, 2), speed-limited

The physical layer and the detectors run under every defence, so alarm
statistics are comparable across defences and a run draws the same random
numbers whatever its defence (common random numbers).

:func:`team_step` validates its arguments and calls :func:`team_step_kernel`,
the unchecked step that :class:`resilient.method.team.Team` and
:func:`resilient.simulation.batched.simulate` call once their inputs are known to be
right.

This module runs on the testbed: standard library, numpy and the method's modules.
"""

from __future__ import annotations

import dataclasses
import functools
from typing import Any, NamedTuple

import numpy as np

from . import network, protocols
from . import supervisor as sv
from .consensus_radius import consensus_radius
from .constants import DEFENCES, TIME_STEP
from .detection.config import DetectionConfig
from .detection.detectors import DetectorState, detect_kernel, init_detector_state
from .detection.doa import DoaRows
from .estimation import Innovation, kalman_step
from .metrics import hold_steps
from .model import LTIModel, SteadyState
from .protocols import ProtocolConfig
from .sensing import ChannelConfig, PhysicalMeasurements, physical_measurements_kernel
from .streams import Streams
from .supervisor import SupervisorConfig, SupervisorState
from .validation import as_float_array, check_bool, check_choice, check_int, check_probability, check_real

__all__ = [
    "DYNAMICS",
    "CRITERIA",
    "TeamConfig",
    "TeamState",
    "StepRecord",
    "check_team_config",
    "init_team_state",
    "team_step",
    "team_step_kernel",
]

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
    consensus_tol_m : float or None
        Consensus distance (m). None (the default): the criterion's own,
        :func:`~resilient.method.consensus_radius.consensus_radius` (0.4 m
        pairwise; centroid: the radius N robots reach behind the certificate,
        0.4 m up to N = 8); :meth:`consensus_distance_m` resolves it.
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
    consensus_tol_m: float | None = None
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
        if self.consensus_tol_m is not None:
            tol = check_real("consensus_tol_m", self.consensus_tol_m, low=0.0, low_open=True)
            object.__setattr__(self, "consensus_tol_m", tol)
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

    def consensus_distance_m(self, n_robots: int, criterion: str) -> float:
        """The consensus distance (m) for ``n_robots`` judged by ``criterion`` ("pairwise" or "centroid")."""
        if self.consensus_tol_m is not None:
            return float(self.consensus_tol_m)
        return consensus_radius(n_robots, criterion)

    @functools.cached_property
    def steady(self) -> SteadyState:
        """``model.steady_state()``, looked up once per configuration (the step reads it every step)."""
        return self.model.steady_state()

    @property
    def hold_steps(self) -> int:
        """Consensus hold time in steps (:func:`resilient.method.metrics.hold_steps`)."""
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


def check_team_config(config: Any) -> TeamConfig:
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
    config = check_team_config(config)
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
                phys.bearings[rows] if phys.cos is None or phys.sin is None else (phys.cos[rows], phys.sin[rows]),
                phys.power[rows],
                rec,
                flagged,
                pc.trust,
                pc.v_b,
                config.channel.p_tau_w,
            )
            u[rows] = np.where(p1[rows][..., None], u1, u[rows])
        else:
            flagged = received & live[None, :]
            u1 = protocols.bearing_kernel(
                (phys.cos, phys.sin), phys.power, received, flagged, pc.trust, pc.v_b, config.channel.p_tau_w
            )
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


# Long: one step of the data flow of docs/architecture.md, arrow by arrow; each arrow is a kernel of
# its module, this only chains them and assembles the step's record.
def team_step_kernel(
    config: TeamConfig,
    state: TeamState,
    y_a: np.ndarray,
    stale: np.ndarray,
    x_true: np.ndarray,
    streams: Streams,
    innovation: Innovation | None,
    doa_rows: DoaRows | None = None,
) -> tuple[np.ndarray, TeamState, StepRecord]:
    model = config.model
    steady = config.steady
    inn = innovation if innovation is not None else kalman_step(steady, model, state.x_post, state.u_prev, y_a, stale)
    x_hat = inn.x_post
    adjacency = network.disk_adjacency_kernel(x_true, config.radius)
    received = network.deliver_kernel(adjacency, streams, config.packet_loss)
    # Only pairs in range are measured (every reader masks by the received links, a subset):
    # the same numbers on those pairs, the transcendental passes on them only.
    phys = physical_measurements_kernel(x_true, streams, config.channel, within=adjacency)
    det_state, det = detect_kernel(
        config.detection,
        state.detector,
        inn.r,
        steady.S_inv,
        stale,
        phys.bearings,
        x_hat,
        received,
        power=phys.power,
        channel=config.channel,
        directions=None if phys.cos is None or phys.sin is None else (phys.cos, phys.sin),
        ranges=phys.ranges,
        doa_rows=doa_rows,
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
        p1 = modes == sv.P1
        u = np.where(p1[..., None], u, guarded) if p1.any() else guarded
    if follower is None:
        v_next = np.zeros_like(state.v_obs)
    else:
        # The observer integrates what was finally commanded (after limit and guard).
        m = config.model
        v_next = protocols.follower_update_kernel(
            state.v_obs, u, x_hat @ m.C.T, received, follower, m.A, m.B, m.C, config.protocol.follower
        )
    if not np.isfinite(u).all():
        bad = np.argwhere(~np.isfinite(u))[0]
        where = f"run {bad[0]}, robot {bad[1]}" if u.ndim == 3 else f"robot {bad[0]}"
        raise FloatingPointError(f"u: non-finite velocity for {where} at step {state.k}")
    new = TeamState(k=state.k + 1, x_post=x_hat, u_prev=u, detector=det_state, supervisor=sup_state, v_obs=v_next)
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
        filterpy's); by default :func:`resilient.method.estimation.kalman_step`.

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
    config = check_team_config(config)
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
    sig = state.detector.signature
    if not np.allclose(sig.S_inv, config.steady.S_inv, rtol=1e-9, atol=0.0):
        raise ValueError("state: its detectors were built for another model than config.model (init_team_state)")
    return team_step_kernel(config, state, y_a, stale, x_true, streams, innovation)
