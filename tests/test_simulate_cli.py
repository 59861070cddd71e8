"""``termesc simulate``: exit codes, --json, --report, --animate."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest
from click.testing import CliRunner

from termesc.cli import main
from termesc.simulate.examples import line_document, path_document


def _write(tmp_path: Path, doc: dict[str, Any], name: str = "sp.json") -> str:
    path = tmp_path / name
    path.write_text(json.dumps(doc), encoding="utf-8")
    return str(path)


def _run(*args: str) -> Any:
    return CliRunner().invoke(main, ["simulate", *args])


def test_finished_clean_run_exits_0_with_a_summary(tmp_path: Path) -> None:
    result = _run(_write(tmp_path, line_document(6)), "--robots", "3", "--cache-distance", "5",
                  "--seed", "2")
    assert result.exit_code == 0, result.output
    assert "finished in" in result.stdout


def test_json_alone_on_stdout_and_report_file_equal(tmp_path: Path) -> None:
    report = tmp_path / "out" / "report.json"
    report.parent.mkdir()
    result = _run(_write(tmp_path, line_document(6)), "--robots", "2", "--json",
                  "--report", str(report))
    assert result.exit_code == 0
    data = json.loads(result.stdout)
    assert data["is_finished"] is True
    assert data["parameters"]["robots"] == 2
    assert report.read_text(encoding="utf-8") == result.stdout


def test_max_steps_exhausted_exits_4(tmp_path: Path) -> None:
    result = _run(_write(tmp_path, line_document(6)), "--max-steps", "20", "--json")
    assert result.exit_code == 4
    assert json.loads(result.stdout)["stop_reason"] == "step_limit"


def test_violation_exits_1(tmp_path: Path) -> None:
    # A tower of 3 between two height-1 sites: raising it leaves steps of 2 on both edges.
    doc = path_document("cliff", [[1, 3, 1]], [(0, 0), (1, 0), (2, 0)])
    result = _run(_write(tmp_path, doc), "--robots", "2", "--json")
    assert result.exit_code == 1
    data = json.loads(result.stdout)
    assert data["violations_total"] >= 1


@pytest.mark.parametrize(("content", "code"), [("{not json", "E401"), ('{"format": 1}', "E40")])
def test_bad_files_exit_3(tmp_path: Path, content: str, code: str) -> None:
    path = tmp_path / "bad.json"
    path.write_text(content, encoding="utf-8")
    result = _run(str(path))
    assert result.exit_code == 3
    assert f"error[{code}" in result.stderr
    assert "Traceback" not in result.output


def test_missing_file_exits_3(tmp_path: Path) -> None:
    result = _run(str(tmp_path / "nope.json"))
    assert result.exit_code == 3
    assert "error[E001]" in result.stderr


def test_bad_option_is_a_usage_error(tmp_path: Path) -> None:
    result = _run(_write(tmp_path, line_document(4)), "--robots", "0")
    assert result.exit_code == 2


def test_animate_writes_a_gif(tmp_path: Path) -> None:
    pytest.importorskip("termesc.render.animate")
    gif = tmp_path / "run.gif"
    result = _run(_write(tmp_path, line_document(5)), "--robots", "2", "--animate", str(gif),
                  "--frame-every", "3", "--json")
    assert result.exit_code == 0, result.output
    assert gif.read_bytes()[:6] in (b"GIF89a", b"GIF87a")
    json.loads(result.stdout)


def test_frame_every_needs_animate(tmp_path: Path) -> None:
    result = _run(_write(tmp_path, line_document(4)), "--frame-every", "2")
    assert result.exit_code == 2
    assert "--animate" in result.stderr


def test_document_that_does_not_fit_names_file_and_place(tmp_path: Path) -> None:
    doc = line_document(4)
    doc["edges"].append([[1, 0], [0, 0]])  # a cycle back into the entry
    path = _write(tmp_path, doc)
    result = _run(path)
    assert result.exit_code == 3
    assert result.stderr.startswith(path)
    assert "E40" in result.stderr


def test_same_bytes_in_fresh_processes_whatever_the_hash_seed(tmp_path: Path) -> None:
    import os
    import subprocess
    import sys

    from termesc.simulate.examples import band_document

    path = _write(tmp_path, band_document(4, 3))
    outputs = set()
    for hash_seed in ("1", "2"):
        env = {**os.environ, "PYTHONHASHSEED": hash_seed}
        done = subprocess.run([sys.executable, "-m", "termesc", "simulate", path, "-k", "9",
                               "--seed", "5", "--json"], capture_output=True, text=True,
                              env=env, timeout=60, check=False)
        assert done.returncode == 0, done.stderr
        outputs.add(done.stdout)
    assert len(outputs) == 1
