"""The attack layer: deception and denial of service on the robots' sensor/actuator link.

Paper, eq. (3) and Definitions 1-2, as decided in SPEC::

    y^a_k = (1 - p_k) y_k + p_k y^a_{k-1} + alpha_k

* **Deception** (type 1): ``alpha_k != 0`` inside the attack window, ``p_k = 0``.
  Profiles: ``"bias"`` (constant; magnitude uniform in ``magnitude = (low, high)``
  m, direction uniform, both drawn at onset), ``"ramp"`` (the same vector,
  growing linearly from 0 over ``ramp_s`` seconds, then constant) and
  ``"random"`` (bounded random: a fresh magnitude in ``[low, high]`` and a
  fresh direction every step). The bias is planar: it is added to the first
  two outputs (the position).
* **DoS** (type 2): ``alpha_k = 0``, ``p_k ~ Bernoulli(mu)`` inside the window:
  the sample is *stale*, i.e. the robot gets the last delivered one again.
  Packets carry sequence numbers, so the robot knows a sample is stale
  (``stale`` output). The same link carries the actuator commands: on the
  steps the sample is stale the actuator gets the last delivered command
  (:func:`attack_commands`).
* **Nominal link loss**: packet loss happens without attacks too. A plan
  carries a per-robot nominal loss rate (``link_loss``, 0 by default); a lost
  packet looks exactly like a DoS'd one (stale sample and command). Inside a
  DoS window the two combine, ``p = 1 - (1 - mu)(1 - link_loss)``.

A schedule (:class:`AttackSchedule`) holds several attacks; per robot at most
one deception window and one DoS window (they may overlap). It compiles into an
:class:`AttackPlan` of per-robot arrays over steps, so plans of different runs
stack into one batch (:meth:`AttackPlan.stack`).

Randomness: every call of :func:`attack_measurements` draws ``uniform("attack",
(N, 2))`` and ``uniform("dos", (N,))`` whatever the plan, so a run's numbers do
not depend on which robots are attacked or on the batch it runs in.

The layer is three topic modules, all re-exported here so ``resilient.attacks.X``
keeps working: :mod:`resilient.attack_schedule` (the attacks as written),
:mod:`resilient.attack_plan` (compiled per-robot arrays) and
:mod:`resilient.attack_layer` (the step kernels).

This module runs on the testbed: standard library and numpy only.
"""

from __future__ import annotations

from .attack_layer import (
    AttackState,
    attack_commands,
    attack_commands_kernel,
    attack_measurements,
    attack_measurements_kernel,
    init_attack_state,
)
from .attack_plan import NEVER, PROFILES, AttackPlan, window_step
from .attack_schedule import AttackSchedule, Deception, DoS
from .constants import KIND_DECEPTION, KIND_DOS, KIND_NONE

__all__ = [
    "Deception",
    "DoS",
    "AttackSchedule",
    "AttackPlan",
    "AttackState",
    "NEVER",
    "PROFILES",
    "KIND_NONE",
    "KIND_DECEPTION",
    "KIND_DOS",
    "window_step",
    "init_attack_state",
    "attack_measurements",
    "attack_commands",
    "attack_measurements_kernel",
    "attack_commands_kernel",
]
