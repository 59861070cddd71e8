"""Review of check, batch and render on inputs their own tests do not use.

Symbolic links (to files, to folders, dangling), unreadable designs inside a batch, thin and
tiny grids in pictures, and the exit codes the error registry documents.
"""

from __future__ import annotations

import json
import os
import shutil
from collections.abc import Iterator
from pathlib import Path

import pytest

from termesc import batch
from termesc.batch import BatchOptions, Job, JobResult, run_batch, run_job

DATA = Path(__file__).parent / "data" / "check"
needs_symlinks = pytest.mark.skipif(not hasattr(os, "symlink") or os.name == "nt",
                                    reason="symbolic links")


class _Inline:
    """Runs batch jobs in this process, one after another."""

    def run(self, jobs: list[Job]) -> Iterator[JobResult]:
        for job in jobs:
            yield run_job(job)

    def stop(self) -> None:
        pass

    def close(self) -> None:
        pass


@pytest.fixture
def inline(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(batch, "make_executor", lambda *a, **k: _Inline())


def _good_tree(tmp_path: Path) -> Path:
    root = tmp_path / "in"
    root.mkdir()
    shutil.copy(DATA / "good" / "line.hmap", root / "line.hmap")
    return root


# -- batch: an unreadable design is an outcome, not the end of the run -----------------------------
@needs_symlinks
def test_batch_reports_a_broken_link_and_compiles_the_others(inline: None,
                                                             tmp_path: Path) -> None:
    root = _good_tree(tmp_path)
    (root / "gone.hmap").symlink_to(tmp_path / "missing.hmap")
    out = tmp_path / "out"
    result = run_batch(root, out, BatchOptions(time_limit_s=5))
    assert result.entries["line.hmap"].status == "found"
    gone = result.entries["gone.hmap"]
    assert gone.status == "error" and gone.code == "E002" and gone.exit_code == 3
    assert gone.reason.startswith("gone.hmap: error[E002]: ")
    assert "broken symbolic link" in gone.reason
    assert result.exit_code == 3
    assert (out / "line.hmap.structpath.json").is_file()
    doc = json.loads((out / "manifest.json").read_text())
    assert [e["path"] for e in doc["inputs"]] == ["gone.hmap", "line.hmap"]


@needs_symlinks
def test_batch_retries_an_unreadable_design_once_it_can_be_read(inline: None,
                                                                 tmp_path: Path) -> None:
    root = _good_tree(tmp_path)
    target = tmp_path / "later.hmap"
    (root / "later.hmap").symlink_to(target)
    out = tmp_path / "out"
    first = run_batch(root, out, BatchOptions(time_limit_s=5))
    assert first.entries["later.hmap"].status == "error"
    target.write_text("1 1\n")
    second = run_batch(root, out, BatchOptions(time_limit_s=5))
    assert second.compiled == ["later.hmap"]  # the good design stays up to date
    assert second.entries["later.hmap"].status == "found"
