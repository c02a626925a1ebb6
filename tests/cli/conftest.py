"""Fixtures of the command-line tests."""

from __future__ import annotations

from pathlib import Path

import pytest
from _cli_helpers import make_log


@pytest.fixture
def synthetic_log(tmp_path: Path) -> Path:
    """Path of a synthetic log in a temporary folder."""
    return make_log(tmp_path / "synthetic_log.npz")
