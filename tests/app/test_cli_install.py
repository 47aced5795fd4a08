"""The install: the ``mission-energy`` console script and the PEP 639 license metadata (issue 14
item 6; setuptools warns that a TOML-table ``project.license`` stops working on 2027-02-18)."""

from __future__ import annotations

import importlib.metadata
import re
import subprocess
import sys
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def test_pyproject_license_is_an_spdx_expression_with_its_file() -> None:
    project = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))
    assert project["project"]["license"] == "MIT"  # a string, not {text = ...}
    for pattern in project["project"]["license-files"]:
        assert list(ROOT.glob(pattern)), pattern
    assert "MIT License" in (ROOT / "LICENSE").read_text(encoding="utf-8")
    floors = [r for r in project["build-system"]["requires"] if r.startswith("setuptools")]
    version = re.search(r">=\s*(\d+)", floors[0])
    assert version and int(version.group(1)) >= 77  # license expressions need setuptools 77


def test_the_install_puts_the_command_beside_the_interpreter() -> None:
    assert Path(sys.executable).with_name("mission-energy").is_file()
    scripts = importlib.metadata.entry_points(group="console_scripts")
    assert scripts["mission-energy"].value == "app.console:main"
    assert importlib.metadata.metadata("mission-energy")["License-Expression"] == "MIT"


def test_the_console_script_imports_nothing_a_spawned_worker_would_redo() -> None:
    """Each worker ``serve`` spawns re-runs the console script as its ``__mp_main__``, and so
    imports its entry module: that module must not pull in the CLI (httpx, the schemas)."""
    code = "import sys, app.console; print(sorted(m for m in sys.modules if m.startswith('app')))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True, cwd=ROOT)  # fmt: skip
    assert out.stdout.strip() == "['app', 'app.console']"
    probe = subprocess.run([str(Path(sys.executable).with_name("mission-energy")), "--help"],
                           capture_output=True, text=True)  # fmt: skip
    assert probe.returncode == 0 and "usage: mission-energy" in probe.stdout
