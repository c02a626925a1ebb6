"""The .npz log schema: round trip, validation errors naming the key, no pickle."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from _cli_helpers import make_log
from hypothesis import given, settings
from hypothesis import strategies as st

from resilient.method import log_writer as logs
from resilient.method.log_writer import LogFormatError, LogRecorder, save_log
from resilient.report import log_reader
from resilient.report.log_reader import load_log


def _arrays(path: Path) -> dict:
    with np.load(path, allow_pickle=False) as f:
        return {k: f[k] for k in f.files}


def test_round_trip_keeps_every_array_and_json(synthetic_log: Path) -> None:
    log = load_log(synthetic_log)
    assert log.n_robots == 3 and log.n_steps == 300 and log.dt == pytest.approx(0.033)
    assert log.meta["schema"] == logs.SCHEMA_NAME and log.meta["version"] == logs.SCHEMA_VERSION
    assert log.config == {"note": "synthetic"}
    np.testing.assert_allclose(log.t, np.arange(300) * 0.033)
    assert log["flag"].dtype == np.int8 and log["stale"].dtype == np.bool_
    assert list(log.attacked) == [1, 2]
    assert log.windows_of(1).tolist() == [[1.0, 2.0, np.inf]]
    assert log.threshold("cusum").shape == (300, 3)
    # Readable with numpy alone, no resilient: JSON strings and plain arrays.
    raw = _arrays(synthetic_log)
    assert json.loads(str(raw["meta"]))["n_robots"] == 3
    assert all(a.dtype != object for a in raw.values())


def test_find_logs_and_is_log(tmp_path: Path, synthetic_log: Path) -> None:
    np.savez(tmp_path / "other.npz", a=np.zeros(3))
    (tmp_path / "junk.npz").write_bytes(b"not a zip")
    assert log_reader.find_logs(tmp_path) == [synthetic_log]
    assert not log_reader.is_log(tmp_path / "other.npz") and not log_reader.is_log(tmp_path / "junk.npz")


@pytest.mark.parametrize(
    "edit, key",
    [
        (lambda a: a.pop("phi"), "phi"),
        (lambda a: a.__setitem__("x", a["x"][:, :2]), "x"),
        (lambda a: a.__setitem__("flag", a["flag"].astype(np.float64)), "flag"),
        (lambda a: a.__setitem__("bogus", np.zeros(2)), "bogus"),
        (lambda a: a["x_hat"].__setitem__((5, 1, 0), np.nan), "x_hat"),
        (lambda a: a.__setitem__("attack_windows", np.zeros((1, 3))), "attack_windows"),
        (lambda a: a.__setitem__("meta", np.asarray("{not json")), "meta"),
    ],
)
def test_validation_names_the_key(synthetic_log: Path, edit, key: str) -> None:
    arrays = _arrays(synthetic_log)
    edit(arrays)
    with pytest.raises(LogFormatError, match=rf"^{key}:"):
        logs.validate_arrays(arrays)


def test_newer_schema_version_is_refused(tmp_path: Path, synthetic_log: Path) -> None:
    arrays = _arrays(synthetic_log)
    meta = json.loads(str(arrays["meta"]))
    meta["version"] = logs.SCHEMA_VERSION + 1
    arrays["meta"] = np.asarray(json.dumps(meta))
    np.savez(tmp_path / "future.npz", **arrays)
    with pytest.raises(LogFormatError, match="newer than this reader"):
        load_log(tmp_path / "future.npz")


def test_extra_keys_allowed_with_prefix_and_pickles_refused(tmp_path: Path, synthetic_log: Path) -> None:
    arrays = _arrays(synthetic_log)
    arrays["extra_note"] = np.asarray("hello")
    path = save_log(tmp_path / "extra", arrays)
    assert path.suffix == ".npz" and str(load_log(path)["extra_note"]) == "hello"
    arrays["extra_obj"] = np.array([{"a": 1}], dtype=object)
    np.savez(tmp_path / "pickled.npz", **arrays)
    with pytest.raises(LogFormatError):
        load_log(tmp_path / "pickled.npz")


def test_recorder_refuses_inconsistent_steps_and_unknown_keys() -> None:
    rec = LogRecorder(2, 0.033)
    rec.record(phi=np.zeros(2))
    with pytest.raises(ValueError, match="same keys"):
        rec.record(phi=np.zeros(2), mode=np.zeros(2))
    with pytest.raises(ValueError, match="^speed:"):
        LogRecorder(2, 0.033).record(speed=np.zeros(2))
    with pytest.raises(ValueError, match="n_robots"):
        LogRecorder(0, 0.033)


def test_save_is_atomic_on_failure(tmp_path: Path) -> None:
    rec = LogRecorder(2, 0.033)
    rec.record(phi=np.zeros(2))
    with pytest.raises(LogFormatError):  # most required keys are missing
        rec.save(
            tmp_path / "bad.npz",
            meta={},
            config={},
            schedule={},
            thresholds={"cusum": 1, "bernoulli": 1, "doa": 1},
            attack_windows=[],
        )
    assert list(tmp_path.iterdir()) == []


def test_converging_log_without_metrics_module_still_loads(tmp_path: Path) -> None:
    path = make_log(tmp_path / "still.npz", converge=False)
    assert load_log(path)["x"].shape == (300, 3, 2)


@settings(max_examples=25, deadline=None)
@given(n=st.integers(1, 6), k=st.integers(1, 20), seed=st.integers(0, 2**16))
def test_round_trip_is_exact_for_any_size(tmp_path_factory, n: int, k: int, seed: int) -> None:
    rng = np.random.default_rng(seed)
    rec = LogRecorder(n, 0.033)
    for _ in range(k):
        rec.record(
            poses=rng.normal(size=(n, 3)),
            x=rng.normal(size=(n, 2)),
            y=rng.normal(size=(n, 2)),
            x_hat=rng.normal(size=(n, 2)),
            residual=rng.normal(size=(n, 2)),
            u=rng.normal(size=(n, 2)),
            stale=rng.random(n) < 0.5,
            cusum=rng.random(n),
            bernoulli=rng.random(n),
            doa=rng.random(n),
            alarm_deception=rng.random(n) < 0.1,
            alarm_dos=rng.random(n) < 0.1,
            flag=rng.integers(0, 3, n).astype(np.int8),
            mode=rng.integers(0, 4, n).astype(np.int8),
            phi=rng.random(n),
        )
    path = rec.save(
        tmp_path_factory.mktemp("rt") / "log.npz",
        meta={"scenario": "random"},
        config={},
        schedule={},
        thresholds={"cusum": 1.0, "bernoulli": np.full(n, 2.0), "doa": rng.random((k, n))},
        attack_windows=[(n - 1, 2, 0.5, None)],
    )
    log = load_log(path)
    assert log.n_steps == k and log.n_robots == n
    for key, value in rec.arrays().items():
        np.testing.assert_array_equal(log[key], value)
    assert log.threshold("bernoulli").shape == (k, n)


def test_empty_recorder_cannot_save(tmp_path: Path) -> None:
    with pytest.raises(LogFormatError, match="required key missing"):
        LogRecorder(2, 0.033).save(
            tmp_path / "e.npz",
            meta={},
            config={},
            schedule={},
            thresholds={"cusum": 1, "bernoulli": 1, "doa": 1},
            attack_windows=[],
        )


def test_differing_entries_names_what_two_logs_do_not_share(tmp_path: Path) -> None:
    import dataclasses

    a = load_log(make_log(tmp_path / "a.npz"))
    b = load_log(make_log(tmp_path / "b.npz"))
    assert log_reader.differing_entries(a, b) == []  # the same run, whenever written
    later = dataclasses.replace(b, meta={**b.meta, "created_utc": "2000-01-01T00:00:00+00:00"})
    assert log_reader.differing_entries(a, later) == []
    nudged = dict(b.arrays)
    nudged["u"] = np.nextafter(b["u"], np.inf)  # one ulp is a difference
    assert log_reader.differing_entries(a, dataclasses.replace(b, arrays=nudged)) == ["u"]
    assert log_reader.differing_entries(a, dataclasses.replace(b, meta={**b.meta, "defence": "x"})) == ["meta"]
    fewer = {k: v for k, v in b.arrays.items() if k != "u"}
    assert log_reader.differing_entries(a, dataclasses.replace(b, arrays=fewer)) == ["u"]
