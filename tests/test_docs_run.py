"""The documentation runs as written: every shell or Python block marked ``<!-- runnable -->``
in README.md and docs/*.md is run, the blocks of one page in order in one fresh folder."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
MARK = re.compile(r"^<!-- runnable -->\n```(sh|python)\n(.*?)^```$", re.MULTILINE | re.DOTALL)


def runnable_blocks(page: Path) -> list[tuple[str, str]]:
    """``(language, code)`` of each block marked runnable on ``page``, in page order."""
    return [(m.group(1), m.group(2)) for m in MARK.finditer(page.read_text(encoding="utf-8"))]


def test_the_pages_have_runnable_blocks() -> None:
    counted = {p.name: len(runnable_blocks(p)) for p in PAGES if runnable_blocks(p)}
    # the README's walk through the commands, its library example, the formats page's step
    # example and the verifier's library snippet with the file it needs
    assert {"README.md", "formats.md", "verify.md"} <= set(counted)
    assert sum(counted.values()) >= 5


@pytest.mark.parametrize("page", [p for p in PAGES if runnable_blocks(p)], ids=lambda p: p.name)
def test_a_page_runs_as_written(page: Path, tmp_path: Path) -> None:
    (tmp_path / "samples").symlink_to(ROOT / "samples")
    env = {**os.environ, "PATH": f"{Path(sys.executable).parent}{os.pathsep}{os.environ['PATH']}"}
    for language, code in runnable_blocks(page):
        command = ["bash", "-euo", "pipefail", "-c", code] if language == "sh" \
            else [sys.executable, "-c", code]
        done = subprocess.run(command, cwd=tmp_path, env=env, capture_output=True, text=True,
                              timeout=300)
        assert done.returncode == 0, f"{page.name}: {code}\n{done.stdout}\n{done.stderr}"
