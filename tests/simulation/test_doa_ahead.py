"""The DoA rows built ahead of time: lent without numba, and never trusted when the cache is not sound.

Their numbers are checked against numpy's in ``test_doa_kernels.py`` (every
test of the compiled rows runs on both compiled forms); here: what a dry run
imports, and the cache's faults. Builds other than the session's one
(``ahead_folder``) are made by copying its module, so each fault costs
milliseconds, not a compile.
"""

from __future__ import annotations

import json
import logging
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from resilient.method import host_kernels
from resilient.simulation import doa_ahead, kernels


def _copy(src: Path, dst: Path) -> Path:
    """A cache folder holding a copy of this machine's built module and its record."""
    dst.mkdir(parents=True, exist_ok=True)
    shutil.copy2(_module(src), _module(dst))
    shutil.copy2(_record(src), _record(dst))
    return dst


def _record(folder: Path) -> Path:
    key = doa_ahead.build_key()
    assert key is not None
    return folder / f"doa-rows-{key[:32]}.json"


def _module(folder: Path) -> Path:
    key = doa_ahead.build_key()
    assert key is not None
    return doa_ahead.module_path(folder, key)


def test_a_dry_run_lends_the_built_rows_without_importing_numba(ahead_folder: Path) -> None:
    code = (
        "import sys\n"
        "from resilient.method import host_kernels\n"
        "from resilient.simulation import kernels\n"
        "assert kernels.lend_to_teams() == 'numba-aot', 'not lent'\n"
        "assert host_kernels.doa_rows() is not None\n"
        "assert 'numba' not in sys.modules, 'numba imported'\n"
    )
    env = dict(os.environ, RESILIENT_CACHE_DIR=str(ahead_folder))
    env.pop("RESILIENT_KERNEL", None)
    res = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stderr


