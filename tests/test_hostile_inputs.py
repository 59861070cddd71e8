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


# -- 3. size limits first, then a schema check linear in the data ----------------------------------
def _aliased_plateau(side: int) -> str:
    row = "[" + ", ".join(["1"] * side) + "]"
    return "heights:\n  - &r " + row + "\n" + "  - *r\n" * (side - 1)


@pytest.mark.timeout(60)
def test_a_small_yaml_file_that_expands_through_aliases_is_refused_at_once(
        tmp_path: Path) -> None:
    path = tmp_path / "plateau.yaml"
    path.write_text(_aliased_plateau(4096))
    assert path.stat().st_size < 45_000
    code, _, stderr = _run("info", str(path))
    assert code == EXIT_INPUT
    assert f"{path}:1:1: error[E302]: YAML aliases repeat 16,777,215 values" in stderr


def test_a_few_aliased_rows_are_still_a_design(tmp_path: Path) -> None:
    path = tmp_path / "plateau.yaml"
    path.write_text(_aliased_plateau(30))
    code, stdout, _ = _run("info", str(path), "--json")
    assert code == 0 and json.loads(stdout)["sites"] == 900


def test_a_wide_design_is_refused_by_its_size_before_the_schema(tmp_path: Path) -> None:
    path = tmp_path / "wide.json"
    path.write_text(json.dumps({"heights": [[1] * 5000], "colour": "red"}))
    code, _, stderr = _run("info", str(path))
    assert code == EXIT_INPUT
    assert f"{path}:1:14: error[E107]: $.heights[0]: row 0 has 5,000 cells" in stderr


