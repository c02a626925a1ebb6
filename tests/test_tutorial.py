"""docs/tutorial.md, run as a reader would: its code blocks in order, in an empty folder.

Blocks are read from the page itself, so the test fails when the page does:

* a ``python`` block starting with ``# file: NAME`` is written to ``NAME``;
* a ``python`` block starting with ``# edit: NAME`` replaces lines of
  ``NAME``: each of its lines replaces the line that starts the same way
  (``ATTACKS =``, or ``from MODULE import``), which must exist, except an
  import of a module the file does not import yet, which goes after the
  file's last import;
* each line of a ``bash`` block is a command: ``resilient ...`` runs (exit
  status 0, or the one its comment states as ``(exit status N)``), ``pip
  install ...`` (the set-up) is skipped; anything else fails the test.

Then the outcomes the page describes are checked from the files it made.
"""

from __future__ import annotations

import json
import os
import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest

PAGE = Path(__file__).resolve().parents[1] / "docs" / "tutorial.md"
BLOCK = re.compile(r"^```(\w+)\n(.*?)^```", re.S | re.M)


def blocks(text: str) -> list[tuple[str, str]]:
    """The page's fenced code blocks ``(language, body)``, in order."""
    return [(m.group(1), m.group(2)) for m in BLOCK.finditer(text)]


def _edit(path: Path, body: str) -> None:
    lines = path.read_text().splitlines()
    for new in body.splitlines()[1:]:
        if not new.strip() or new.lstrip().startswith("#"):
            continue
        head = new.split(" import ")[0] + " import " if new.startswith("from ") else new.split("=")[0] + "="
        hits = [i for i, old in enumerate(lines) if old.startswith(head)]
        if not hits and new.startswith(("from ", "import ")):
            last = max(i for i, old in enumerate(lines) if old.startswith(("from ", "import ")))
            lines.insert(last + 1, new)
            continue
        assert len(hits) == 1, f"{path.name}: expected one line starting {head!r}, found {len(hits)}"
        lines[hits[0]] = new
    path.write_text("\n".join(lines) + "\n")


def _command(line: str, cwd: Path) -> None:
    expected = re.search(r"\(exit status (\d+)\)", line)
    argv = shlex.split(line.split("#")[0])
    # As a reader's: the start-up cache on (the default; the suite keeps it off), in a folder of the page's own.
    env = dict(os.environ, RPS_STARTUP_CACHE="1", RPS_CACHE_DIR=str(cwd / ".rps-cache"))
    res = subprocess.run([sys.executable, "-m", "resilient.cli.main", *argv[1:]], cwd=cwd, capture_output=True,
                         text=True, timeout=600, env=env)
    want = int(expected.group(1)) if expected else 0
    assert res.returncode == want, f"{line!r}: exit {res.returncode}\n{res.stdout[-2000:]}\n{res.stderr[-2000:]}"


def run_page(text: str, cwd: Path) -> None:
    for lang, body in blocks(text):
        first = body.splitlines()[0] if body.strip() else ""
        if lang == "python":
            kind, _, name = first.partition(":")
            target = cwd / name.strip()
            if kind == "# file":
                target.write_text(body)
            elif kind == "# edit":
                _edit(target, body)
            else:
                pytest.fail(f"a python block without '# file:' or '# edit:': {first!r}")
        elif lang == "bash":
            for line in filter(str.strip, body.splitlines()):
                if line.startswith("pip install"):
                    continue
                assert line.startswith("resilient "), f"a command the test cannot run: {line!r}"
                _command(line, cwd)
        else:
            pytest.fail(f"a {lang} block: the test runs python and bash blocks only")


def test_the_tutorial_runs_as_written(tmp_path: Path) -> None:
    run_page(PAGE.read_text(), tmp_path)
    mine = json.loads((tmp_path / "runs" / "mine" / "summary.json").read_text())
    assert mine["verdict"] == "ok" and mine["consensus"] is True
    assert [e["detected_type"] for e in mine["detections"]["2"]] == ["deception"]
    dos = json.loads((tmp_path / "runs" / "dos" / "summary.json").read_text())
    assert dos["attacked"] == [1, 4] and all(e["correct"] for r in ("1", "4") for e in dos["detections"][r])
    freeze = json.loads((tmp_path / "runs" / "freeze" / "summary.json").read_text())
    assert freeze["attacked"] == [0, 4] and freeze["verdict"] == "ok"
    cells = (tmp_path / "runs" / "freeze-sweep" / "summary.csv").read_text().splitlines()
    assert len(cells) == 3 and all("user-freeze" in line for line in cells[1:])
    bundle = (tmp_path / "upload" / "my_experiment.py").read_text()
    assert "resilient.method.team" in bundle and "class Freeze(LinkAttack)" in bundle
    assert bundle.rstrip().endswith("robots.debug()")
    assert sorted(p.name for p in (tmp_path / "runs" / "mine" / "report").glob("*.png"))


def test_the_runner_of_the_page_fails_where_the_page_would(tmp_path: Path) -> None:
    # Negative controls: a block the test cannot run, an edit of a line that is not there, a failing command.
    with pytest.raises(AssertionError, match="cannot run"):
        run_page("```bash\nmake all\n```\n", tmp_path)
    (tmp_path / "a.py").write_text("X = 1\n")
    with pytest.raises(AssertionError, match="expected one line"):
        run_page("```python\n# edit: a.py\nY = 2\n```\n", tmp_path)
    with pytest.raises(AssertionError, match="exit 2"):
        run_page("```bash\nresilient run --no-such-option\n```\n", tmp_path)


def test_the_readmes_script_runs(tmp_path: Path) -> None:
    readme = (PAGE.parents[1] / "README.md").read_text()
    (body,) = [b for lang, b in blocks(readme) if lang == "python"]
    (tmp_path / "readme_example.py").write_text(body)
    _command("resilient run readme_example.py --out runs/readme --no-figures", tmp_path)
    s = json.loads((tmp_path / "runs" / "readme" / "summary.json").read_text())
    assert s["verdict"] == "ok" and s["n_robots"] == 6 and s["debug_called"]
