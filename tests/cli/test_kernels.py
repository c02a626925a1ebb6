"""``resilient kernels``: the state of the compiled DoA rows, and building or removing them."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

from resilient.cli.main import main
from resilient.simulation import doa_ahead


def _state(capsys: pytest.CaptureFixture[str]) -> dict:
    capsys.readouterr()
    assert main(["kernels", "--json"]) == 0
    return json.loads(capsys.readouterr().out)


def test_show_clear_and_build(
    ahead_folder: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    key = doa_ahead.build_key()
    assert key is not None
    built = doa_ahead.module_path(ahead_folder, key)

    def copy_compile(out_dir: Path, file_name: str) -> None:  # the session's module, as a compile leaves it
        shutil.copy2(built, Path(out_dir) / file_name)

    monkeypatch.setattr(doa_ahead, "_compile", copy_compile)
    monkeypatch.setenv("RESILIENT_CACHE_DIR", str(tmp_path / "cache"))
    assert _state(capsys)["state"] == "missing"
    assert main(["kernels"]) == 0
    assert "not built: the next dry run builds them" in capsys.readouterr().out
    assert main(["kernels", "--build"]) == 0
    out = capsys.readouterr().out
    assert "built: dry runs lend them" in out and str(tmp_path / "cache") in out
    assert _state(capsys)["state"] == "built"
    assert doa_ahead.load() is not None
    assert main(["kernels", "--clear"]) == 0
    assert _state(capsys)["state"] == "missing"
    assert list((tmp_path / "cache").iterdir()) == []


def test_a_failed_build_is_one_line_and_status_1(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    if doa_ahead.build_key() is None:
        pytest.skip("numba (the fast extra) not installed")

    def broken(out_dir: Path, file_name: str) -> None:
        raise OSError("cc: not found")

    monkeypatch.setattr(doa_ahead, "_compile", broken)
    monkeypatch.setenv("RESILIENT_CACHE_DIR", str(tmp_path / "cache"))
    assert main(["kernels", "--build"]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("resilient kernels: error:") and "cc: not found" in err[0]
    assert main(["kernels"]) == 0
    assert "the last build failed (OSError: cc: not found)" in capsys.readouterr().out


def test_without_numba_it_says_so(monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]) -> None:
    monkeypatch.setattr(doa_ahead, "build_key", lambda: None)
    assert main(["kernels"]) == 0
    assert "numba is not installed" in capsys.readouterr().out
    assert main(["kernels", "--build"]) == 1
    assert "need numba" in capsys.readouterr().err
