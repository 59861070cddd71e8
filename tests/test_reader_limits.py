"""Hostile inputs to the readers: coordinates too large for arithmetic, glTF nodes that are not
trees, files that declare or hold more than any design (refused as "too large" with the limit,
before the memory is taken), text files that are not the mesh their name says, and the E308
hint that installs an extra from a checkout."""

from __future__ import annotations

import io
import json
import re
import struct
import subprocess
import sys
import tomllib
import zipfile
from pathlib import Path

import pytest
from click.testing import CliRunner
from hostile_files import binary_stl, tetra_gltf, understated_3mf

from termesc import fileio
from termesc.cli import main
from termesc.errors import EXIT_INPUT, InputError
from termesc.formats import load_bytes, mesh, mesh_limits
from termesc.formats.options import ReadOptions
from termesc.wording import is_digits

trimesh = pytest.importorskip("trimesh")
ROOT = Path(__file__).resolve().parent.parent
TETRA_FACES = "f 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n"


def _error(data: bytes, name: str, options: ReadOptions | None = None) -> InputError:
    with pytest.raises(InputError) as caught:
        load_bytes(data, name, options=options)
    return caught.value


def _cli(tmp_path: Path, name: str, data: bytes, *args: str) -> tuple[int, str]:
    path = tmp_path / name
    path.write_bytes(data)
    result = CliRunner().invoke(main, ["info", str(path), *args])
    return result.exit_code, result.stderr


# -- 2. numbers too large for arithmetic, node cycles ----------------------------------------------
def test_a_vertex_at_1e308_is_a_located_input_error(tmp_path: Path) -> None:
    obj = f"v 1e308 1 1\nv -1e308 0 0\nv 0 1 0\nv 0 0 1\n{TETRA_FACES}".encode()
    for args in ([], ["--pitch", "1"], ["--size", "4"], ["--repair"]):
        code, err = _cli(tmp_path, "far.obj", obj, *args)
        assert code == EXIT_INPUT, err
        assert err.startswith(f"{tmp_path / 'far.obj'}:1:3: error[E309]: ")
        assert "(1e+308, 1, 1) is too far out" in err and "Traceback" not in err


@pytest.mark.parametrize("word", ["inf", "nan", "1e999"])
def test_a_vertex_that_is_not_a_number_is_located(word: str) -> None:
    err = _error(f"v 0 0 0\nv 1 0 0\nv 0 {word} 0\nv 0 0 1\n{TETRA_FACES}".encode(), "a.obj")
    assert err.code == "E309" and (err.location.line, err.location.col) == (3, 5)
    assert "not a finite number" in err.message


def test_a_pitch_far_too_small_says_too_large_in_words() -> None:
    obj = f"v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\n{TETRA_FACES}".encode()
    err = _error(obj, "a.obj", ReadOptions(pitch=1e-300))
    assert err.code == "E313" and "about 1e+300" in err.message
    assert len(err.message) < 200  # no 300-digit number


def _gltf(children: list[list[object]]) -> dict[str, object]:
    nodes: list[dict[str, object]] = [{"children": c} if c else {} for c in children]
    nodes[-1]["mesh"] = 0
    return tetra_gltf(nodes, [0])


def test_a_gltf_whose_nodes_form_a_cycle_is_exit_3_at_the_child(tmp_path: Path) -> None:
    text = json.dumps(_gltf([[1], [2], [1]]), indent=1)
    code, err = _cli(tmp_path, "cycle.gltf", text.encode())
    assert code == EXIT_INPUT and "Traceback" not in err
    found = re.match(r".*cycle\.gltf:(\d+):(\d+): error\[E309\]: the glTF's nodes form a "
                     r"cycle \(1 -> 2 -> 1\)", err)
    assert found is not None, err
    line, col = int(found.group(1)), int(found.group(2))
    # the place is node 2's child 1, the edge that closes the cycle
    assert text.splitlines()[line - 1][col - 1:] == "1"
    assert '"children"' in text.splitlines()[line - 2]
    start_of_line = sum(len(row) + 1 for row in text.splitlines()[:line - 1])
    assert text[:start_of_line].count('"children"') == 3


