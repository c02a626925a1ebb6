"""`resilient check` catches each kind of finding on small bad scripts, with its line."""

from __future__ import annotations

import json
import textwrap
from pathlib import Path

import pytest

from resilient.check.preflight import check_script
from resilient.check.static import static_findings
from resilient.check.testbed import testbed_import_names as _testbed_import_names
from resilient.cli.main import main

HEADER = "import numpy as np\nimport rps.robotarium as robotarium\n"


def _write(folder: Path, text: str, name: str = "script.py") -> Path:
    path = folder / name
    path.write_text(textwrap.dedent(text))
    return path


def _codes(findings, severity: str = "error") -> dict[str, list[int | None]]:
    out: dict[str, list[int | None]] = {}
    for f in findings:
        if f.severity == severity:
            out.setdefault(f.code, []).append(f.line)
    return out


GOOD = HEADER + textwrap.dedent(
    """\
    from rps.utilities.barrier_certificates import create_uni_barrier_certificate_with_boundary
    N = 4
    r = robotarium.Robotarium(number_of_robots=N, show_figure=False, sim_in_real_time=False, skip_initialization=True,
                              initial_conditions=np.array([[-0.6, -0.2, 0.2, 0.6], [0.0, 0.0, 0.0, 0.0],
                                                           [0.0, 0.0, 0.0, 0.0]]))
    safe = create_uni_barrier_certificate_with_boundary()
    for k in range(60):
        x = r.get_poses()
        r.set_velocities(np.arange(N), safe(np.zeros((2, N)), x))
        r.step()
    r.debug()
    """
)


def test_testbed_names_cover_distribution_renames() -> None:
    names = _testbed_import_names()
    assert {"numpy", "scipy", "matplotlib", "cv2", "sklearn", "yaml", "PIL", "mpl_toolkits"} <= names
    assert not {"cvxpy", "filterpy", "resilient", "rps"} & names


def test_static_findings_each_kind_with_line(tmp_path: Path) -> None:
    (tmp_path / "companion.py").write_text("import filterpy\n")
    script = _write(
        tmp_path,
        """\
        import numpy as np
        import cvxpy as cp
        import rps.robotarium as robotarium
        from rps.utilities.barrier_certificates import create_unicycle_barrier_certificate
        from rps.utilities.misc import *
        import rps.compat
        import companion
        from resilient.method import team
        try:
            import torchvision
            import not_a_real_package
        except ImportError:
            pass
        r = robotarium.Robotarium(30, False)
        x = at_pose(None, None)
        r.call_at_scripts_end()
        name = input()
        """,
    )
    found = static_findings(script)
    main_file = [f for f in found if f.file == str(script)]
    errors = _codes(main_file)
    assert errors["import-not-on-testbed"] == [2]
    assert errors["v1-name"] == [4, 15, 16]
    assert errors["rps-module-not-on-testbed"] == [6]
    assert errors["needs-bundle"] == [8]
    assert errors["v1-positional"] == [14]
    assert errors["robot-count"] == [14]
    assert errors["missing-debug"] == [14]
    assert errors["reads-stdin"] == [17]
    warnings = _codes(main_file, "warning")
    assert warnings["import-not-on-testbed"] == [11]  # guarded; torchvision is on the testbed
    # The companion module travels with the script and is checked too.
    comp = [f for f in found if f.file.endswith("companion.py")]
    assert [(f.code, f.line) for f in comp] == [("import-not-on-testbed", 1)]
    assert _codes(main_file, "info")["companion-module"] == [7]


def test_host_tools_are_named_as_such(tmp_path: Path) -> None:
    # A bundle ships resilient.method only: importing the host's tools is an error of its own.
    script = _write(
        tmp_path,
        """\
        from resilient.method.team import Team
        from resilient.sweep import driver
        import resilient.report.figures
        from resilient import method, simulation
        from resilient import __version__
        """,
    )
    main_file = [f for f in static_findings(script) if f.file == str(script)]
    errors = _codes(main_file)
    assert errors["host-module"] == [2, 3, 4]
    assert [f.message.split(" ")[0] for f in main_file if f.code == "host-module"] == [
        "resilient.sweep", "resilient.report.figures", "resilient.simulation"
    ]
    assert errors["needs-bundle"] == [1, 2, 3, 4, 5]  # and none of it is on the testbed unbundled


def test_official_example_imports_are_on_the_testbed(tmp_path: Path) -> None:
    # Official V2 examples import the package's EKF and the certificate module's private QP helper.
    script = _write(
        tmp_path,
        """\
        from rps.examples.state_estimation.extended_kalman_filter.uni_ekf import UnicycleEKF
        from rps.utilities.barrier_certificates import _solve_qp
        import rps.examples.consensus
        """,
    )
    codes = _codes([f for f in static_findings(script) if f.file == str(script)])
    assert codes["rps-module-not-on-testbed"] == [3]  # only the example package's EKF path is on the testbed


@pytest.mark.parametrize(
    "count, ok",
    [("0", False), ("1", True), ("20", True), ("21", False), ("N_TOTAL", False), ("len([1, 2, 3])", True)],
)
def test_robot_count_is_checked_when_static(tmp_path: Path, count: str, ok: bool) -> None:
    script = _write(
        tmp_path, HEADER + f"N_TOTAL = 10 + 15\nr = robotarium.Robotarium(number_of_robots={count})\nr.debug()\n"
    )
    assert ("robot-count" not in _codes(static_findings(script))) == ok


