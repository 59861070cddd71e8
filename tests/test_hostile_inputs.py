"""Hostile inputs: numbers too long to convert, corrupt headers, alias bombs, huge tokens.

Each is an input error (exit 3) with a place, in every command that reads the file, never an
internal error (exit 70) or a traceback.
"""

from __future__ import annotations

import io
import json
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from termesc.cli import main
from termesc.errors import EXIT_INPUT

LONG = "7" * 5000
SAMPLE = Path(__file__).resolve().parent.parent / "samples" / "fig1c.hmap"


def _run(*args: str) -> tuple[int, str, str]:
    result = CliRunner().invoke(main, list(args))
    assert "Traceback" not in result.stderr
    return result.exit_code, result.stdout, result.stderr


def _structpath(heights_text: str) -> str:
    return ('{"format": "termesc.structpath", "format_version": "1.0", "structure": '
            '{"name": "a", "width": 1, "depth": 1, "heights": [[' + heights_text + ']]}, '
            '"kind": "path", "entry": [0, 0], "exits": [[0, 0]], "edges": [], '
            '"path": [[0, 0]]}\n')


# -- 1. an integer of more than 4,300 digits is an input error with its place ----------------------
LONG_DESIGNS = {
    "a.hmap": (f"1 {LONG}\n", "E107", "1:3"),
    "a.csv": (f"1,{LONG}\n", "E107", "1:3"),
    "a.json": ('{"heights": [[1, ' + LONG + ']]}\n', "E109", "1:18"),
    "a.yaml": (f"heights:\n  - [1, {LONG}]\n", "E109", "2:9"),
}


@pytest.mark.parametrize("name", sorted(LONG_DESIGNS))
@pytest.mark.parametrize("command", ["info", "convert", "compile", "verify", "render", "check"])
def test_a_number_too_long_to_convert_is_a_located_input_error(tmp_path: Path, name: str,
                                                               command: str) -> None:
    text, code, place = LONG_DESIGNS[name]
    design = tmp_path / name
    design.write_text(text)
    args = {"info": ["info", str(design)],
            "convert": ["convert", str(design), str(tmp_path / "out.hmap")],
            "compile": ["compile", str(design)],
            "verify": ["verify", str(design), str(tmp_path / "none.json")],
            "render": ["render", str(design), "-o", str(tmp_path / "out.svg")],
            "check": ["check", str(design)]}[command]
    code_out, stdout, stderr = _run(*args)
    assert code_out == EXIT_INPUT
    if command == "check":  # one line per design: place, then code
        assert f"{design.name}:{place}  [{code}]" in stdout
    else:
        assert f"{design}:{place}: error[{code}]" in stderr
    assert len(stderr) < 400  # the number is quoted by its start, not whole


@pytest.mark.parametrize("command", ["verify", "simulate", "render"])
def test_a_structpath_with_a_number_too_long_is_a_located_input_error(tmp_path: Path,
                                                                      command: str) -> None:
    path = tmp_path / "a.structpath.json"
    path.write_text(_structpath(LONG))
    args = {"verify": ["verify", str(SAMPLE), str(path)], "simulate": ["simulate", str(path)],
            "render": ["render", str(path), "-o", str(tmp_path / "a.svg")]}[command]
    code, _, stderr = _run(*args)
    assert code == EXIT_INPUT
    assert f"{path}:1:123: error[E109]: a number of 5,000 digits" in stderr


def test_a_long_number_in_an_option_is_a_usage_error() -> None:
    code, _, stderr = _run("compile", str(SAMPLE), "--entry", f"{LONG},0")
    assert code == 2 and "E503" in stderr and len(stderr) < 300


# -- 2. a .npy header with a negative dimension is a corrupt header -------------------------------
@pytest.mark.parametrize("shape", ["(-2, 3)", "(0, -3)", "(-1, -1)", "(2,-3,1)"])
def test_a_negative_npy_dimension_is_a_bad_header(tmp_path: Path, shape: str) -> None:
    buf = io.BytesIO()
    np.save(buf, np.ones((2, 3), dtype=np.int64))
    header = buf.getvalue()
    # keep the header's length, so that only the shape is wrong
    bad = header.replace(b"(2, 3), ", shape.encode().ljust(len(b"(2, 3), ")))
    assert len(bad) == len(header)
    path = tmp_path / "neg.npy"
    path.write_bytes(bad)
    code, _, stderr = _run("info", str(path))
    assert code == EXIT_INPUT
    assert f"{path}:byte(" in stderr and "error[E304]" in stderr and "negative" in stderr


def test_json_loads_helper_keeps_ordinary_errors_for_the_caller() -> None:
    from termesc.jsontext import loads

    with pytest.raises(json.JSONDecodeError):
        loads("{", path="a", syntax_code="E301")
