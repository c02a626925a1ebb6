"""`resilient bundle`: one readable file that runs where cvxpy, filterpy and resilient are absent."""

from __future__ import annotations

import ast
import os
import subprocess
import sys
from pathlib import Path

import pytest
from _cli_helpers import write_blocker
from hypothesis import given, settings
from hypothesis import strategies as st

from resilient.bundle import SCRIPT_MARKER, BundleError, bundle_script, shipped_modules, string_literal
from resilient.check.static import static_findings


@settings(max_examples=150, deadline=None)
@given(st.text(alphabet=st.characters(blacklist_categories=("Cs",)), max_size=60))
def test_string_literal_round_trips_any_text(text: str) -> None:
    assert ast.literal_eval(string_literal(text)) == "\n" + text


@pytest.mark.parametrize(
    "text", ["a'''b", 'a"""b', "a'''b\"\"\"c", "ends with \\", "ends'", 'ends"', "cr\rlf", "x = r'\\d'\n"]
)
def test_string_literal_tricky_cases(text: str) -> None:
    lit = string_literal(text)
    assert ast.literal_eval(lit) == "\n" + text


def test_ordinary_source_is_embedded_verbatim() -> None:
    src = 'import re\nPAT = re.compile(r"\\d+\\n")\n'
    assert string_literal(src) == "r'''\n" + src + "'''"


SCRIPT = '''\
"""A script that uses resilient, a companion module and filterpy through resilient-style code."""
from __future__ import annotations

import sys

import numpy as np

import helper
from resilient.method import log_writer
from resilient.method.streams import Streams

s = Streams(np.random.default_rng(7))
values = s.normal("measurement", (3, 2))
print("VALUES", np.round(values, 12).tolist())
print("HELPER", helper.kalman_once())
rec = log_writer.LogRecorder(1, 0.033)
print("LOADED", sorted(m for m in sys.modules if m.split(".")[0] in ("resilient", "filterpy", "cvxpy", "helper")))
'''

HELPER = """\
import numpy as np
from filterpy.kalman import KalmanFilter


def kalman_once():
    kf = KalmanFilter(dim_x=2, dim_z=2)
    kf.H = np.eye(2)
    kf.predict()
    kf.update(np.array([1.0, 2.0]))
    return np.round(kf.x.ravel(), 12).tolist()


def offline_only():
    import cvxpy  # not on the testbed: the bundle leaves this out and says so

    return cvxpy
"""


def _run(script: Path, cwd: Path, blocker: Path | None) -> subprocess.CompletedProcess:
    env = dict(os.environ)
    if blocker is not None:
        env["PYTHONPATH"] = str(blocker)
    return subprocess.run([sys.executable, str(script)], cwd=cwd, env=env, capture_output=True, text=True, timeout=120)


@pytest.fixture
def project(tmp_path: Path) -> Path:
    src = tmp_path / "src"
    src.mkdir()
    (src / "main.py").write_text(SCRIPT)
    (src / "helper.py").write_text(HELPER)
    return src


def test_bundle_runs_without_cvxpy_filterpy_resilient_and_matches(project: Path, tmp_path: Path) -> None:
    result = bundle_script(project / "main.py", tmp_path / "out")
    names = [m.name for m in result.modules]
    # The method travels whole (tests/test_bundle_boundary.py), with the companion module.
    assert {"resilient", "helper", *shipped_modules()} <= set(names)
    # filterpy cut down to the module that defines KalmanFilter and what it imports.
    assert "filterpy.kalman.kalman_filter" in names and "filterpy.kalman.UKF" not in names
    assert any("cvxpy" in s for s in result.skipped)

    blocker = write_blocker(tmp_path / "blocker")
    plain = _run(project / "main.py", project, None)
    bundled = _run(result.path, tmp_path / "out", blocker)
    assert plain.returncode == 0, plain.stderr
    assert bundled.returncode == 0, bundled.stderr
    out_plain = [line for line in plain.stdout.splitlines() if not line.startswith("LOADED")]
    out_bundled = [line for line in bundled.stdout.splitlines() if not line.startswith("LOADED")]
    assert out_plain == out_bundled
    # The blocker really hides the packages: the unbundled script fails under it.
    assert _run(project / "main.py", project, blocker).returncode != 0


