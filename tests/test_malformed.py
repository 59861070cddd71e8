"""Malformed inputs: each gets its own code, a precise place and exit code 3.

Every case runs twice: through the API (``termesc.formats.load``) and through the CLI
(``termesc info``), which must print the same rendered message on stderr, with no traceback.
"""

from __future__ import annotations

import io
import json
import struct
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner
from PIL import Image

from termesc.cli import main
from termesc.errors import CODES, EXIT_INPUT, InputError
from termesc.formats import load


def _npy(array: np.ndarray) -> bytes:
    buf = io.BytesIO()
    np.save(buf, array)
    return buf.getvalue()


def _npy_object() -> bytes:
    buf = io.BytesIO()
    np.save(buf, np.array([[1, None]], dtype=object), allow_pickle=True)
    return buf.getvalue()


def _png(array: np.ndarray, mode: str | None = None) -> bytes:
    buf = io.BytesIO()
    image = Image.fromarray(array)
    if mode is not None:
        image = image.convert(mode)
    image.save(buf, format="PNG")
    return buf.getvalue()


def _chunk(ident: bytes, content: bytes, children: bytes = b"") -> bytes:
    return ident + struct.pack("<ii", len(content), len(children)) + content + children


def _vox(voxels: list[tuple[int, int, int, int]], size: tuple[int, int, int] = (2, 1, 2),
         version: int = 150, models: int = 1) -> bytes:
    body = struct.pack("<i", len(voxels)) + b"".join(struct.pack("<4B", *v) for v in voxels)
    model = _chunk(b"SIZE", struct.pack("<3i", *size)) + _chunk(b"XYZI", body)
    pack = _chunk(b"PACK", struct.pack("<i", models)) if models > 1 else b""
    return b"VOX " + struct.pack("<i", version) + _chunk(b"MAIN", b"", pack + model * models)


@dataclass(frozen=True)
class Case:
    """A bad file: its name, its bytes, the code and the place the error must give."""

    id: str
    filename: str
    content: bytes | Callable[[], bytes]
    code: str
    place: str  # what follows the path in the rendered message, e.g. ":2:4" or ":cell(1,0)"

    def data(self) -> bytes:
        return self.content() if callable(self.content) else self.content