def test_robot_count_from_literal_initial_conditions(tmp_path: Path) -> None:
    cols = ", ".join(["0.0"] * 21)
    script = _write(
        tmp_path,
        HEADER
        + f"IC = np.array([[{cols}], [{cols}], [{cols}]])\nr = robotarium.Robotarium(initial_conditions=IC)\nr.debug()\n",  # noqa: E501 - a line of a generated script
    )
    assert _codes(static_findings(script))["robot-count"] == [4]


def test_logging_debug_is_not_robotarium_debug(tmp_path: Path) -> None:
    script = _write(
        tmp_path, HEADER + "import logging\nr = robotarium.Robotarium(number_of_robots=2)\nlogging.debug('done')\n"
    )
    assert _codes(static_findings(script))["missing-debug"] == [4]


def test_syntax_error_is_located(tmp_path: Path) -> None:
    script = _write(tmp_path, "x = 1\nif x\n    pass\n")
    (finding,) = static_findings(script)
    assert finding.code == "syntax-error" and finding.line == 2


def test_good_script_is_ready_after_a_dry_run(tmp_path: Path) -> None:
    report = check_script(_write(tmp_path, GOOD), timeout_s=120)
    assert report.ready, report.format_text()
    assert report.dry_run["verdict"] == "ok" and report.dry_run["steps"] == 60


def _loop(body: str, n: int = 2, steps: int = 40, ic: str = "[[-0.5, 0.5], [0.0, 0.0], [0.0, 3.1416]]") -> str:
    lines = [
        "import time",
        f"r = robotarium.Robotarium(number_of_robots={n}, show_figure=False, sim_in_real_time=False, skip_initialization=True, initial_conditions=np.array({ic}))",  # noqa: E501 - a line of a generated script
        f"for k in range({steps}):",
        "    x = r.get_poses()",
        *("    " + line for line in body.splitlines()),
        "    r.step()",
        "r.debug()",
    ]
    return HEADER + "\n".join(lines) + "\n"


DYNAMIC_CASES = {
    # two robots facing each other at 1 m, driven head-on without a certificate
    "collision": (
        _loop("r.set_velocities(np.arange(2), np.array([[0.2, 0.2], [0.0, 0.0]]))", steps=150),
        "error",
        "r.step()",
    ),
    # one robot driven out of the arena
    "boundary": (
        _loop("r.set_velocities(np.arange(1), np.array([[0.2], [0.0]]))", n=1, steps=200, ic="[[1.3], [0.0], [0.0]]"),
        "error",
        "r.step()",
    ),
    # wheel speeds over the limit
    "actuator-limit": (
        _loop("r.set_velocities(np.arange(2), np.array([[0.5, 0.0], [0.0, 0.0]]))", steps=5),
        "warning",
        "r.step()",
    ),
    # a loop that never ends: stopped at the (shortened) simulated-time limit
    "duration": (_loop("r.set_velocities(np.arange(2), np.zeros((2, 2)))", steps=10**9), "error", "r.step()"),
    # the script raises
    "script-error": (_loop("if k == 3:\n    raise RuntimeError('boom')"), "error", "raise RuntimeError"),
    # one slow step, past half the 0.5 s stop limit
    "step-compute": (_loop("if k == 2:\n    time.sleep(0.3)", steps=5), "warning", "r.step()"),
}


@pytest.mark.parametrize("code", sorted(DYNAMIC_CASES))
def test_dynamic_findings(tmp_path: Path, code: str) -> None:
    text, severity, where = DYNAMIC_CASES[code]
    line = next(i for i, text_line in enumerate(text.splitlines(), 1) if where in text_line)  # the finding's line
    report = check_script(_write(tmp_path, text), timeout_s=120, max_duration_s=3.0)
    hits = [f for f in report.findings if f.code == code]
    assert hits, report.format_text()
    assert hits[0].severity == severity and hits[0].line == line, hits[0].format()
    assert report.ready == (severity != "error")


def test_wall_clock_timeout_is_no_termination(tmp_path: Path) -> None:
    script = _write(
        tmp_path,
        HEADER
        + "import time\nr = robotarium.Robotarium(number_of_robots=1)\nx = r.get_poses()\nr.step()\ntime.sleep(60)\nr.debug()\n",  # noqa: E501 - a line of a generated script
    )
    report = check_script(script, timeout_s=4.0)
    assert "no-termination" in _codes(report.findings)


def test_cli_exit_codes_and_json(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    bad = _write(tmp_path, HEADER + "r = robotarium.Robotarium(number_of_robots=2)\n", "bad.py")
    assert main(["check", str(bad), "--static-only"]) == 1
    text = capsys.readouterr().out
    assert f"{bad}:3: error [missing-debug]" in text and "NOT ready" in text
    good = _write(tmp_path, HEADER + "r = robotarium.Robotarium(number_of_robots=2)\nr.debug()\n", "good.py")
    assert main(["check", str(good), "--static-only", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["ready"] is True and data["dry_run"] is None


def test_modules_declared_to_travel_are_accepted(tmp_path: Path) -> None:
    script = _write(tmp_path, HEADER + "import mylib\nr = robotarium.Robotarium(number_of_robots=2)\nr.debug()\n")
    assert "import-not-on-testbed" in _codes(static_findings(script))
    assert "import-not-on-testbed" not in _codes(static_findings(script, travelling=["mylib"]))
