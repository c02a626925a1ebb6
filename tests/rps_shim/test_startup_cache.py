"""The start-up cache (``rps._startup_cache``): a restored start-up is a recomputed one on every observable.

Cold and warm constructions run in separate processes and are compared on
poses, iteration, printed text, sensors, encoders, ``debug()`` after some
steps, the validation report, every attribute, both random states and the
next draws. Negative controls (another seed, initial condition, version,
code, numeric class, switch) miss; faults (truncated, garbage, foreign,
other-key or other-schema entries, read-only, missing or uncreatable
folders, concurrent writers) are misses without a traceback; the folder is
bounded. Every test uses a folder of its own (``tmp_path``).
"""

from __future__ import annotations

import json
import logging
import os
import random
import subprocess
import sys
import textwrap
import time
import warnings
from pathlib import Path

import numpy as np
import pytest
import rps.robotarium as robotarium
from rps import _environment, _numerics, _startup, _startup_cache
from rps.errors import ArgumentError

ONE = {"n": 1, "ic": [[0.2], [0.1], [0.5]]}  # 333 start-up steps, no QP: a tenth of a second
TWO_SENSORS = {"n": 2, "ic": [[0.3, -0.3], [0.2, -0.2], [0.0, 1.0]], "sensors": True,
               "obstacles": [[[-1.0, -0.8], [1.0, -0.8]], [[0.8, -0.9], [0.8, 0.9]]]}
THREE_RANDOM = {"n": 3, "ic": None, "seed": 2}  # random goals, drawn from np.random before the drive

# Attributes that time the run, or are the figure and settings objects: not compared.
_TIMING = {"_previous_render_time", "_first_step_t", "_last_step_end", "_compute_s", "_startup_wall_s",
           "_startup_drive_s", "_startup_source", "_figure", "_settings"}

CHILD = textwrap.dedent(
    """
    import hashlib, json, random, sys
    import numpy as np
    import rps.robotarium as robotarium

    cfg, out = json.loads(sys.argv[1]), sys.argv[2]
    np.random.seed(cfg.get("seed", 0)); random.seed(cfg.get("seed", 0))
    ic = np.array(cfg["ic"]) if cfg["ic"] is not None else np.array([])
    kwargs = {}
    if cfg.get("obstacles"):
        kwargs["obstacles"] = np.array(cfg["obstacles"])
    r = robotarium.Robotarium(number_of_robots=cfg["n"], show_figure=False, initial_conditions=ic,
                              sim_in_real_time=False, use_distance_sensors=cfg.get("sensors", False), **kwargs)
    print("-- constructed")

    def digest(value):
        if isinstance(value, np.ndarray):
            layout = f"{value.dtype.str}{value.shape}{value.flags.c_contiguous}"
            return layout + hashlib.sha256(value.tobytes()).hexdigest()
        return repr(value)

    def attributes():
        return {k: digest(v) for k, v in vars(r).items() if k not in TIMING}

    def sensors():
        out = {"poses": r.get_poses().tolist(), "encoders": r.get_encoders().tolist(),
               "acc": r.get_accelerations().tolist(), "gyro": r.get_gyros().tolist(),
               "mag": r.get_magnetic_fields().tolist(), "orientation": r.get_orientations().tolist()}
        if cfg.get("sensors"):
            out["distances"] = np.nan_to_num(r.get_distances(), nan=-9).tolist()
            out["endpoints"] = np.nan_to_num(r.get_distance_endpoints(), nan=-9).tolist()
        r.step()  # get_poses above: the next call must be a step
        return out

    def report():
        rep = r.validation_report()
        source = rep["startup"].pop("source")
        for k in ("wall_time_s", "drive_wall_time_s"):
            rep["startup"].pop(k)
        rep.pop("wall_time_s"); rep.pop("step_compute_s")
        return rep, source

    result = {"iteration": r._iteration, "attributes_after_startup": attributes()}
    result["np_state"] = digest(np.random.get_state()[1]) + repr(np.random.get_state()[2:])
    result["random_state"] = hashlib.sha256(repr(random.getstate()).encode()).hexdigest()
    result["report_after_startup"], result["source"] = report()
    result["sensors_after_startup"] = sensors()
    for k in range(25):
        r.get_poses()
        r.set_velocities(np.arange(cfg["n"]), np.array([[0.1] * cfg["n"], [0.6 * (-1) ** k] * cfg["n"]]))
        r.step()
    r.debug()
    result["report_after_steps"] = report()[0]
    result["attributes_after_steps"] = attributes()
    result["next_draws"] = [np.random.rand(3).tolist(), np.random.randn(2).tolist(), random.random(),
                            random.sample(range(100), 3)]
    json.dump(result, open(out, "w"))
    """
).replace("TIMING", repr(sorted(_TIMING)))