CASES = [
    # height-map text
    Case("hmap-ragged-short", "a.hmap", b"1 2 3\n1 2\n", "E102", ":2:4"),
    Case("hmap-ragged-long", "a.hmap", b"1 2\n1 2 3\n", "E102", ":2:5"),
    Case("hmap-not-integer", "a.hmap", b"# c\n1 x 1\n", "E101", ":2:3"),
    Case("hmap-fraction", "a.txt", b"1 2.5\n", "E101", ":1:3"),
    Case("hmap-negative", "a.hmap", b"1  -2 1\n", "E103", ":1:4"),
    Case("hmap-bad-temporary", "a.hmap", b"1 2+ 1\n", "E104", ":1:3"),
    Case("hmap-temporary-without-height", "a.hmap", b"1 +2\n", "E104", ":1:3"),
    Case("hmap-two-entries", "a.hmap", b"1* 2 1*\n", "E108", ":1:6"),
    Case("hmap-too-high", "a.hmap", b"1 99999\n", "E107", ":1:3"),
    Case("hmap-all-empty", "a.hmap", b". . .\n. . .\n", "E201", ":1:1:cell(0,0)"),
    Case("hmap-empty-file", "a.hmap", b"", "E201", ":1:1"),
    Case("hmap-disconnected", "a.hmap", b"1 . 1\n", "E202", ":1:5:cell(2,0)"),
    Case("hmap-entry-too-high", "a.hmap", b"2* 1\n", "E204", ":1:1:cell(0,0)"),
    Case("hmap-entry-in-courtyard", "a.hmap",
         b"1 1 1 1\n1 1* 2 1\n1 . 2 1\n1 1 1 1\n", "E204", ":2:3:cell(1,1)"),
    Case("hmap-not-utf8", "a.hmap", b"1 2\n\xff 1\n", "E004", ":2:1"),
    # CSV
    Case("csv-ragged", "a.csv", b"1,2,3\n1,2\n", "E102", ":2:4"),
    Case("csv-not-integer", "a.csv", b"1,2\n1, abc\n", "E101", ":2:4"),
    Case("csv-negative", "a.csv", b"\xef\xbb\xbf1;-1\n", "E103", ":1:3"),
    Case("csv-two-entries", "a.csv", b"1*\t1*\n", "E108", ":1:4"),
    # voxel layers
    Case("layers-bad-character", "a.layers", b"##\n#x\n", "E105", ":2:2"),
    Case("layers-overhang", "a.layers", b"#.\n\n##\n", "E203", ":3:2"),
    Case("layers-sizes-differ", "a.layers", b"##\n##\n\n##\n", "E106", ":4:1"),
    Case("layers-ragged", "a.layers", b"##\n#\n", "E102", ":2:2"),
    Case("layers-permanent-on-temporary", "a.layers", b"#+\n\n##\n", "E206", ":3:2"),
    # design files
    Case("yaml-no-heights", "a.yaml", b"name: x\n", "E302", ":1:1"),
    Case("yaml-negative", "a.yaml", b"heights:\n  - [1, 2]\n  - [1, -1]\n", "E103", ":3:9"),
    Case("yaml-syntax", "a.yaml", b"heights: [[1, 2]\nname: x\n", "E301", ":2:1"),
    Case("yaml-ragged", "a.yaml", b"heights:\n  - [1, 1]\n  - [1]\n", "E102", ":3:5"),
    Case("yaml-layers-overhang", "a.yaml",
         b"layers:\n  - ['#.']\n  - ['##']\n", "E203", ":3:8:voxel(1,0,1)"),
    Case("yaml-layers-and-temporary", "a.yaml",
         b"layers: [['#']]\ntemporary: [[1]]\n", "E302", ":1:1"),
    Case("json-syntax", "a.json", b'{"heights": [[1, 2]],}', "E301", ":1:22"),
    Case("json-string-height", "a.json", b'{"heights": [[1, "a"]]}', "E101", ":1:18"),
    Case("json-unknown-key", "a.json", b'{"heights": [[1]],\n "colour": 3}', "E302", ":2:2"),
    Case("json-temporary-shape", "a.json",
         b'{"heights": [[1, 1]],\n "temporary": [[1]]}', "E205", ":2:15"),
    Case("json-bad-entry", "a.json", b'{"heights": [[1, 1]], "entry": [0]}', "E302", ":1:32"),
    Case("json-entry-outside", "a.json", b'{"heights": [[1, 1]], "entry": [5, 0]}', "E204",
         ":cell(5,0)"),
    # NumPy
    Case("npy-truncated", "a.npy", lambda: _npy(np.ones((4, 4), dtype=np.int64))[:-5],
         "E303", ":byte(251)"),
    Case("npy-float", "a.npy", lambda: _npy(np.ones((2, 2))), "E305", ":byte(0)"),
    Case("npy-one-dimensional", "a.npy", lambda: _npy(np.ones(3, dtype=np.int8)), "E305",
         ":byte(0)"),
    Case("npy-corrupt-header", "a.npy", b"\x93NUMPY\x01\x00\x10\x00not a dict here\n",
         "E304", ":byte(0)"),
    Case("npy-negative", "a.npy", lambda: _npy(np.array([[1, -1]])), "E103", ":cell(1,0)"),
    Case("npy-overhang", "a.npy", lambda: _npy(np.array([[[1, 0]], [[1, 1]]])), "E203",
         ":voxel(1,0,1)"),
    Case("npy-bad-occupancy", "a.npy", lambda: _npy(np.array([[[1, 3]]])), "E305",
         ":voxel(1,0,0)"),
    # PNG
    Case("png-colour", "a.png",
         lambda: _png(np.array([[[1, 1, 1], [9, 0, 0]]], dtype=np.uint8)), "E306",
         ":cell(1,0)"),
    Case("png-truncated", "a.png", lambda: _png(np.ones((40, 40), dtype=np.uint8))[:60],
         "E303", ":byte(60)"),
    Case("png-corrupt", "a.png", b"\x89PNG\r\n\x1a\n" + b"\x00" * 40, "E304", ":byte(8)"),
    # MagicaVoxel
    Case("vox-truncated", "a.vox", lambda: _vox([(0, 0, 0, 1), (1, 0, 0, 1)])[:-3], "E303",
         ":byte(8)"),
    Case("vox-version", "a.vox", lambda: _vox([(0, 0, 0, 1)], version=123), "E307",
         ":byte(4)"),
    Case("vox-two-models", "a.vox", lambda: _vox([(0, 0, 0, 1)], models=2), "E307",
         ":byte(20)"),
    Case("vox-overhang", "a.vox", lambda: _vox([(0, 0, 0, 1), (1, 0, 1, 1)]), "E203",
         ":voxel(1,0,1)"),
    Case("vox-outside-size", "a.vox", lambda: _vox([(0, 0, 0, 1), (5, 0, 0, 1)]), "E304",
         ":byte(64)"),
    Case("vox-bad-magic", "a.vox", b"VOXX\x96\x00\x00\x00", "E304", ":byte(0)"),
    Case("json-layers-overhang", "a.json",
         b'{"layers": [["##", ".#"],\n            ["##", "#."]]}', "E203",
         ":2:21:voxel(0,1,1)"),
    Case("yaml-plain-layers-overhang", "a.yaml",
         b"layers:\n  - [..., '###']\n  - [.#., '###']\n", "E203", ":3:7:voxel(1,0,1)"),
    Case("yaml-disconnected", "a.yaml", b"heights:\n  - [1, 0, 1]\n", "E202",
         ":2:12:cell(2,0)"),
    Case("layers-disconnected", "a.layers", b"#.#\n", "E202", ":1:3:cell(2,0)"),
    Case("csv-entry-too-high", "a.csv", b"2*,1\n", "E204", ":1:1:cell(0,0)"),
    # more of each kind
    Case("yaml-not-a-mapping", "a.yaml", b"- 1\n- 2\n", "E302", ":1:1"),
    Case("hmap-crlf-ragged", "a.hmap", b"1 2\r\n1\r\n", "E102", ":2:2"),
    Case("csv-not-utf8", "a.csv", b"1,2\n\xe9,1\n", "E004", ":2:1"),
    Case("json-bool-height", "a.json", b'{"heights": [[true]]}', "E101", ":1:15"),
    Case("npy-object", "a.npy",
         lambda: _npy_object(), "E305", ":byte(0)"),
    Case("vox-no-voxels", "a.vox", lambda: _vox([]), "E201", ":cell(0,0)"),
    Case("layers-only-comments", "a.layers", b"# nothing here\n", "E201", ":1:1"),
    Case("png-too-wide", "a.png", lambda: _png(np.zeros((1, 5000), dtype=np.uint8)), "E107",
         ":byte(16)"),
    Case("npy-too-tall", "a.npy", lambda: _npy(np.ones((5000, 1), dtype=np.int8)), "E107",
         ":byte(0)"),
    Case("npy-header-cut", "a.npy", lambda: _npy(np.ones((2, 2), dtype=np.int8))[:40], "E303",
         ":byte(40)"),
    # files
    Case("unknown-format", "notes.xyz", b"hello world\n", "E003", ""),
]


