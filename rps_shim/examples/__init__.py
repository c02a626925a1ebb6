"""Example scripts for ``rps``, one topic per subpackage, covering the official simulator's examples.

Each module runs as a script, headless or with a window::

    python -m rps.examples.consensus.consensus
    RPS_HEADLESS=1 RPS_REALTIME=0 python -m rps.examples.go_to_goal.go_to_pose_hybrid
    resilient run "$(python -c 'import rps.examples.consensus.consensus as m; print(m.__file__)')"

``RESILIENT_DURATION_S`` shortens every example (seconds of simulated time
after the start-up drive; for the go-to-goal ones, a cap on the time to get
there). Importing a module runs nothing: each example is its ``main()``.

Subpackages: :mod:`~rps.examples.consensus`, :mod:`~rps.examples.formation_control`,
:mod:`~rps.examples.leader_follower`, :mod:`~rps.examples.go_to_goal`,
:mod:`~rps.examples.barrier_certificates`, :mod:`~rps.examples.plotting`,
:mod:`~rps.examples.sensors`, :mod:`~rps.examples.data_saving` and
:mod:`~rps.examples.state_estimation` (dead reckoning; the extended Kalman
filter :class:`~rps.examples.state_estimation.extended_kalman_filter.uni_ekf.UnicycleEKF`).
"""

__all__ = [
    "barrier_certificates",
    "consensus",
    "data_saving",
    "formation_control",
    "go_to_goal",
    "leader_follower",
    "plotting",
    "sensors",
    "state_estimation",
]
