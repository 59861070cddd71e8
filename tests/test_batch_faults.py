"""Batch under faults: killed outright, it keeps every design it finished, and a rerun redoes
none of them."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
from collections.abc import Iterator
from pathlib import Path

import pytest

from termesc import batch
from termesc.batch import BatchOptions, Job, JobResult, read_manifest, run_batch, run_job

needs_posix = pytest.mark.skipif(os.name != "posix", reason="SIGKILL")


def _tree(root: Path, count: int = 8) -> Path:
    root.mkdir()
    for n in range(count):
        (root / f"line{n + 3:02d}.hmap").write_text(" ".join(["1"] * (n + 3)) + "\n")
    return root


class _Recording:
    """Runs batch jobs in this process and remembers which it was given."""

    def __init__(self) -> None:
        self.given: list[str] = []

    def run(self, jobs: list[Job]) -> Iterator[JobResult]:
        for job in jobs:
            self.given.append(job.rel_path)
            yield run_job(job)

    def stop(self) -> None:
        pass

    def close(self) -> None:
        pass


# -- 8. SIGKILL loses nothing that finished -----------------------------------------------------
KILLED_RUN = textwrap.dedent("""
    import os, signal, sys
    from pathlib import Path
    from termesc import batch
    from termesc.batch import BatchOptions, run_batch, run_job

    class KillAfter:
        def run(self, jobs):
            for k, job in enumerate(jobs):
                if k == int(sys.argv[3]):
                    os.kill(os.getpid(), signal.SIGKILL)
                yield run_job(job)
        def stop(self): pass
        def close(self): pass

    batch.make_executor = lambda *a, **k: KillAfter()
    run_batch(Path(sys.argv[1]), Path(sys.argv[2]), BatchOptions(time_limit_s=10))
""")


@needs_posix
def test_a_killed_batch_keeps_what_finished_and_a_rerun_redoes_none_of_it(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    src, out = _tree(tmp_path / "in"), tmp_path / "out"
    proc = subprocess.run([sys.executable, "-c", KILLED_RUN, str(src), str(out), "5"],
                          capture_output=True, timeout=120)
    assert proc.returncode == -signal.SIGKILL
    finished = read_manifest(out)
    assert len(finished) == 5 and {e.status for e in finished.values()} == {"found"}
    # the folder is marked as batch output from the start, so `check` passes over it
    assert json.loads((out / "manifest.json").read_text())["format"] == "termesc.batch-manifest"
    rerun = _Recording()
    monkeypatch.setattr(batch, "make_executor", lambda *a, **k: rerun)
    result = run_batch(src, out, BatchOptions(time_limit_s=10))
    assert sorted(rerun.given) == sorted(set(p.name for p in src.iterdir()) - set(finished))
    assert len(result.up_to_date) == 5 and result.exit_code == 0
    assert not (out / batch.JOURNAL_NAME).exists()
    assert len(json.loads((out / "manifest.json").read_text())["inputs"]) == 8


def test_a_line_cut_short_by_a_kill_is_ignored(tmp_path: Path,
                                               monkeypatch: pytest.MonkeyPatch) -> None:
    src, out = _tree(tmp_path / "in", 3), tmp_path / "out"
    monkeypatch.setattr(batch, "make_executor", lambda *a, **k: _Recording())
    run_batch(src, out, BatchOptions(time_limit_s=10))
    manifest = json.loads((out / "manifest.json").read_text())
    first = manifest["inputs"][0]
    (out / "manifest.json").unlink()
    (out / batch.JOURNAL_NAME).write_text(json.dumps(first) + "\n" + json.dumps(first)[:40])
    assert list(read_manifest(out)) == [first["path"]]


# -- 22. faults at scale: a worker killed mid-run, a design past its worker's memory ------------
def faulty_job(job: Job) -> JobResult:
    """``run_job``, except that ``hog.hmap`` eats memory until its worker is ended, and
    ``victim.hmap`` kills its worker the first time it runs (a machine lost mid-run)."""
    import time

    if job.rel_path == "hog.hmap":
        hoard = []
        for _ in range(200):  # up to 4 GB, far past the limit, in steps the nanny sees
            hoard.append(b"x" * 20_000_000)
            time.sleep(0.02)
    marker = Path(job.data.decode().split("#", 1)[-1].strip() or "/nonexistent")
    if job.rel_path == "victim.hmap" and not marker.exists():
        marker.write_text("killed once")
        os.kill(os.getpid(), signal.SIGKILL)
    return run_job(job)


@pytest.mark.slow
@pytest.mark.timeout(600)
def test_a_dask_run_survives_a_killed_worker_and_a_design_past_its_memory(
        tmp_path: Path) -> None:
    pytest.importorskip("distributed")
    import cloudpickle

    cloudpickle.register_pickle_by_value(sys.modules[__name__])
    src = _tree(tmp_path / "in", 6)
    (src / "hog.hmap").write_text("1 1 1\n")
    marker = tmp_path / "victim-was-killed"
    (src / "victim.hmap").write_text(f"1 1 1 1\n# {marker}\n")
    out = tmp_path / "out"
    first = run_batch(src, out, BatchOptions(time_limit_s=30), jobs=3, executor="dask",
                      job_function=faulty_job, worker_memory="400MB")
    assert marker.exists()  # the victim's worker was killed once, and the victim redone
    manifest = json.loads((out / "manifest.json").read_text())
    entries = {e["path"]: e for e in manifest["inputs"]}
    assert len(manifest["inputs"]) == len(entries) == 8  # each design recorded exactly once
    assert entries["hog.hmap"]["status"] == "error"
    assert "died each time it was tried (past its memory limit" in entries["hog.hmap"]["reason"]
    assert {p: e["status"] for p, e in entries.items() if p != "hog.hmap"} == \
        dict.fromkeys(sorted(set(entries) - {"hog.hmap"}), "found")
    assert first.exit_code == 70
    # a rerun completes only what is missing: the design that failed, nothing else
    again = run_batch(src, out, BatchOptions(time_limit_s=30), jobs=2, executor="dask",
                      job_function=faulty_job, worker_memory="400MB")
    assert again.compiled == ["hog.hmap"] and len(again.up_to_date) == 7