def test_the_schema_validator_sees_a_skeleton_of_a_big_design(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    from termesc.formats import design, load

    seen: list[int] = []
    real = design._validator()

    class Spy:
        def iter_errors(self, document: object) -> object:
            if isinstance(document, dict) and isinstance(document.get("heights"), list):
                seen.append(sum(len(r) for r in document["heights"]))
            return real.iter_errors(document)

    monkeypatch.setattr(design, "_validator", lambda: Spy())
    path = tmp_path / "big.json"
    path.write_text(json.dumps({"heights": [[1] * 300 for _ in range(300)]}))
    assert load(str(path)).site_count == 90_000
    assert seen and max(seen) <= design.SKELETON_ROWS ** 2


@pytest.mark.parametrize(("value", "code", "message"), [
    ("-1", "E103", "negative height -1"),
    ("1.5", "E101", "not an integer height: 1.5"),
    ("true", "E101", "not an integer height: true"),
    ("5000", "E107", "5000 is above the limit of 4096"),
    ('"x"', "E101", 'not an integer height: "x"'),
])
def test_a_bad_cell_deep_in_a_big_design_is_found_and_placed(tmp_path: Path, value: str,
                                                             code: str, message: str) -> None:
    rows = [", ".join(["1"] * 50)] * 60
    rows[40] = ", ".join(["1"] * 7 + [value] + ["1"] * 42)
    path = tmp_path / "big.json"
    path.write_text('{"heights": [\n' + ",\n".join(f"  [{r}]" for r in rows) + "\n]}\n")
    code_out, _, stderr = _run("info", str(path))
    assert code_out == EXIT_INPUT
    assert f"{path}:42:25: error[{code}]: $.heights[40][7]: {message}" in stderr


def test_whole_numbers_written_as_decimals_stay_heights(tmp_path: Path) -> None:
    rows = [[1] * 50 for _ in range(60)]
    path = tmp_path / "big.json"
    path.write_text(json.dumps({"heights": rows}).replace("1]", "2.0]", 1))
    code, stdout, _ = _run("info", str(path), "--json")
    assert code == 0 and json.loads(stdout)["max_height"] == 2


# -- 10. one structpath parser, one set of rules ---------------------------------------------------
def _line_structpath(tmp_path: Path, change: object = None, bom: bool = False) -> Path:
    from termesc.simulate.examples import line_document

    doc = line_document(4)
    if callable(change):
        change(doc)
    path = tmp_path / "line.structpath.json"
    data = json.dumps(doc, indent=2).encode()
    path.write_bytes(b"\xef\xbb\xbf" + data if bom else data)
    return path


def _line_structure(tmp_path: Path) -> Path:
    path = tmp_path / "line.hmap"
    path.write_text("1 1 1 1\n")
    return path


@pytest.mark.parametrize("command", ["verify", "simulate"])
@pytest.mark.parametrize(("change", "pointer", "words"), [
    (lambda d: d["edges"].append(d["edges"][1]), "/edges/3",
     "edge [[1, 0], [2, 0]] is written twice (first at /edges/1)"),
    (lambda d: d["exits"].append(d["exits"][0]), "/exits/1",
     "exit [3, 0] is written twice (first at /exits/0)"),
])
def test_an_edge_or_exit_written_twice_is_refused(tmp_path: Path, command: str, change: object,
                                                  pointer: str, words: str) -> None:
    structpath = _line_structpath(tmp_path, change)
    args = ([command, str(_line_structure(tmp_path)), str(structpath)] if command == "verify"
            else [command, str(structpath)])
    code, _, stderr = _run(*args)
    assert code == EXIT_INPUT
    assert "error[E402]: structpath breaks its schema at " + pointer + ": " + words in stderr


@pytest.mark.parametrize("command", ["verify", "simulate", "render"])
def test_a_structpath_with_a_byte_order_mark_is_read(tmp_path: Path, command: str) -> None:
    structpath = _line_structpath(tmp_path, bom=True)
    args = {"verify": ["verify", str(_line_structure(tmp_path)), str(structpath)],
            "simulate": ["simulate", str(structpath)],
            "render": ["render", str(structpath), "-o", str(tmp_path / "line.svg")]}[command]
    code, _, stderr = _run(*args)
    assert code == 0, stderr


def test_simulate_refuses_a_path_that_disagrees_with_its_edges(tmp_path: Path) -> None:
    def reorder(doc: dict[str, object]) -> None:
        path = doc["path"]
        assert isinstance(path, list)
        path[1], path[2] = path[2], path[1]

    structpath = _line_structpath(tmp_path, reorder)
    verify_code, verify_out, _ = _run("verify", str(_line_structure(tmp_path)), str(structpath))
    assert verify_code == 1 and "E612" in verify_out
    code, _, stderr = _run("simulate", str(structpath))
    assert code == EXIT_INPUT
    assert "error[E403]: structpath does not fit together at /path: path steps" in stderr
    assert "(rule E612 of termesc verify" in stderr


# -- 12. messages quote the start of a bad token, and every error has a place ----------------------
HUGE = "x" * 1_000_000


@pytest.mark.parametrize(("name", "text"), [
    ("a.hmap", f"1 {HUGE}\n"),
    ("a.csv", f"1,{HUGE}\n"),
    ("a.json", '{"heights": [[1]], "' + HUGE + '": 1}'),
    ("a.yaml", f"heights: [[1, {HUGE}]]\n"),
    ("b.json", '{"heights": [[1, "' + HUGE + '"]]}'),
])
def test_a_one_megabyte_token_is_quoted_by_its_start(tmp_path: Path, name: str,
                                                     text: str) -> None:
    path = tmp_path / name
    path.write_text(text)
    code, _, stderr = _run("info", str(path))
    assert code == EXIT_INPUT and len(stderr) < 400
    assert stderr.startswith(f"{path}:1:")  # with its line and column


def test_a_structpath_value_of_a_megabyte_is_quoted_by_its_start(tmp_path: Path) -> None:
    path = tmp_path / "a.json"
    path.write_text(_structpath("1").replace('"kind": "path"', '"kind": "' + HUGE + '"'))
    code, _, stderr = _run("verify", str(SAMPLE), str(path))
    assert code == EXIT_INPUT and len(stderr) < 400 and "/kind" in stderr


def _png_bytes() -> bytes:
    from PIL import Image

    buf = io.BytesIO()
    Image.fromarray(np.full((3, 3), 1, dtype=np.uint8)).save(buf, format="PNG")
    return buf.getvalue()


@pytest.mark.parametrize(("name", "data", "place", "code"), [
    ("empty.hmap", b"# nothing\n. .\n. .\n", ":2:1:cell(0,0)", "E201"),
    ("empty.json", b'{"heights": [[0, 0]]}', ":1:15:cell(0,0)", "E201"),
    ("only.layers", b"# nothing\n", ":1:1", "E201"),
    ("wide.hmap", (" ".join(["1"] * 4097) + "\n").encode(), ":1:8193", "E107"),
    ("tall.csv", b"1\n" * 4097, ":4097:1", "E107"),
    ("wide.layers", b"#" * 4097 + b"\n", ":1:4097", "E107"),
    ("ctrl.yaml", b"heights: [[1, 1]]\nname: a\x01b\n", ":2:8", "E301"),
    ("deep.json", b'{"heights": ' + b"[" * 2000 + b"]" * 2000 + b"}", ":1:76", "E301"),
])
def test_errors_that_had_no_place_have_one(tmp_path: Path, name: str, data: bytes, place: str,
                                           code: str) -> None:
    path = tmp_path / name
    path.write_bytes(data)
    code_out, _, stderr = _run("info", str(path))
    assert code_out == EXIT_INPUT
    assert stderr.startswith(f"{path}{place}: error[{code}]"), stderr


def test_an_empty_image_and_array_name_their_first_cell(tmp_path: Path) -> None:
    np.save(tmp_path / "zeros.npy", np.zeros((2, 2), dtype=np.int64))
    np.save(tmp_path / "none.npy", np.zeros((0, 3), dtype=np.int64))
    for name, place in (("zeros.npy", ":cell(0,0)"), ("none.npy", ":byte(")):
        code, _, stderr = _run("info", str(tmp_path / name))
        assert code == EXIT_INPUT and stderr.startswith(f"{tmp_path / name}{place}"), stderr


def test_a_corrupt_png_names_the_chunk_and_its_byte(tmp_path: Path) -> None:
    data = bytearray(_png_bytes())
    data[20] ^= 0xFF  # inside IHDR: its checksum no longer matches
    path = tmp_path / "bad.png"
    path.write_bytes(bytes(data))
    code, _, stderr = _run("info", str(path))
    assert code == EXIT_INPUT
    assert stderr.startswith(f"{path}:byte(8): error[E304]: corrupt PNG: chunk IHDR at byte 8 "
                             "fails its checksum")
