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

Beyond the paper's two types (docs/method.md, "The attack menu"):

* **Delay** (type 2, :mod:`~resilient.method.attacks.link`): the actuator gets
  the command sent ``d`` steps ago (optionally the robot the sample sent
  ``d`` steps ago, which is then stale: known to be old).
* **Replay** (type 1, :mod:`~resilient.method.attacks.link`): positions recorded
  over a window played back in a later one.
* **Stealthy** (type 1, :mod:`~resilient.method.attacks.stealthy`): a ramp at
  the largest rate, up to the largest bias, that keeps every detector under
  its threshold in expectation (derived from ``DetectionConfig``).
* **Coordinated** (type 1, :mod:`~resilient.method.attacks.schedule`): liars
  sharing one bias vector, so their claims agree with each other's bearings.
* **User-defined** (its class's type, :mod:`~resilient.method.attacks.custom`):
  a :class:`LinkAttack` subclass, scheduled with :class:`UserDefined`.

A schedule (:class:`AttackSchedule`) holds several attacks; per robot at most
one window per family (deception, DoS, delay, replay, user; they may
overlap). It compiles into an :class:`AttackPlan` of per-robot arrays over
steps, so plans of different runs stack into one batch
(:meth:`AttackPlan.stack`).

Randomness: every call of :func:`attack_measurements` draws ``uniform("attack",
(N, 2))`` and ``uniform("dos", (N,))`` whatever the plan, so a run's numbers do
not depend on which robots are attacked or on the batch it runs in; a plan
with a delay window also draws ``uniform("delay", (N,))`` every call, and
user-defined attacks draw from streams of their own (a stream never drawn
from changes none of the others).

The layer is topic modules: :mod:`resilient.method.attacks.schedule` (the
schedule, deception, DoS, coordinated), :mod:`~resilient.method.attacks.link`
(delay, replay), :mod:`~resilient.method.attacks.stealthy` (its bound and
entry), :mod:`~resilient.method.attacks.custom` (the user-defined protocol),
:mod:`~resilient.method.attacks.entry` (targets and windows),
:mod:`resilient.method.attacks.plan` (compiled per-robot arrays) and
:mod:`resilient.method.attacks.layer` (the step kernels); the wrappers around
a Robotarium-like object are :mod:`resilient.method.wrappers`. This package
re-exports nothing: import each name from its module.

These modules run on the testbed: standard library and numpy (and the method's own modules).
"""

__all__: list[str] = []
