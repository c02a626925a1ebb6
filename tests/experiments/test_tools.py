"""The scenario-table script's formatting (the README table) from known summaries."""

from __future__ import annotations

import importlib.util
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def _load(path: Path):
    spec = importlib.util.spec_from_file_location(path.stem, path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_scenario_table_rows() -> None:
    st = _load(ROOT / "scripts" / "scenario_table.py")
    base = {
        "verdict": "ok",
        "wall_time_s": 3.21,
        "false_alarms": 0,
        "max_centroid_distance_final_m": 0.3,
        "max_pairwise_final_m": 0.55,
    }
    summaries = {
        name: dict(base, consensus=True, time_to_consensus_s=7.5, detections={}) for name, _, _ in st.SCENARIOS
    }
    summaries["undefended"].update(consensus=False, time_to_consensus_s=None)
    summaries["hybrid"]["detections"] = {
        "2": [
            {"type": "deception", "detected_type": "deception", "correct": True, "delay_s": 0.5},
            {"type": "dos", "detected_type": "deception", "correct": False, "delay_s": 1.25},
        ],
        "10": [{"type": "dos", "detected_type": None, "correct": False, "delay_s": None}],
    }
    lines = st.table(summaries, 60.0, 1).splitlines()
    assert len(lines) == 2 + len(st.SCENARIOS)
    assert all(line.count("|") == 12 for line in lines)
    undefended = next(line for line in lines if line.startswith("| undefended"))
    assert "| no | - |" in undefended
    hybrid = next(line for line in lines if line.startswith("| hybrid"))
    assert "2: D 0.50 s; 2: S 1.25 s (flagged deception); 10: S missed" in hybrid
    assert hybrid.endswith("| ok | 3.2 |")
