"""The Riccati memo: scipy's numbers bit for bit, restored without scipy.linalg, and never trusted when unsound."""

from __future__ import annotations

import json
import logging
import os
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest
from scipy.linalg import solve_discrete_are

from resilient.method import host_kernels
from resilient.method.model import LTIModel
from resilient.simulation import dare_memo


def _filter_args(model: LTIModel) -> tuple[np.ndarray, ...]:
    """The arguments the steady-state filter passes (the dual pair, as ``model._steady_state`` does)."""
    return model.A.T, model.C.T, model.Q, model.R


def _models() -> list[LTIModel]:
    rng = np.random.default_rng(7)
    out = [LTIModel.robotarium(), LTIModel.robotarium(q=3e-4, r=2e-2)]
    for n, m in ((3, 2), (4, 1)):
        a = rng.normal(size=(n, n)) * 0.6
        c = rng.normal(size=(m, n))
        q = np.eye(n) * 1e-3
        out.append(LTIModel(A=a, B=np.eye(n)[:, :1], C=c, Q=q, R=np.eye(m) * 1e-2, P0=np.eye(n)))
    return out


@pytest.mark.parametrize("model", _models(), ids=["paper", "paper-other-noise", "random-3x2", "random-4x1"])
def test_solved_and_restored_are_scipys_bits(model: LTIModel, tmp_path: Path) -> None:
    args = _filter_args(model)
    want = solve_discrete_are(*args)
    first = dare_memo.DareMemo(tmp_path)
    x1 = first(*args)
    assert (first.solved, first.restored) == (1, 0)
    second = dare_memo.DareMemo(tmp_path)  # another memo of the same folder: what the next run builds
    x2 = second(*args)
    assert (second.solved, second.restored) == (0, 1)
    for x in (x1, x2):
        assert x.dtype == want.dtype and x.shape == want.shape
        assert x.tobytes() == want.tobytes()


def test_a_later_process_restores_the_solution_without_importing_scipy_linalg(tmp_path: Path) -> None:
    code = textwrap.dedent(
        """
        import json, sys
        from resilient.method.model import LTIModel
        from resilient.simulation import dare_memo
        memo = dare_memo.lend_to_teams()
        steady = LTIModel.robotarium().steady_state()
        print(json.dumps({"P": steady.P.tobytes().hex(), "K": steady.K.tobytes().hex(),
                          "restored": memo.restored, "solved": memo.solved,
                          "scipy_linalg": "scipy.linalg" in sys.modules}))
        """
    )
    env = dict(os.environ, RESILIENT_CACHE_DIR=str(tmp_path / "cache"))
    runs = []
    for _ in range(2):
        res = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=120)
        assert res.returncode == 0, res.stderr
        runs.append(json.loads(res.stdout.strip().splitlines()[-1]))
    cold, warm = runs
    assert (cold["solved"], cold["restored"], cold["scipy_linalg"]) == (1, 0, True)
    assert (warm["solved"], warm["restored"], warm["scipy_linalg"]) == (0, 1, False)
    steady = LTIModel.robotarium().steady_state()  # this process: scipy (nothing lent here)
    assert warm["P"] == cold["P"] == steady.P.tobytes().hex()
    assert warm["K"] == cold["K"] == steady.K.tobytes().hex()


def test_the_lent_memo_is_what_the_steady_state_filter_solves_with(tmp_path: Path) -> None:
    calls = []

    class Counting(dare_memo.DareMemo):
        def __call__(self, a, b, q, r):  # type: ignore[no-untyped-def]
            calls.append(1)
            return super().__call__(a, b, q, r)

    model = LTIModel.robotarium(q=1.234e-4)  # a model no other test solved in this process (steady_state is cached)
    host_kernels.install_dare_solver(Counting(tmp_path))
    try:
        steady = model.steady_state()
    finally:
        host_kernels.install_dare_solver(None)
    assert calls == [1]
    assert steady.P.tobytes() == np.asarray(solve_discrete_are(*_filter_args(model))).tobytes()


def test_the_key_follows_the_arguments_their_layout_and_the_environment(monkeypatch: pytest.MonkeyPatch) -> None:
    a, b, q, r = _filter_args(LTIModel.robotarium())
    key = dare_memo.memo_key(a, b, q, r)
    assert key is not None and key == dare_memo.memo_key(a.copy(order="F"), b, q, r)
    assert dare_memo.memo_key(a, b, q * 2.0, r) != key
    assert dare_memo.memo_key(np.ascontiguousarray(np.ones((2, 2)).T), b, q, r) != dare_memo.memo_key(
        np.asfortranarray(np.ones((2, 2))), b, q, r
    )
    env = dict(dare_memo._environment())  # type: ignore[arg-type]
    for field, other in (("scipy", "0.0"), ("numpy", "0.0"), ("numeric_class", "other")):
        monkeypatch.setattr(dare_memo, "_environment", lambda f=field, o=other: {**env, f: o})
        assert dare_memo.memo_key(a, b, q, r) != key, field