def test_script_is_unchanged_and_file_is_readable(project: Path, tmp_path: Path) -> None:
    result = bundle_script(project / "main.py", tmp_path / "out")
    text = result.path.read_text()
    original = (project / "main.py").read_text()
    head_end = text.index("from __future__ import annotations\n") + len("from __future__ import annotations\n")
    rest = text.split(SCRIPT_MARKER + "\n", 1)[1]
    head_start = text.index('"""A script')
    assert text[head_start:head_end] + rest == original
    # No encoded payloads: the only code outside the script is the importer (stdlib imports only).
    imported = {a.name for n in ast.walk(ast.parse(text)) if isinstance(n, ast.Import) for a in n.names}
    imported |= {n.module for n in ast.walk(ast.parse(text)) if isinstance(n, ast.ImportFrom)}
    assert not imported & {"base64", "pickle", "marshal", "zlib", "codecs"}
    # The embedded sources are there as plain text.
    assert "def kalman_once():" in text and "class Streams:" in text
    ast.parse(text)


def test_check_passes_on_the_bundle_but_not_on_the_script(project: Path, tmp_path: Path) -> None:
    (project / "main.py").write_text(
        SCRIPT + "import rps.robotarium as robotarium\nr = robotarium.Robotarium(number_of_robots=2)\nr.debug()\n"
    )
    result = bundle_script(project / "main.py", tmp_path / "out")
    errors = [f for f in static_findings(result.path) if f.severity == "error"]
    assert errors == []
    codes = {f.code for f in static_findings(project / "main.py") if f.severity == "error"}
    assert "needs-bundle" in codes or "import-not-on-testbed" in codes


def test_module_level_import_missing_on_testbed_is_an_error(tmp_path: Path) -> None:
    (tmp_path / "helper.py").write_text("import cvxpy\n")
    (tmp_path / "main.py").write_text("import helper\n")
    with pytest.raises(BundleError, match="cvxpy .*not on the testbed"):
        bundle_script(tmp_path / "main.py", tmp_path / "out")


def test_refuses_to_overwrite_or_rebundle(project: Path, tmp_path: Path) -> None:
    with pytest.raises(BundleError, match="overwrite"):
        bundle_script(project / "main.py", project)
    first = bundle_script(project / "main.py", tmp_path / "out")
    with pytest.raises(BundleError, match="already a bundle"):
        bundle_script(first.path, tmp_path / "out2")


def test_tracebacks_show_embedded_lines(tmp_path: Path) -> None:
    (tmp_path / "helper.py").write_text("def boom():\n    raise RuntimeError('inside the helper')\n")
    (tmp_path / "main.py").write_text("import helper\nhelper.boom()\n")
    result = bundle_script(tmp_path / "main.py", tmp_path / "out")
    proc = _run(result.path, tmp_path / "out", None)
    assert proc.returncode != 0
    assert "raise RuntimeError('inside the helper')" in proc.stderr and "<bundle>/helper.py" in proc.stderr


def test_modules_only_our_rps_has_are_refused(tmp_path: Path) -> None:
    (tmp_path / "main.py").write_text("import rps.robotarium\nfrom rps.errors import ArgumentError\n")
    with pytest.raises(BundleError, match="rps.errors"):
        bundle_script(tmp_path / "main.py", tmp_path / "out")


def test_bundle_cli(project: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from resilient.cli.main import main

    (project / "main.py").write_text(
        SCRIPT + "import rps.robotarium as robotarium\nr = robotarium.Robotarium(number_of_robots=2)\nr.debug()\n"
    )
    assert main(["bundle", str(project / "main.py"), "-o", str(tmp_path / "out"), "--check"]) == 0
    out = capsys.readouterr().out
    assert "embedded modules" in out and "ready for the testbed" in out and "not embedded: cvxpy" in out
    # The check points into the embedded module at the module's own line number.
    assert "::helper:14: warning [import-not-on-testbed]" in out
    (tmp_path / "bad.py").write_text("import cvxpy\n")
    assert main(["bundle", str(tmp_path / "bad.py"), "-o", str(tmp_path / "out2")]) == 1
    assert "cvxpy" in capsys.readouterr().err