@pytest.fixture(params=CASES, ids=[c.id for c in CASES])
def case(request: pytest.FixtureRequest, tmp_path: Path) -> tuple[Case, Path]:
    c: Case = request.param
    path = tmp_path / c.filename
    path.write_bytes(c.data())
    return c, path


def test_there_are_enough_cases() -> None:
    assert len(CASES) >= 25
    assert all(c.code in CODES for c in CASES)


def test_api_raises_the_code_and_place(case: tuple[Case, Path]) -> None:
    c, path = case
    with pytest.raises(InputError) as err:
        load(path)
    assert err.value.code == c.code, err.value.render()
    assert err.value.render().startswith(f"{path}{c.place}: error[{c.code}]: "), (
        err.value.render())
    assert err.value.exit_code == EXIT_INPUT


def test_cli_prints_the_message_and_exits_3(case: tuple[Case, Path]) -> None:
    c, path = case
    # info describes a design in several parts (below); compile --strict refuses it
    command = ["compile", "--strict", str(path)] if c.code == "E202" else ["info", str(path)]
    result = CliRunner().invoke(main, command)
    assert result.exit_code == EXIT_INPUT, result.output
    assert result.stdout == ""
    line = result.stderr.strip()
    assert line.startswith(f"{path}{c.place}: error[{c.code}]: "), line
    assert "Traceback" not in result.stderr and len(line.splitlines()) == 1