def test_the_kernel_choices_of_a_dry_run(ahead_folder: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("RESILIENT_CACHE_DIR", str(ahead_folder))
    try:
        for value, want in (("auto", "numba-aot"), ("numba", "numba-aot"), ("numpy", "numpy")):
            monkeypatch.setenv("RESILIENT_KERNEL", value)
            assert kernels.lend_to_teams() == want
            assert (host_kernels.doa_rows() is None) == (want == "numpy")
    finally:
        host_kernels.install_doa_rows(None)


@pytest.mark.parametrize("damage", ["truncated", "replaced"])
def test_a_damaged_module_is_never_imported_and_is_removed(
    ahead_folder: Path, tmp_path: Path, damage: str, caplog: pytest.LogCaptureFixture
) -> None:
    folder = _copy(ahead_folder, tmp_path / "cache")
    module = _module(folder)
    data = module.read_bytes()
    module.write_bytes(data[: len(data) // 2] if damage == "truncated" else bytes(len(data)))
    with caplog.at_level(logging.WARNING):
        assert doa_ahead.load(folder) is None
    assert "not the recorded module" in caplog.text
    assert not module.exists() and not _record(folder).exists()
    assert doa_ahead.status(folder)["state"] == "missing"


@pytest.mark.parametrize("record", ["{not json", json.dumps({"schema": "other/1"}), json.dumps([1, 2])])
def test_an_unreadable_or_foreign_record_is_a_miss(ahead_folder: Path, tmp_path: Path, record: str) -> None:
    folder = _copy(ahead_folder, tmp_path / "cache")
    _record(folder).write_text(record)
    assert doa_ahead.load(folder) is None
    assert doa_ahead.status(folder)["state"] == "missing"


def test_a_record_of_another_key_is_a_miss(ahead_folder: Path, tmp_path: Path) -> None:
    folder = _copy(ahead_folder, tmp_path / "cache")
    rec = json.loads(_record(folder).read_text())
    rec["key"] = "0" * 64
    _record(folder).write_text(json.dumps(rec))
    assert doa_ahead.load(folder) is None


def test_another_numba_or_source_is_another_key(monkeypatch: pytest.MonkeyPatch) -> None:
    if not kernels.numba_available():
        pytest.skip("numba (the fast extra) not installed")
    from rps import _environment

    key = doa_ahead.build_key()
    real = _environment.installed_version
    try:  # the key is computed once per process: each change is looked at afresh
        monkeypatch.setattr(_environment, "installed_version", lambda name: "0.0.1" if name == "numba" else real(name))
        doa_ahead.build_key.cache_clear()
        assert doa_ahead.build_key() not in (None, key)
        monkeypatch.setattr(_environment, "installed_version", real)
        monkeypatch.setattr(doa_ahead, "_SIGNATURE", doa_ahead._SIGNATURE + " ")
        doa_ahead.build_key.cache_clear()
        assert doa_ahead.build_key() != key
    finally:
        monkeypatch.undo()
        doa_ahead.build_key.cache_clear()
    assert doa_ahead.build_key() == key


def _compiling_by_copy(ahead_folder: Path, folder: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """``folder`` made, and builds into it that copy the session's module (as a compile would leave it)."""

    def compile_(out_dir: Path, file_name: str) -> None:
        shutil.copy2(_module(ahead_folder), Path(out_dir) / file_name)

    monkeypatch.setattr(doa_ahead, "_compile", compile_)
    folder.mkdir(parents=True)
    return folder


def test_a_build_writes_module_and_record_atomically_and_loads(
    ahead_folder: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    folder = _compiling_by_copy(ahead_folder, tmp_path / "cache", monkeypatch) / "new"  # made by the build
    assert doa_ahead.status(folder)["state"] == "missing"
    assert doa_ahead.build(folder) == _module(folder)
    assert doa_ahead.status(folder)["state"] == "built"
    assert doa_ahead.load(folder) is not None
    assert sorted(p.name for p in folder.iterdir()) == sorted([_module(folder).name, _record(folder).name])


def test_a_build_keeps_the_newest_builds_and_clears_dead_leftovers(
    ahead_folder: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    folder = _compiling_by_copy(ahead_folder, tmp_path / "cache", monkeypatch)
    suffix = _module(folder).name.split(".", 1)[1]
    old = time.time() - 7200
    for k in range(doa_ahead.MAX_BUILDS + 2):  # builds of other versions, the oldest first
        for name in (f"doa-rows-{k:032x}.json", f"doa-rows-{k:032x}.{suffix}"):
            (folder / name).write_text("x")
            os.utime(folder / name, (old + k, old + k))
    dead, fresh = folder / ".doa-rows-build-dead", folder / ".doa-rows-build-fresh"
    dead.mkdir()
    fresh.mkdir()
    os.utime(dead, (old, old))
    assert doa_ahead.build(folder) == _module(folder)
    records = sorted(p.name for p in folder.glob("doa-rows-*.json"))
    others = [f"doa-rows-{k:032x}.json" for k in range(3, doa_ahead.MAX_BUILDS + 2)]  # the newest seven
    assert records == sorted([_record(folder).name, *others])
    assert len(list(folder.glob(f"doa-rows-*.{suffix}"))) == doa_ahead.MAX_BUILDS
    assert not dead.exists() and fresh.exists()  # a running build's folder stays


def test_a_build_in_progress_elsewhere_is_not_waited_for(
    ahead_folder: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    folder = _compiling_by_copy(ahead_folder, tmp_path / "cache", monkeypatch)
    key = doa_ahead.build_key()
    assert key is not None
    lock = folder / f".doa-rows-{key[:32]}.lock"
    lock.write_text("12345")
    assert doa_ahead.build(folder) is None  # another writer holds it: this run goes on without
    old = time.time() - 2 * doa_ahead._LOCK_STALE_S
    os.utime(lock, (old, old))  # a dead writer's lock
    assert doa_ahead.build(folder) == _module(folder)
    assert not lock.exists()


def _dry_run_cache(folder: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """``folder`` as the cache of a dry run with the default kernel choice (skips without numba)."""
    if not kernels.numba_available():
        pytest.skip("numba (the fast extra) not installed")
    monkeypatch.setenv("RESILIENT_CACHE_DIR", str(folder))
    monkeypatch.delenv("RESILIENT_KERNEL", raising=False)
    return folder


def test_a_failed_build_is_recorded_and_auto_does_not_retry_it(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, caplog: pytest.LogCaptureFixture
) -> None:
    folder = _dry_run_cache(tmp_path / "cache", monkeypatch)
    calls = []

    def broken(out_dir: Path, file_name: str) -> None:
        calls.append(file_name)
        raise FileNotFoundError("cc: no such compiler")

    monkeypatch.setattr(doa_ahead, "_compile", broken)
    try:
        with caplog.at_level(logging.WARNING):
            assert kernels.lend_to_teams() == "numpy"
        assert "no such compiler" in caplog.text and len(calls) == 1
        state = doa_ahead.status(folder)
        assert state["state"] == "failed" and "no such compiler" in state["reason"]
        assert kernels.lend_to_teams() == "numpy" and len(calls) == 1  # not retried on every run
        assert kernels.lend_to_teams("numba") == "numba"  # asked for: numba's just-in-time rows
        with pytest.raises(RuntimeError, match="no such compiler"):
            doa_ahead.build(folder)  # an explicit build does retry
        assert len(calls) == 2
    finally:
        host_kernels.install_doa_rows(None)


def test_a_cache_folder_that_cannot_be_made_means_numpy(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, caplog: pytest.LogCaptureFixture
) -> None:
    blocker = tmp_path / "a-file"
    blocker.write_text("")
    _dry_run_cache(blocker / "cache", monkeypatch)  # under a file: cannot be made
    try:
        with caplog.at_level(logging.WARNING):
            assert kernels.lend_to_teams() == "numpy"
        assert "not built" in caplog.text
    finally:
        host_kernels.install_doa_rows(None)


def test_the_self_check_runs_the_full_search_and_sees_one_ulp(ahead_folder: Path) -> None:
    fn = doa_ahead.load(ahead_folder)
    assert fn is not None
    outputs = []

    def recorded(*args):
        out = fn(*args)
        outputs.append(out[0].copy())
        return out

    assert doa_ahead.self_check(recorded)
    assert len(outputs) == 4 and all((g > 0).sum() >= 2 for g in outputs)  # liars found: the whole search ran

    def off_by_one_ulp(*args):
        g, shift = fn(*args)
        return np.where(g > 0, np.nextafter(g, np.inf), g), shift

    assert not doa_ahead.self_check(off_by_one_ulp)


def test_a_build_that_fails_the_self_check_is_recorded_as_failed(
    ahead_folder: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    folder = _copy(ahead_folder, tmp_path / "cache")
    monkeypatch.setattr(doa_ahead, "self_check", lambda rows: False)  # as if this machine computed other bits
    assert doa_ahead.load(folder) is None
    state = doa_ahead.status(folder)
    assert state["state"] == "failed" and "self-check" in state["reason"]
    assert doa_ahead.load(folder) is None  # and stays unused
