"""Constants shared by the method and the tools: one definition of each.

* :data:`TIME_STEP` - the Robotarium's control step (s), ``ARobotarium.TIME_STEP``
  (stated here, not imported: rps is not part of the testbed runtime closure).
* :data:`KIND_NONE`, :data:`KIND_DECEPTION`, :data:`KIND_DOS` - attack-type
  codes. The same numbers are the flag values of the detectors
  (:data:`FLAG_NONE`, :data:`FLAG_DECEPTION`, :data:`FLAG_DOS`) and bits of
  the attack-kind bit sets (``AttackPlan.kind``: 3 = both), so ``flag & kinds``
  says whether a flag names an attack that is open.
* :data:`DEFENCES` - the team's defences.
* :data:`CONSENSUS_TOL_M`, :data:`CONSENSUS_HOLD_S` - the paper's consensus
  distance and how long it must hold.

This module runs on the testbed: standard library only.
"""

from __future__ import annotations

__all__ = [
    "TIME_STEP",
    "KIND_NONE",
    "KIND_DECEPTION",
    "KIND_DOS",
    "KIND_NAMES",
    "FLAG_NONE",
    "FLAG_DECEPTION",
    "FLAG_DOS",
    "DEFENCES",
    "CONSENSUS_TOL_M",
    "CONSENSUS_HOLD_S",
]

#: Control step of the Robotarium (s).
TIME_STEP = 0.033

#: Attack-type codes (also bits of a kind bit set: 1 deception, 2 DoS, 3 both).
KIND_NONE, KIND_DECEPTION, KIND_DOS = 0, 1, 2
#: Names of the attack types, as written in logs' summaries and sweep tables.
KIND_NAMES = {KIND_DECEPTION: "deception", KIND_DOS: "dos"}

#: A robot's own flag: the type of attack its detectors name (same codes as the kinds).
FLAG_NONE, FLAG_DECEPTION, FLAG_DOS = KIND_NONE, KIND_DECEPTION, KIND_DOS

#: The team's defences: none (P0 always), W-MSR, and the paper's switching protocols.
DEFENCES = ("none", "wmsr", "switching")

#: The paper's consensus distance (m) and how long it must hold (s).
CONSENSUS_TOL_M = 0.4
CONSENSUS_HOLD_S = 1.0
