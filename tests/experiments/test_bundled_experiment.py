"""A bundled experiment runs where only the testbed's packages exist, and gives the unbundled script's log."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest
from _experiment_helpers import EXPERIMENTS_DIR

from resilient.bundle import BundleError, bundle_script
from resilient.check.preflight import check_script
from resilient.report import log_reader

RESILIENT_DIR = Path(__file__).resolve().parents[2] / "resilient"
EXPERIMENTS = sorted(p.stem for p in EXPERIMENTS_DIR.glob("[!_]*.py"))

HIDDEN = ("cvxpy", "filterpy", "resilient", "osqp", "clarabel", "scs", "ecos")


def _blocker(folder: Path) -> Path:
    """A sitecustomize that makes the packages the testbed lacks unimportable (they are installed here)."""
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "sitecustomize.py").write_text(
        textwrap.dedent(
            f"""
            import sys

            class _TestbedBlocker:
                def find_spec(self, name, path=None, target=None):
                    if name.split(".")[0] in {HIDDEN!r}:
                        raise ModuleNotFoundError(f"No module named {{name!r}} (not on the testbed)", name=name)
                    return None

            sys.meta_path.insert(0, _TestbedBlocker())
            """
        )
    )
    return folder


def _run(script: Path, cwd: Path, extra_path: str | None, python: str = sys.executable) -> subprocess.CompletedProcess:
    """Dry-run ``script`` headless for 4 s with ``python``, ``extra_path`` as the only PYTHONPATH; assert it passed."""
    env = dict(
        os.environ, RPS_HEADLESS="1", RPS_SHOW_FIGURE="0", RPS_REALTIME="0", MPLBACKEND="Agg", RESILIENT_DURATION_S="4"
    )
    for key in ("RPS_REPORT", "PYTHONPATH"):
        env.pop(key, None)
    if extra_path:
        env["PYTHONPATH"] = extra_path
    cwd.mkdir(parents=True, exist_ok=True)
    proc = subprocess.run([python, str(script)], cwd=cwd, env=env, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert "Your script will run on the Robotarium" in proc.stdout
    return proc


def _assert_matches_the_plain_script(
    name: str, run_dir: Path, tmp_path: Path, *, atol: float
) -> tuple[log_reader.Log, log_reader.Log]:
    """Dry-run ``experiments/<name>.py`` itself and compare its log with the one in ``run_dir``."""
    _run(EXPERIMENTS_DIR / f"{name}.py", tmp_path / "plain", None)
    a = log_reader.load_log(run_dir / f"{name}_log.npz")
    b = log_reader.load_log(tmp_path / "plain" / f"{name}_log.npz")
    _assert_same_log(a, b, atol=atol)
    return a, b


def _assert_same_log(a: log_reader.Log, b: log_reader.Log, *, atol: float) -> None:
    """Same arrays in both logs: floats within ``atol`` (0: bit for bit), everything else equal; meta aside."""
    assert set(a.arrays) == set(b.arrays)
    for key in a.arrays:
        if key == "meta":
            continue  # holds the creation time
        if atol and np.asarray(a[key]).dtype.kind == "f":
            np.testing.assert_allclose(a[key], b[key], rtol=0, atol=atol, err_msg=key)
        else:
            np.testing.assert_array_equal(a[key], b[key], err_msg=key)


@pytest.mark.parametrize("name", EXPERIMENTS)
def test_the_bundle_embeds_exactly_the_method_folder(tmp_path: Path, name: str) -> None:
    # The bundle's boundary is the folder's: every module under resilient/method/, and nothing else of
    # resilient but the top package, whatever part of the method the script imports.
    result = bundle_script(EXPERIMENTS_DIR / f"{name}.py", tmp_path / "upload")
    ours = {m.name for m in result.modules if m.name.split(".")[0] == "resilient"}
    folder = {
        ".".join(("resilient", *p.relative_to(RESILIENT_DIR).with_suffix("").parts)).removesuffix(".__init__")
        for p in (RESILIENT_DIR / "method").rglob("*.py")
    }
    assert ours == {"resilient"} | folder
    assert len(folder) > 25 and "resilient.method.team" in folder


def test_a_script_importing_a_host_tool_cannot_be_bundled(tmp_path: Path) -> None:
    script = tmp_path / "uses_report.py"
    script.write_text("import numpy as np\nfrom resilient.report.figures import plot_phi\n")
    with pytest.raises(BundleError, match=r"resilient\.report\.figures .*host tool"):
        bundle_script(script, tmp_path / "upload")


@pytest.mark.parametrize("name", ["hybrid"])
def test_bundle_runs_without_cvxpy_filterpy_resilient_and_matches_the_script(tmp_path: Path, name: str) -> None:
    result = bundle_script(EXPERIMENTS_DIR / f"{name}.py", tmp_path / "upload")
    embedded = {m.name for m in result.modules}
    assert {"_common", "filterpy.kalman.kalman_filter"} <= embedded
    assert not any(m.startswith(("cvxpy", "rps")) for m in embedded)

    _run(result.path, tmp_path / "bundled", str(_blocker(tmp_path / "blocker")))
    a, b = _assert_matches_the_plain_script(name, tmp_path / "bundled", tmp_path, atol=0.0)
    assert {k: v for k, v in a.meta.items() if k != "created_utc"} == {
        k: v for k, v in b.meta.items() if k != "created_utc"
    }

    # And the pre-flight check finds nothing blocking in the bundle.
    report = check_script(result.path, dynamic=False)
    assert report.ready, report.format_text()


# ---------------------------------------------------------------------------- a venv at the testbed's versions
TESTBED_PINS = (
    "numpy==2.2.6",
    "scipy==1.15.3",
    "matplotlib==3.10.8",
    "cvxopt==1.3.2",
)  # from shared/testbed/libraries.txt


def _testbed_python() -> Path:
    """A virtual environment holding only numpy, scipy, matplotlib and cvxopt at the testbed's versions, plus our rps.

    Built once per machine under the user's cache folder (pip needs the package
    index); skipped, with the reason, where it cannot be built. rps is copied
    in as the testbed has it (its own package, nothing of resilient).
    """
    import shutil
    import venv

    root = Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache")) / "resilient-robotarium"
    env_dir = root / (
        "testbed-venv-py{}{}-".format(*sys.version_info[:2]) + "-".join(p.replace("==", "") for p in TESTBED_PINS)
    )
    python = env_dir / "bin" / "python"
    marker = env_dir / ".complete"
    if not marker.exists():
        shutil.rmtree(env_dir, ignore_errors=True)
        venv.EnvBuilder(with_pip=True, clear=True).create(env_dir)
        pip = subprocess.run(
            [str(python), "-m", "pip", "install", "-q", "--disable-pip-version-check", *TESTBED_PINS],
            capture_output=True,
            text=True,
            timeout=900,
        )
        if pip.returncode != 0:
            pytest.skip(f"cannot build a venv at the testbed's versions here: {pip.stderr.strip()[-300:]}")
        marker.write_text("\n".join(TESTBED_PINS) + "\n")
    site = subprocess.run(
        [str(python), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
        capture_output=True,
        text=True,
        check=True,
    ).stdout.strip()
    rps_src = Path(__file__).resolve().parents[2] / "rps_shim"
    shutil.rmtree(Path(site) / "rps", ignore_errors=True)
    shutil.copytree(rps_src, Path(site) / "rps", ignore=shutil.ignore_patterns("__pycache__"))
    return python


def test_bundle_runs_in_a_venv_at_the_testbed_versions(tmp_path: Path) -> None:
    python = _testbed_python()
    probe = subprocess.run(
        [
            str(python),
            "-c",
            "import numpy, scipy, matplotlib, cvxopt, importlib.util as u; "
            "print(numpy.__version__, scipy.__version__, matplotlib.__version__, cvxopt.__version__, "
            "[m for m in ('cvxpy', 'filterpy', 'resilient') if u.find_spec(m)])",
        ],
        capture_output=True,
        text=True,
        check=True,
        cwd=tmp_path,
        env={k: v for k, v in os.environ.items() if k != "PYTHONPATH"},
    )
    assert probe.stdout.split()[: len(TESTBED_PINS)] == [p.split("==")[1] for p in TESTBED_PINS]
    assert probe.stdout.strip().endswith("[]")  # no cvxpy, filterpy or resilient there

    name = "deception"
    bundled = bundle_script(EXPERIMENTS_DIR / f"{name}.py", tmp_path / "upload").path
    _run(bundled, tmp_path / "testbed", None, python=str(python))
    # Another numpy/scipy build: the same numbers up to rounding in the last bits.
    _assert_matches_the_plain_script(name, tmp_path / "testbed", tmp_path, atol=1e-9)