def _child(cfg: dict, tmp_path: Path, name: str, **env: str) -> tuple[dict, str]:
    out = tmp_path / f"{name}.json"
    environ = dict(os.environ, RPS_HEADLESS="1", RPS_REALTIME="0", **env)
    proc = subprocess.run([sys.executable, "-c", CHILD, json.dumps(cfg), str(out)], env=environ,
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert "Traceback" not in proc.stderr
    return json.loads(out.read_text()), proc.stdout


@pytest.mark.parametrize("cfg", [TWO_SENSORS, THREE_RANDOM], ids=["two-robots-sensors", "three-random-goals"])
def test_cold_and_warm_processes_agree_on_every_observable(cfg, tmp_path):
    cache = {"RPS_CACHE_DIR": str(tmp_path / "cache"), "RPS_STARTUP_CACHE": "1"}
    cold, cold_out = _child(cfg, tmp_path, "cold", **cache)
    assert len(list((tmp_path / "cache").glob("startup-*.npz"))) == 1
    warm, warm_out = _child(cfg, tmp_path, "warm", **cache)
    plain, plain_out = _child(cfg, tmp_path, "plain", RPS_STARTUP_CACHE="0")
    assert (cold["source"], warm["source"], plain["source"]) == ("computed", "restored", "computed")
    assert cold["iteration"] > 100
    assert cold_out.splitlines()[:3] == [f"Initializing {cfg['n']} robots to initial conditions...",
                                         "At initial conditions... Starting Experiment", "-- constructed"]
    for other, text in ((warm, warm_out), (plain, plain_out)):
        assert text == cold_out  # the start-up's lines (printed again when restored) and debug()'s, identical
        for key in cold:
            if key != "source":
                assert other[key] == cold[key], key


@pytest.fixture
def cache(tmp_path, monkeypatch):
    """The start-up cache on, in a folder of this test."""
    folder = tmp_path / "cache"
    monkeypatch.setenv("RPS_CACHE_DIR", str(folder))
    monkeypatch.setenv("RPS_STARTUP_CACHE", "1")
    return folder


def _build(cfg=ONE, seed=0, **kwargs):
    np.random.seed(seed)
    random.seed(seed)
    ic = np.array(cfg["ic"]) if cfg["ic"] is not None else np.array([])
    return robotarium.Robotarium(number_of_robots=cfg["n"], initial_conditions=ic, sim_in_real_time=False, **kwargs)


def _source(r) -> str:
    return r.validation_report()["startup"]["source"]


def _outcome(r) -> tuple:
    """What a script sees right after the construction (and the generators' next draws, which it consumes)."""
    return (r.get_poses().tobytes(), r._iteration, r.get_encoders().tobytes(), r.get_gyros().tobytes(),
            np.random.get_state()[1].tobytes(), np.random.get_state()[2:], random.getstate(),
            np.random.rand(), random.random())


def _entries(folder: Path) -> list[Path]:
    return sorted(folder.glob("startup-*.npz"))


def test_restored_in_process_equals_computed_and_reports_its_source(cache, capsys):
    first = _build()
    cold = _outcome(first)
    text = capsys.readouterr().out
    assert _source(first) == "computed" and len(_entries(cache)) == 1
    second = _build()
    assert _source(second) == "restored" and _outcome(second) == cold
    assert capsys.readouterr().out == text == "Initializing 1 robots to initial conditions...\n" \
        "At initial conditions... Starting Experiment\n"
    startup = second.validation_report()["startup"]
    assert startup["steps"] == first.validation_report()["startup"]["steps"] == 333
    assert startup["drive_wall_time_s"] == first.validation_report()["startup"]["drive_wall_time_s"]
    assert 0 < startup["wall_time_s"] < 5
    skipped = _build(skip_initialization=True)
    assert _source(skipped) == "skipped"


@pytest.mark.parametrize(
    "change",
    ["seed", "np_random_only", "initial_conditions", "version", "source", "numeric_class", "qp", "sensors", "cap",
     "class_constant"],
)
def test_another_input_misses(change, cache, monkeypatch):
    assert _source(_build()) == "computed"
    seed, cfg, kwargs = 0, ONE, {}
    if change == "seed":
        seed = 1
    elif change == "np_random_only":  # the same chargers (Python's random), other sensor noise (np.random)
        monkeypatch.setattr(np.random, "seed", lambda s, real=np.random.seed: real(s + 1))
    elif change == "initial_conditions":
        cfg = {"n": 1, "ic": [[0.2], [0.1], [0.6]]}
    elif change == "version":
        monkeypatch.setattr(_startup_cache, "package_version", lambda: "999.0")
    elif change == "source":
        monkeypatch.setattr(_startup_cache, "source_digest", lambda: "0" * 64)
    elif change == "numeric_class":  # an entry of one class is never restored on another
        other = "fused" if _numerics.numeric_class() != "fused" else "plain"
        monkeypatch.setattr(_numerics, "numeric_class", lambda: other)
    elif change == "qp":
        monkeypatch.setenv("RPS_QP", "cvxopt")
    elif change == "sensors":
        kwargs["use_distance_sensors"] = True
    elif change == "cap":
        monkeypatch.setattr(robotarium, "STARTUP_MAX_STEPS", 20000)
    else:
        monkeypatch.setattr(robotarium.Robotarium, "TIME_STEP", 0.034)
    assert _source(_build(cfg, seed, **kwargs)) == "computed"
    assert len(_entries(cache)) == 2
    assert _source(_build(cfg, seed, **kwargs)) == "restored"


def test_key_covers_both_random_states_and_the_goals():
    r = _build(skip_initialization=True)
    goals = np.array(ONE["ic"])
    key = _startup_cache.startup_key(r, goals)
    assert key is not None and key == _startup_cache.startup_key(r, goals)
    random.random()
    assert _startup_cache.startup_key(r, goals) != key
    key = _startup_cache.startup_key(r, goals)
    np.random.randn()  # a Gaussian: the cached second value is part of the state too
    assert _startup_cache.startup_key(r, goals) != key
    key = _startup_cache.startup_key(r, goals)
    assert _startup_cache.startup_key(r, goals + 1e-12) != key
    strided = goals.repeat(2, axis=0)[::2]  # the same numbers, not contiguous: numpy may round otherwise
    assert np.array_equal(strided, goals) and _startup_cache.startup_key(r, strided) != key


def test_drawing_and_pacing_options_share_the_entry(cache, monkeypatch):
    """What only draws or paces is not keyed: the drive is the same (a headless figure is not drawn on)."""
    assert _source(_build()) == "computed"
    monkeypatch.setenv("RPS_VIDEO", str(cache.parent / "clip.gif"))
    r = _build(show_figure=True, show_robot_patches=False)
    assert _source(r) == "restored" and r._figure is not None
    for _ in range(3):
        r.get_poses()
        r.step()
    r.debug()


def test_on_screen_figure_and_subclass_always_drive(cache, monkeypatch):
    """The drive an on-screen figure shows is drawn, so driven; a subclass's steps may differ, so driven."""
    import matplotlib.pyplot as plt

    cap = robotarium.STARTUP_MAX_STEPS
    monkeypatch.setenv("RPS_HEADLESS", "0")
    monkeypatch.setattr(robotarium, "STARTUP_MAX_STEPS", 3)  # drawn steps are slow on Agg
    for _ in range(2):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # Agg cannot show a window; the three steps do not reach the goal
            r = _build(show_figure=True)
        assert _source(r) == "computed" and r._figure is not None and not r._figure.headless
        plt.close("all")
    assert not _entries(cache)

    class Mine(robotarium.Robotarium):
        pass

    monkeypatch.setenv("RPS_HEADLESS", "1")
    monkeypatch.setattr(robotarium, "STARTUP_MAX_STEPS", cap)
    for _ in range(2):
        np.random.seed(0)
        random.seed(0)
        r = Mine(number_of_robots=1, initial_conditions=np.array(ONE["ic"]), sim_in_real_time=False)
        assert _source(r) == "computed"
    assert not _entries(cache)


def test_cache_off_writes_nothing(tmp_path, monkeypatch):
    folder = tmp_path / "cache"
    monkeypatch.setenv("RPS_CACHE_DIR", str(folder))
    monkeypatch.setenv("RPS_STARTUP_CACHE", "0")
    assert _source(_build()) == _source(_build()) == "computed"
    assert not folder.exists()


def test_bad_switch_names_the_variable(monkeypatch):
    monkeypatch.setenv("RPS_STARTUP_CACHE", "sometimes")
    state = np.random.get_state()[1].copy()
    with pytest.raises(ArgumentError, match="RPS_STARTUP_CACHE"):
        robotarium.Robotarium(number_of_robots=1)
    assert (np.random.get_state()[1] == state).all()  # before any draw


def test_default_folder_is_the_users_cache_folder():
    assert _environment.default_cache_dir({"XDG_CACHE_HOME": "/x/cache", "HOME": "/h"}) == Path("/x/cache/rps")
    if sys.platform.startswith("linux"):
        assert _environment.default_cache_dir({"XDG_CACHE_HOME": "relative", "HOME": "/h"}) == Path("/h/.cache/rps")
        assert _environment.default_cache_dir({"HOME": "/h"}) == Path("/h/.cache/rps")
    settings = _environment.read_settings({"RPS_CACHE_DIR": "~/elsewhere", "HOME": "/h"})
    assert settings.cache_dir == Path("~/elsewhere").expanduser() and settings.startup_cache
    assert not _environment.read_settings({"RPS_STARTUP_CACHE": "off"}).startup_cache


# ----------------------------------------------------------------------------- faults: recomputed, replaced
def _corrupt(path: Path, how: str, other: Path | None = None) -> None:
    if how == "truncated":
        path.write_bytes(path.read_bytes()[: path.stat().st_size // 2])
    elif how == "garbage":
        path.write_bytes(np.random.default_rng(0).bytes(4000))
    elif how == "empty":
        path.write_bytes(b"")
    elif how == "npy":  # a numpy file, not an archive
        with open(path, "wb") as fh:
            np.save(fh, np.arange(5))
    elif how == "pickle":  # an archive that needs pickle
        with open(path, "wb") as fh:
            np.savez(fh, meta=np.array([{"schema": _startup_cache.SCHEMA}], dtype=object))
    elif how == "schema":  # an entry of another format version
        with np.load(path) as z:
            arrays = dict(z)
        meta = json.loads(str(arrays["meta"][()]))
        meta["schema"] = "rps-startup-cache/0"
        arrays["meta"] = np.array(json.dumps(meta))
        with open(path, "wb") as fh:
            np.savez(fh, **arrays)
    elif how == "other_key":  # a whole, valid entry of another start-up, under this start-up's name
        assert other is not None
        path.write_bytes(other.read_bytes())
    elif how == "wrong_shape":  # right key, but the poses of another team size
        with np.load(path) as z:
            arrays = dict(z)
        arrays["attr._poses"] = np.zeros((3, 4))
        with open(path, "wb") as fh:
            np.savez(fh, **arrays)


@pytest.mark.parametrize("how", ["truncated", "garbage", "empty", "npy", "pickle", "schema", "other_key",
                                 "wrong_shape"])
def test_a_bad_entry_is_recomputed_and_replaced(how, cache, capsys, caplog):
    reference = _outcome(_build())
    (entry,) = _entries(cache)
    other = None
    if how == "other_key":
        _build(seed=5)
        (other,) = [p for p in _entries(cache) if p != entry]
    _corrupt(entry, how, other)
    capsys.readouterr()
    with caplog.at_level(logging.INFO, logger="rps._startup_cache"):
        r = _build()
    assert _source(r) == "computed" and _outcome(r) == reference
    assert "ignoring" in caplog.text and (how != "other_key" or "another key" in caplog.text)
    captured = capsys.readouterr()
    assert "Traceback" not in captured.err and captured.out.count("Initializing") == 1
    r = _build()
    assert _source(r) == "restored" and _outcome(r) == reference  # replaced by a good entry


def test_read_only_folder_reads_but_never_writes(cache, monkeypatch):
    reference = _outcome(_build())
    (entry,) = _entries(cache)

    def refuse(*args, **kwargs):
        raise PermissionError(13, "Permission denied")

    real = _startup_cache.tempfile.mkstemp
    monkeypatch.setattr(_startup_cache.tempfile, "mkstemp", refuse)  # what a read-only folder does, root or not
    r = _build()
    assert _source(r) == "restored" and _outcome(r) == reference
    assert _source(_build(seed=3)) == "computed" and _entries(cache) == [entry]
    monkeypatch.setattr(_startup_cache.tempfile, "mkstemp", real)
    if os.geteuid() != 0:  # root writes anyway: the real permission bits only hold for other users
        cache.chmod(0o555)
        try:
            assert _source(_build(seed=4)) == "computed" and _entries(cache) == [entry]
            assert _source(_build()) == "restored"
        finally:
            cache.chmod(0o755)


def test_missing_folder_is_created_uncreatable_one_is_no_cache(tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("RPS_STARTUP_CACHE", "1")
    deep = tmp_path / "a" / "b" / "c"
    monkeypatch.setenv("RPS_CACHE_DIR", str(deep))
    assert _source(_build()) == "computed" and len(_entries(deep)) == 1
    assert _source(_build()) == "restored"
    (tmp_path / "file").write_text("not a folder")
    monkeypatch.setenv("RPS_CACHE_DIR", str(tmp_path / "file" / "cache"))
    assert _source(_build()) == _source(_build()) == "computed"
    assert "Traceback" not in capsys.readouterr().err


WRITER = textwrap.dedent(
    """
    import sys
    from pathlib import Path
    import numpy as np
    from rps import _startup_cache
    folder, key, source, rounds = Path(sys.argv[1]), sys.argv[2], sys.argv[3], int(sys.argv[4])
    with np.load(source) as z:
        arrays = dict(z)
    for _ in range(rounds):
        assert _startup_cache.write_entry(folder, key, arrays) is not None
    """
)


def test_concurrent_writers_never_leave_or_show_a_partial_entry(cache, tmp_path, caplog):
    _build()
    (entry,) = _entries(cache)
    key = entry.name[len("startup-"):-len(".npz")]
    source = tmp_path / "source.npz"
    source.write_bytes(entry.read_bytes())
    r = _build(skip_initialization=True)  # something to check the entries against
    writers = [subprocess.Popen([sys.executable, "-c", WRITER, str(cache), key, str(source), "150"])
               for _ in range(2)]
    reads = 0
    with caplog.at_level(logging.INFO, logger="rps._startup_cache"):
        while any(w.poll() is None for w in writers):
            assert _startup_cache.read_entry(entry, key, r) is not None
            reads += 1
    assert all(w.wait() == 0 for w in writers)
    assert reads > 0 and "ignoring" not in caplog.text
    assert [p.name for p in cache.iterdir()] == [entry.name]  # no temporary file left


def test_two_processes_computing_the_same_start_up(cache, tmp_path):
    env = dict(os.environ, RPS_HEADLESS="1", RPS_REALTIME="0")
    procs = [subprocess.Popen([sys.executable, "-c", CHILD, json.dumps(ONE), str(tmp_path / f"{i}.json")],
                              env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True) for i in range(2)]
    outs = [p.communicate(timeout=300) for p in procs]
    assert all(p.returncode == 0 for p in procs), outs
    results = [json.loads((tmp_path / f"{i}.json").read_text()) for i in range(2)]
    assert [p.name for p in cache.iterdir()] == [_entries(cache)[0].name]
    warm, _ = _child(ONE, tmp_path, "warm")
    assert warm["source"] == "restored"
    for result in results:
        assert {k: v for k, v in result.items() if k != "source"} == {k: v for k, v in warm.items() if k != "source"}


def test_folder_stays_under_the_bound_oldest_first(cache, monkeypatch):
    now = time.time()
    _build(seed=0)
    (first,) = _entries(cache)
    os.utime(first, (now - 100, now - 100))
    _build(seed=1)
    (second,) = [p for p in _entries(cache) if p != first]
    os.utime(second, (now - 50, now - 50))
    monkeypatch.setattr(_startup_cache, "MAX_CACHE_BYTES", int(2.5 * first.stat().st_size))
    foreign = cache / "notes.txt"
    foreign.write_bytes(b"x" * 10 * first.stat().st_size)  # not ours: never removed, not counted
    stale, fresh = cache / ".startup-dead.tmp", cache / ".startup-writing.tmp"
    stale.write_bytes(b"half")
    fresh.write_bytes(b"half")
    os.utime(stale, (now - 7200, now - 7200))
    _build(seed=2)  # a third entry: past the bound, the oldest goes
    names = {p.name for p in _entries(cache)}
    assert len(names) == 2 and second.name in names and first.name not in names
    assert foreign.exists() and fresh.exists() and not stale.exists()
    assert sum(p.stat().st_size for p in _entries(cache)) <= _startup_cache.MAX_CACHE_BYTES


def test_restore_counts_as_use(cache, monkeypatch):
    """The least recently *used* entry goes first: a restore marks its entry used."""
    _build()
    (first,) = _entries(cache)
    os.utime(first, (time.time() - 1000,) * 2)
    _build(seed=1)
    (second,) = [p for p in _entries(cache) if p != first]
    # Older than now by more than the file system's clock tick (a coarse tick could tie it with the touch).
    os.utime(second, (time.time() - 500,) * 2)
    assert _source(_build()) == "restored"  # touches the first entry
    size = first.stat().st_size
    _startup_cache.evict(cache, limit=int(1.5 * size))
    assert _entries(cache) == [first]


def test_straggler_warning_is_given_again_where_the_script_built_the_robotarium(cache, monkeypatch):
    monkeypatch.setattr(robotarium, "STARTUP_MAX_STEPS", 5)
    records = []
    for expected in ("computed", "restored"):
        with pytest.warns(RuntimeWarning, match=r"robots \[0\] did not reach") as caught:
            r = _build()
        assert _source(r) == expected and r.validation_report()["startup"]["robots_placed_directly"] == [0]
        (w,) = [w for w in caught if issubclass(w.category, RuntimeWarning)]
        records.append((str(w.message), w.filename, _outcome(r)))
    assert records[0] == records[1] and records[0][1] == __file__


def test_a_drive_that_shows_another_warning_is_not_stored(cache, monkeypatch):
    real = _startup.spaced_poses

    def warning(*args, **kwargs):
        warnings.warn("something the drive said", UserWarning, stacklevel=2)
        return real(*args, **kwargs)

    monkeypatch.setattr(_startup, "spaced_poses", warning)
    for _ in range(2):
        with pytest.warns(UserWarning, match="something the drive said"):
            assert _source(_build()) == "computed"
    assert not _entries(cache)


def test_installed_versions_are_importlib_metadatas_without_importing_it(tmp_path: Path) -> None:
    import importlib.metadata as md

    for name in ("numpy", "scipy", "cvxopt", "pytest", "resilient-robotarium", "resilient_robotarium"):
        assert _environment.installed_version(name) == md.version(name), name
    assert _environment.installed_version("no-such-distribution-anywhere") is None
    code = (
        "import sys\n"
        "from rps import _environment\n"
        "assert _environment.installed_version('numpy')\n"
        "print('importlib.metadata' in sys.modules)\n"
    )
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stderr
    assert res.stdout.strip() == "False"


def test_a_distribution_without_a_dist_info_folder_is_found_by_importlib_metadata(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    egg = tmp_path / "site"
    (egg / "oldstyle.egg-info").mkdir(parents=True)
    (egg / "oldstyle.egg-info" / "PKG-INFO").write_text("Metadata-Version: 1.0\nName: oldstyle\nVersion: 3.1.4\n")
    monkeypatch.syspath_prepend(str(egg))
    assert _environment.installed_version("oldstyle") == "3.1.4"