def _stored(tmp_path: Path) -> tuple[tuple[np.ndarray, ...], Path]:
    args = _filter_args(LTIModel.robotarium())
    dare_memo.DareMemo(tmp_path)(*args)
    key = dare_memo.memo_key(*args)
    assert key is not None
    path = dare_memo.entry_path(tmp_path, key)
    assert path.is_file()
    return args, path


def _corrupt_truncated(path: Path) -> None:
    path.write_bytes(path.read_bytes()[: path.stat().st_size // 2])


def _corrupt_garbage(path: Path) -> None:
    path.write_bytes(b"not an npz file at all")


def _corrupt_other_key(path: Path) -> None:
    with np.load(path) as z:
        x = z["x"]
    np.savez(path, key=np.array("0" * 64), x=x)


def _corrupt_nan(path: Path) -> None:
    with np.load(path) as z:
        key = z["key"]
    np.savez(path, key=key, x=np.full((2, 2), np.nan))


def _corrupt_shape(path: Path) -> None:
    with np.load(path) as z:
        key = z["key"]
    np.savez(path, key=key, x=np.eye(3))


def _corrupt_pickle(path: Path) -> None:
    with np.load(path) as z:
        key = z["key"]
    np.savez(path, key=key, x=np.array([{"a": 1}], dtype=object))


@pytest.mark.parametrize(
    "corrupt",
    [_corrupt_truncated, _corrupt_garbage, _corrupt_other_key, _corrupt_nan, _corrupt_shape, _corrupt_pickle],
    ids=["truncated", "garbage", "other-key", "nan", "shape", "pickled"],
)
def test_an_unsound_entry_is_solved_again_and_replaced(
    corrupt, tmp_path: Path, caplog: pytest.LogCaptureFixture
) -> None:
    args, path = _stored(tmp_path)
    corrupt(path)
    memo = dare_memo.DareMemo(tmp_path)
    with caplog.at_level(logging.INFO, logger=dare_memo.__name__):
        x = memo(*args)
    assert (memo.solved, memo.restored) == (1, 0)
    assert x.tobytes() == solve_discrete_are(*args).tobytes()
    assert "solved again" in caplog.text
    again = dare_memo.DareMemo(tmp_path)
    assert again(*args).tobytes() == x.tobytes() and again.restored == 1  # the entry was replaced by a sound one


def test_a_folder_that_cannot_be_made_means_solving_with_scipy(tmp_path: Path) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("a file where the folder would be")
    args = _filter_args(LTIModel.robotarium())
    memo = dare_memo.DareMemo(blocker / "cache")
    for _ in range(2):
        assert memo(*args).tobytes() == solve_discrete_are(*args).tobytes()
    assert (memo.solved, memo.restored) == (2, 0)


def test_no_cache_folder_lends_nothing(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(dare_memo.host_cache, "cache_dir", lambda: None)
    assert dare_memo.lend_to_teams() is None
    assert host_kernels.dare_solver() is None


def test_the_folder_keeps_the_most_recently_used_entries_and_clears_dead_writes(tmp_path: Path) -> None:
    memo = dare_memo.DareMemo(tmp_path)
    paths = []
    for i in range(5):
        args = _filter_args(LTIModel.robotarium(q=1e-4 * (i + 1)))
        memo(*args)
        key = dare_memo.memo_key(*args)
        assert key is not None
        paths.append(dare_memo.entry_path(tmp_path, key))
    for age, path in enumerate(reversed(paths)):  # explicit times: the file system's clock is coarse
        os.utime(path, (time.time() - 10 * age, time.time() - 10 * age))
    os.utime(paths[0], None)  # the oldest entry used again: kept
    dead = tmp_path / ".dare-dead.npz.abc.tmp"
    dead.write_bytes(b"half")
    os.utime(dead, (time.time() - 7200, time.time() - 7200))
    other = tmp_path / "doa-rows-someone-else.json"
    other.write_text("{}")
    dare_memo.evict(tmp_path, most=2)
    assert sorted(p.name for p in tmp_path.glob("dare-*.npz")) == sorted(p.name for p in (paths[0], paths[4]))
    assert not dead.exists() and other.exists()


def test_resilient_run_lends_the_memo_and_says_what_it_did(tmp_path: Path) -> None:
    script = tmp_path / "solve.py"
    script.write_text(
        "import sys\n"
        "from resilient.method.model import LTIModel\n"
        "LTIModel.robotarium().steady_state()\n"
        "print('scipy.linalg imported:', 'scipy.linalg' in sys.modules)\n"
    )
    env = dict(os.environ, RESILIENT_CACHE_DIR=str(tmp_path / "cache"))
    seen = []
    for k in range(2):
        out = tmp_path / f"run{k}"
        res = subprocess.run(
            [sys.executable, "-m", "resilient.cli.main", "run", str(script), "--out", str(out), "--quiet"],
            env=env, capture_output=True, text=True, timeout=300,
        )
        assert res.returncode == 0, res.stdout + res.stderr
        summary = json.loads((out / "summary.json").read_text())
        seen.append((summary["dare"], (out / "stdout.txt").read_text().strip()))
    assert seen[0] == ({"restored": 0, "solved": 1}, "scipy.linalg imported: True")
    assert seen[1] == ({"restored": 1, "solved": 0}, "scipy.linalg imported: False")
