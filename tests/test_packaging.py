"""Packaging: the project's metadata in the forms current tools accept without warnings."""

from __future__ import annotations

import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


def _pyproject() -> dict[str, object]:
    with open(ROOT / "pyproject.toml", "rb") as handle:
        return tomllib.load(handle)


def test_the_license_is_an_spdx_expression() -> None:
    project = _pyproject()["project"]
    assert isinstance(project, dict)
    assert project["license"] == "MIT"  # the table form { text = ... } is deprecated
    build = _pyproject()["build-system"]
    assert isinstance(build, dict)
    # the string form needs setuptools 77 (PEP 639)
    assert "setuptools>=77" in build["requires"]


@pytest.mark.slow
def test_building_the_wheel_gives_no_license_warning(tmp_path: Path) -> None:
    done = subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w",
                           str(tmp_path), str(ROOT)], capture_output=True, text=True,
                          timeout=600)
    assert done.returncode == 0, done.stderr
    assert "license" not in done.stderr.lower()
