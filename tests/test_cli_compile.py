"""``termesc compile``: outputs, exit codes, options, determinism."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from click.testing import CliRunner

from termesc.cli import main
from termesc.search.rules import path_violation
from termesc.structure import Structure


def _write(tmp_path: Path, name: str, text: str) -> str:
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return str(path)


def _run(*args: str) -> tuple[int, str, str]:
    runner = CliRunner()
    result = runner.invoke(main, ["compile", *args])
    return result.exit_code, result.stdout, result.stderr


FLAT = "1 1 1 1\n1 1 1 1\n1 1 1 1\n"
PYRAMID = "1 1 1 1 1\n1 2 2 2 1\n1 2 3 2 1\n1 2 2 2 1\n1 1 1 1 1\n"


def test_found_goes_to_stdout_as_structpath_json(tmp_path: Path) -> None:
    src = _write(tmp_path, "flat.hmap", FLAT)
    code, out, err = _run(src, "--mode", "path")
    assert code == 0, err
    doc = json.loads(out)
    assert doc["format"] == "termesc.structpath" and doc["kind"] == "path"
    structure = Structure.from_rows([[1] * 4] * 3)
    assert path_violation(structure, [tuple(p) for p in doc["path"]]) is None
    assert "found by constructive" in err


def test_output_file_and_json_summary(tmp_path: Path) -> None:
    src = _write(tmp_path, "pyr.hmap", PYRAMID)
    out_file = tmp_path / "pyr.json"
    code, out, err = _run(src, "--mode", "path", "-o", str(out_file), "--json")
    assert code == 0, err
    summary = json.loads(out)
    assert summary["status"] == "found" and summary["output"] == str(out_file)
    doc = json.loads(out_file.read_text())
    assert len(doc["path"]) == 25


def test_infeasible_exits_1_with_the_reason(tmp_path: Path) -> None:
    src = _write(tmp_path, "cliff.hmap", "1 3 1\n")
    out_file = tmp_path / "never.json"
    code, _, err = _run(src, "--mode", "path", "-o", str(out_file))
    assert code == 1
    assert "error[E501]" in err and "disconnected" in err
    assert not out_file.exists()


def test_gave_up_exits_4(tmp_path: Path) -> None:
    rows = "\n".join(" ".join(str(1 + min(x, y, 29 - x, 29 - y) // 2) for x in range(30))
                     for y in range(30))
    src = _write(tmp_path, "big.hmap", rows + "\n")
    code, _, err = _run(src, "--mode", "path", "--solver", "constructive")
    assert code == 4
    assert "error[E502]" in err and "serpentine" in err


def test_entry_and_exit_options(tmp_path: Path) -> None:
    src = _write(tmp_path, "flat.hmap", FLAT)
    code, out, err = _run(src, "--mode", "path", "--solver", "dfs", "--entry", "3,2",
                          "--exit", "0,0")
    assert code == 0, err
    doc = json.loads(out)
    assert doc["entry"] == [3, 2] and doc["exits"] == [[0, 0]]


@pytest.mark.parametrize("args", [["--entry", "1"], ["--entry", "a,b"], ["--solver", "magic"],
                                  ["--entry", "1,1"], ["--time-limit", "0"],
                                  ["--workers", "0"]])
def test_usage_errors_exit_2(tmp_path: Path, args: list[str]) -> None:
    src = _write(tmp_path, "flat.hmap", FLAT)
    code, _, err = _run(src, "--mode", "path", *args)
    assert code == 2, err
    assert "Traceback" not in err


def test_input_errors_exit_3(tmp_path: Path) -> None:
    code, _, err = _run(str(tmp_path / "missing.hmap"))
    assert code == 3
    src = _write(tmp_path, "bad.hmap", "1 x 1\n")
    code, _, err = _run(src)
    assert code == 3 and "error[" in err


def test_same_input_same_bytes(tmp_path: Path) -> None:
    src = _write(tmp_path, "pyr.hmap", PYRAMID)
    outs = []
    for name in ("a.json", "b.json"):
        target = tmp_path / name
        code, _, err = _run(src, "--mode", "path", "--solver", "cpsat", "--seed", "3",
                            "-o", str(target))
        assert code == 0, err
        outs.append(target.read_bytes())
    assert outs[0] == outs[1]


def test_fixed_entry_in_the_file_is_honoured(tmp_path: Path) -> None:
    src = _write(tmp_path, "flat.hmap", "1 1 1\n1 1 1*\n")
    code, out, err = _run(src, "--mode", "path")
    assert code == 0, err
    assert json.loads(out)["entry"] == [2, 1]


def test_several_cpsat_workers_still_give_the_same_bytes(tmp_path: Path) -> None:
    src = _write(tmp_path, "pyr.hmap", PYRAMID)
    outs = []
    for name in ("a.json", "b.json"):
        target = tmp_path / name
        code, _, err = _run(src, "--mode", "path", "--solver", "cpsat", "--workers", "2",
                            "-o", str(target))
        assert code == 0, err
        outs.append(target.read_bytes())
    assert outs[0] == outs[1]


@pytest.mark.parametrize(("large", "extra", "expected"), [
    (False, (), 60.0), (True, (), 600.0), (True, ("--optimize", "build-time"), 60.0),
    (True, ("--time-limit", "5"), 5.0), (False, ("--stages", "auto"), 600.0)])
def test_the_default_time_limit_grows_for_a_large_design(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch, large: bool,
        extra: tuple[str, ...], expected: float) -> None:
    """A design of ``LARGE_SITES`` sites or more gets the staged compile's 600 s by default
    (Vittoria, 3,980 sites, plans in about 500 s), except with --optimize, which would spend
    it all; the threshold is lowered here so that a small design counts as large."""
    import termesc.search as search
    from termesc.search.stages import runs

    seen: list[float] = []
    compile_structure = search.compile_structure

    def watched(structure: Structure, options: search.CompileOptions) -> object:
        seen.append(options.time_limit_s)
        return compile_structure(structure, options)

    monkeypatch.setattr(search, "compile_structure", watched)
    monkeypatch.setattr(runs, "LARGE_SITES", 12 if large else 10**9)
    code, _, err = _run(_write(tmp_path, "flat.hmap", FLAT), *extra)
    assert code == 0, err
    assert seen == [expected]


@pytest.mark.parametrize("value", ["²,1", "1,-³", "١,2"])
def test_a_site_in_digits_int_refuses_is_a_usage_error(tmp_path: Path, value: str) -> None:
    """Superscripts and other scripts' digits pass ``str.isdigit``; they crashed ``--entry``."""
    code, _, err = _run(_write(tmp_path, "flat.hmap", FLAT), "--entry", value)
    assert code == 2 and "E503" in err and "Traceback" not in err