def test_missing_file(tmp_path: Path) -> None:
    path = tmp_path / "nothing.hmap"
    with pytest.raises(InputError) as err:
        load(path)
    assert err.value.code == "E001"
    result = CliRunner().invoke(main, ["info", str(path)])
    assert result.exit_code == EXIT_INPUT
    assert result.stderr.startswith(f"{path}: error[E001]: ")


def test_directory_is_not_a_file(tmp_path: Path) -> None:
    with pytest.raises(InputError) as err:
        load(tmp_path)
    assert err.value.code == "E002"
    result = CliRunner().invoke(main, ["info", str(tmp_path)])
    assert result.exit_code == EXIT_INPUT and "error[E002]" in result.stderr


def test_unknown_forced_format(tmp_path: Path) -> None:
    path = tmp_path / "a.hmap"
    path.write_text("1\n", encoding="utf-8")
    with pytest.raises(InputError) as err:
        load(path, format="dwg")
    assert err.value.code == "E003"


def test_disconnected_footprint_names_the_parts(tmp_path: Path) -> None:
    path = tmp_path / "two.hmap"
    path.write_text("1 1 . .\n. . . 1\n", encoding="utf-8")
    with pytest.raises(InputError) as err:
        load(path)
    message = err.value.message
    assert "2 parts" in message and "(x=0, y=0)" in message and "(x=3, y=1)" in message


def test_info_describes_a_design_in_parts(tmp_path: Path) -> None:
    path = tmp_path / "two.hmap"
    path.write_text("1 1 . .\n. . . 1\n", encoding="utf-8")
    result = CliRunner().invoke(main, ["info", str(path)])
    assert result.exit_code == 0, result.output
    assert "parts:            2 (2 and 1 sites): compile joins them" in result.stdout
    record = json.loads(CliRunner().invoke(main, ["info", str(path), "--json"]).stdout)
    assert record["parts"] == [2, 1] and record["components"] == 2


def test_overhang_names_the_voxel(tmp_path: Path) -> None:
    path = tmp_path / "hang.layers"
    path.write_text("# z=0\n##\n..\n# z=1\n##\n.#\n", encoding="utf-8")
    with pytest.raises(InputError) as err:
        load(path)
    assert err.value.code == "E203"
    assert "(x=1, y=1, z=1)" in err.value.message
    assert (err.value.location.line, err.value.location.col) == (6, 2)


def test_schema_error_names_the_json_path(tmp_path: Path) -> None:
    path = tmp_path / "d.yaml"
    path.write_text("name: d\nheights:\n  - [1, 2]\n  - [1, yes]\n", encoding="utf-8")
    with pytest.raises(InputError) as err:
        load(path)
    assert err.value.code == "E101"
    assert err.value.message.startswith("$.heights[1][1]: ")
    assert (err.value.location.line, err.value.location.col) == (4, 9)


def test_failed_convert_leaves_no_file(tmp_path: Path) -> None:
    bad = tmp_path / "bad.hmap"
    bad.write_text("1 x\n", encoding="utf-8")
    out = tmp_path / "out.csv"
    result = CliRunner().invoke(main, ["convert", str(bad), str(out)])
    assert result.exit_code == EXIT_INPUT and "error[E101]" in result.stderr
    assert list(tmp_path.iterdir()) == [bad]
    good = tmp_path / "good.hmap"
    good.write_text("1 2 1\n", encoding="utf-8")
    result = CliRunner().invoke(main, ["convert", str(good), str(tmp_path / "x.png")])
    assert result.exit_code == EXIT_INPUT and "error[E006]" in result.stderr
    assert not (tmp_path / "x.png").exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.hmap", "good.hmap"]
