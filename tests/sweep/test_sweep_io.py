"""Crash safety of the run table: a file cut anywhere reads back as a prefix of whole rows."""

from __future__ import annotations

import math

from hypothesis import given, settings
from hypothesis import strategies as st

from resilient.sweep.io import append_rows, create_table, first_difference, format_value, read_table, repair_tail

COLUMNS = ("key", "x", "flag", "note")


def _rows(k: int) -> list[dict]:
    return [{"key": f"r{i}", "x": i / 7.0, "flag": bool(i % 2), "note": "a b" if i % 3 else "nan"} for i in range(k)]


@settings(max_examples=60, deadline=None)
@given(batches=st.lists(st.integers(1, 5), min_size=1, max_size=5), cut=st.floats(0.0, 1.0))
def test_a_cut_file_repairs_to_whole_rows(tmp_path_factory, batches, cut):
    path = tmp_path_factory.mktemp("io") / "runs.csv"
    create_table(path, COLUMNS)
    rows = _rows(sum(batches))
    i = 0
    for b in batches:
        append_rows(path, COLUMNS, rows[i : i + b])
        i += b
    data = path.read_bytes()
    header = len(data.split(b"\n", 1)[0]) + 1
    keep = header + int(cut * (len(data) - header))  # a kill never cuts the header: it is written atomically
    path.write_bytes(data[:keep])
    before = read_table(path, COLUMNS)  # readers ignore an unterminated last line
    dropped = repair_tail(path)
    after = read_table(path, COLUMNS)
    assert before == after
    assert path.read_bytes().endswith(b"\n")
    assert dropped == keep - len(path.read_bytes())
    assert [r["key"] for r in after] == [r["key"] for r in rows[: len(after)]]
    for got, want in zip(after, rows, strict=False):
        assert float(got["x"]) == want["x"] and got["flag"] == ("1" if want["flag"] else "0")


def test_format_value_round_trips_floats_and_marks_missing():
    for v in (0.1, 1 / 3, 1e-300, 123456789.123, -0.0):
        assert float(format_value(v)) == v
    assert format_value(math.nan) == "nan" and format_value(True) == "1" and format_value(3) == "3"


def test_first_difference_names_the_nested_key():
    a = {"sweep": {"runs": 10, "sizes": [8, 12]}, "team": {"detection": {"tau": 5.0}}}
    b = {"sweep": {"runs": 10, "sizes": [8, 16]}, "team": {"detection": {"tau": 5.0}}}
    assert first_difference(a, a) is None
    assert first_difference(a, b) == "sweep.sizes[1]"
    c = {"sweep": {"runs": 10, "sizes": [8, 12]}, "team": {"detection": {"tau": 6.0}}}
    assert first_difference(a, c) == "team.detection.tau"
    assert first_difference({"x": 1}, {"x": 1, "y": 2}) == "y"
