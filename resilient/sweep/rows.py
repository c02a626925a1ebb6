"""From a batched :class:`resilient.simulation.batched.SimResult` to one ``runs.csv`` row per run.

Part of :mod:`resilient.sweep`.
"""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = ["rows_from_result"]


def rows_from_result(result: Any) -> list[dict[str, Any]]:
    """Return one dict of ``resilient.sweep.grid.RESULT_COLUMNS`` per run of ``result`` (input order).

    ``detection_delays_s`` lists the compromised robots' delays in increasing
    robot index (``nan`` for a robot never flagged after its onset);
    ``wrong_type`` counts compromised robots whose first flag named a type
    they were not attacked with at that moment.
    """
    rows = []
    for b in range(result.batch):
        attacked = np.asarray(result.attacked[b], dtype=bool)
        delays = np.asarray(result.detection_delay_s[b], dtype=np.float64)[attacked]
        rows.append(
            {
                "consensus": bool(result.consensus[b]),
                "time_to_consensus_s": round(float(result.time_to_consensus_s[b]), 9),
                "max_pairwise_final_m": float(result.max_pairwise_final_m[b]),
                "duration_s": round(float(result.duration_s[b]), 9),
                "n_attacked": int(result.n_attacked[b]),
                "n_detected": int(result.n_detected[b]),
                # Delays are whole steps of dt: rounding to 1 ns only drops float noise (0.29700000000000004).
                "detection_delays_s": " ".join("nan" if d != d else repr(round(float(d), 9)) for d in delays),
                "wrong_type": int(np.count_nonzero(np.asarray(result.wrong_type[b]) & attacked)),
                "false_alarms": int(result.false_alarms[b]),
                "false_alarms_per_robot_min": float(result.false_alarms_per_robot_min[b]),
                "observed_robot_min": float(result.observed_robot_min[b]),
                "isolated_followers": int(result.isolated_followers[b]),
                "connected_at_start": bool(result.connected_at_start[b]),
                "stalled": bool(result.stalled[b]) if result.stalled is not None else False,
            }
        )
    return rows