def test_a_glb_cycle_and_a_child_that_is_no_node_are_named() -> None:
    document = json.dumps(_gltf([[0]])).encode()
    document += b" " * (-len(document) % 4)
    glb = b"glTF" + struct.pack("<II", 2, 20 + len(document)) \
        + struct.pack("<I4s", len(document), b"JSON") + document
    err = _error(glb, "self.glb")
    assert err.code == "E309" and "(0 -> 0)" in err.message
    assert err.location.where == "JSON chunk: nodes[0].children"
    err = _error(json.dumps(_gltf([[7]])).encode(), "a.gltf")
    assert err.code == "E309" and "child 7 that is not one of its 1 nodes" in err.message


# -- 3. too large, said before the memory is taken -------------------------------------------------
def _peak_mb(script: str) -> tuple[float, str]:
    """Peak memory (MB) of a fresh interpreter running ``script``, and what it printed."""
    # VmHWM, not ru_maxrss: Linux keeps ru_maxrss across exec, so a child of pytest would
    # report pytest's own peak
    code = ("import sys\n" + script + "\nprint(next(int(line.split()[1]) for line in "
            "open('/proc/self/status') if line.startswith('VmHWM')) / 1024)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=120, check=True).stdout.split("\n")
    return float(out[-2]), "\n".join(out[:-2])


READ_ONE = """
from termesc.formats import load
from termesc.errors import InputError
try:
    load(sys.argv[1] if len(sys.argv) > 1 else {path!r})
except InputError as err:
    print(err.render())
"""


def test_an_stl_of_more_triangles_than_the_limit_is_too_large_not_corrupt(tmp_path: Path
                                                                          ) -> None:
    faces = mesh_limits.MAX_TRIANGLES + 100_000
    path = tmp_path / "many.stl"
    path.write_bytes(binary_stl(faces))
    peak, said = _peak_mb(READ_ONE.format(path=str(path)))
    assert f"error[E008]: the STL file declares {faces:,} triangles, more than the limit of " \
           f"{mesh_limits.MAX_TRIANGLES:,}" in said
    # the file itself is 105 MB; trimesh would have taken over a gigabyte to parse it
    assert peak < 450, peak


def test_a_3mf_whose_zip_headers_understate_a_member_stops_at_the_limit(
        monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(mesh_limits, "MAX_PART_BYTES", 1 << 20)
    err = _error(understated_3mf(4 << 20), "bomb.3mf")
    assert err.code == "E320"
    assert "more than the limit of 1,048,576 bytes" in err.message
    assert "whose zip header says 1,000" in err.message


def test_a_real_3mf_still_reads_through_the_honest_zip() -> None:
    box = trimesh.creation.box(extents=(2, 2, 1))
    box.apply_translation((1, 1, 0.5))
    data = box.export(file_type="3mf")
    structure = load_bytes(data, "box.3mf", options=ReadOptions(pitch=1.0))
    assert structure.heights.tolist() == [[1, 1], [1, 1]]


@pytest.mark.parametrize(("name", "data", "words"), [
    ("poly.obj", b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf " + b" ".join([b"1", b"2", b"3"] * 800_000)
     + b"\n", "the OBJ file has at least"),
    ("faces.off", b"OFF\n4 3000000 0\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n3 0 1 2\n",
     "the OFF file declares 3,000,000 triangles"),
    ("faces.ply", b"ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\n"
     b"property float y\nproperty float z\nelement face 3000000\nproperty list uchar int "
     b"vertex_indices\nend_header\n" + b"\0" * 100, "the PLY file declares 3,000,000"),
])
def test_meshes_that_hold_too_many_triangles_are_refused_first(name: str, data: bytes,
                                                               words: str) -> None:
    err = _error(data, name)
    assert err.code == "E008" and words in err.message and "2,000,000" in err.message


def test_the_obj_face_count_follows_lines_across_chunks(monkeypatch: pytest.MonkeyPatch
                                                         ) -> None:
    monkeypatch.setattr(mesh_limits, "COUNT_CHUNK", 7)
    text = b"v 0 0 0\n  f 1 2 3 4\nf  1 2 3\n# f 1 2 3 4 5\nfo 1 2 3 4\nf 1 2 3 4 5 6"
    assert mesh_limits.obj_triangles(text) == (2 + 1 + 4, mesh_limits.COUNTED)


def test_a_gltf_drawing_one_mesh_from_many_nodes_counts_every_drawing(
        monkeypatch: pytest.MonkeyPatch) -> None:
    document = tetra_gltf([{"mesh": 0} for _ in range(30)], list(range(30)))
    monkeypatch.setattr(mesh_limits, "MAX_TRIANGLES", 100)  # 30 drawings of 4 triangles
    err = _error(json.dumps(document).encode(), "many.gltf")
    assert err.code == "E008" and "draws 120 triangles" in err.message


def test_a_mesh_needing_too_many_ray_tests_asks_for_a_larger_pitch(
        monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(mesh, "MAX_RAY_TESTS", 1000)
    err = _error(f"v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\n{TETRA_FACES}".encode(), "a.obj",
                 ReadOptions(size=64))
    assert err.code == "E008" and "use a larger --pitch" in err.message


@pytest.mark.parametrize(("name", "text", "words"), [
    ("wide.hmap", " ".join(["1"] * 3_000_000) + "\n", "a row of more than 4096 cells"),
    ("tall.hmap", "1\n" * 3_000_000, "more than 4096 rows"),
    ("wide.csv", ",".join(["1"] * 3_000_000) + "\n", "a row of more than 4096 cells"),
    ("tall.layers", "#\n" * 3_000_000, "more than 4096 rows in layer z=0"),
    ("long.yaml", "heights:\n" + "- [1]\n" * 1_000_000, "more than the limit of 2,000,000"),
    ("many.json", '{"heights": [' + ", ".join(["[]"] * 1_100_000) + "]}",
     "more than a design has"),
])
def test_text_designs_are_refused_at_the_first_line_past_a_limit(tmp_path: Path, name: str,
                                                                 text: str, words: str) -> None:
    path = tmp_path / name
    path.write_text(text)
    peak, said = _peak_mb(READ_ONE.format(path=str(path)))
    assert words in said, said
    # before, each of these (at 6 MB) held every line or cell as a Python object: 0.5 to 1 GB
    assert peak < 250, (name, peak)


def test_an_input_larger_than_any_design_is_refused_before_it_is_read(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(fileio, "MAX_INPUT_BYTES", 1000)
    path = tmp_path / "big.hmap"
    path.write_text("1 " * 1000)
    result = CliRunner().invoke(main, ["info", str(path)])
    assert result.exit_code == EXIT_INPUT
    assert "error[E008]: the input is 2,000 bytes or more, larger than the limit" in \
        result.stderr
    result = CliRunner().invoke(main, ["info", "-"], input="1 " * 1000)
    assert result.exit_code == EXIT_INPUT and "<stdin>: error[E008]" in result.stderr


# -- 4. a file that is not the mesh its name says -------------------------------------------------
@pytest.mark.parametrize(("name", "words"), [
    ("x.stl", "not an STL file (it is text starting 'hello world\\n'): a binary STL is"),
    ("x.obj", "not an OBJ file"), ("x.ply", "not a PLY file"), ("x.off", "not an OFF file"),
    ("x.glb", "not a glTF file"), ("x.3mf", "not a 3MF file"),
])
def test_a_text_file_named_as_a_mesh_says_what_it_is_not(tmp_path: Path, name: str,
                                                        words: str) -> None:
    code, err = _cli(tmp_path, name, b"hello world\n")
    assert code == EXIT_INPUT and words in err
    assert "install" not in err and "E308" not in err


@pytest.mark.parametrize(("name", "data", "place", "words"), [
    ("a.obj", b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 q\n", (4, 7), "'q' is not a face corner"),
    ("a.obj", b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n", (4, 7), "names vertex 9, but the file "
     "has 3"),
    ("a.off", b"OFF\n3 1 0\n0 0 0\n1 0\n0 1 0\n3 0 1 2\n", (4, 4), "the line has 2 numbers"),
    ("a.off", b"OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 7\n", (6, 7), "'7' is not a vertex "
     "number (0 to 2)"),
    ("a.stl", b"solid x\nfacet normal 0 0 1\n outer loop\n  vertex 0 0 0\n  vertex 1 0 z\n",
     (5, 14), "'z' is not a number"),
    ("a.ply", b"ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
     b"property float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n"
     b"0 0 0\n1 0 0\n0 1 0\n3 0 1 5\n", (13, 7), "'5' is not a vertex number"),
])
def test_a_corrupt_text_mesh_is_located_at_its_first_fault(name: str, data: bytes,
                                                           place: tuple[int, int],
                                                           words: str) -> None:
    err = _error(data, name)
    assert err.code == "E309" and words in err.message, err.render()
    assert (err.location.line, err.location.col) == place


def test_a_module_the_extra_does_not_hold_is_no_reason_to_install_it(
        monkeypatch: pytest.MonkeyPatch) -> None:
    def asks_for_a_module(*args: object, **kwargs: object) -> object:
        raise ModuleNotFoundError("No module named 'DracoPy'", name="DracoPy")

    monkeypatch.setattr(trimesh, "load_scene", asks_for_a_module)
    err = _error(b"solid a\nendsolid a\n", "a.stl")
    assert err.code == "E309" and "install" not in err.message
    assert "feature termesc does not read" in err.message and "DracoPy" in err.message


# -- 19. the E308 hint works from a checkout ------------------------------------------------------
def test_the_e308_hint_names_an_extra_of_this_checkout_that_holds_the_module(
        monkeypatch: pytest.MonkeyPatch) -> None:
    extras = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"][
        "optional-dependencies"]
    monkeypatch.setitem(sys.modules, "trimesh", None)  # import trimesh now fails
    err = _error(b"solid a\nendsolid a\n", "a.stl")
    assert err.code == "E308"
    command = re.search(r"run (pip install -e '\.\[(\w+)\]') in the termesc checkout",
                        err.message)
    assert command is not None, err.message
    assert any(req.startswith("trimesh") for req in extras[command.group(2)])
    assert (ROOT / "pyproject.toml").is_file()  # "." of the command: the checkout's root
    for module in mesh.EXTRA_MODULES:
        assert any(req.startswith(module) for req in extras["mesh"]), module


def test_zip_members_are_unpacked_a_chunk_at_a_time() -> None:
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w", zipfile.ZIP_DEFLATED) as archive:
        archive.writestr("3D/3dmodel.model", b"<model/>" * 1000)
    assert len(mesh_limits.repack_3mf(buffer.getvalue(), "a.3mf")) > 8000


@pytest.mark.parametrize(("name", "data"), [
    ("a.ply", b"ply\nformat ascii 1.0\nelement vertex \xb2\nelement face 1\nend_header\n"),
    ("a.off", b"OFF\n\xb2 1 0\n0 0 0\n"),
])
def test_a_count_in_digits_int_refuses_is_no_count(name: str, data: bytes) -> None:
    """Read as latin-1, byte 0xB2 is "²", which ``str.isdigit`` takes and ``int`` refuses:
    the counting of triangles before the mesh is read crashed on it (a random file found it)."""
    assert is_digits("12") and not is_digits("\xb2")
    err = _error(data, name)
    assert err.code.startswith("E3"), err.render()
