"""binvox files written byte by byte here: axis order, translate and scale, the up axis,
malformed headers and data, and the writer (read back by trimesh, an independent reader)."""

from __future__ import annotations

import io

import numpy as np
import pytest

from termesc.errors import InputError
from termesc.formats import detect_bytes, load_bytes, read_bytes
from termesc.formats.binvox import write
from termesc.formats.options import ReadOptions
from termesc.structure import Structure


def runs(flat: np.ndarray) -> bytes:
    """Run-length pairs written the plain way: one pass, runs of at most 255."""
    out = bytearray()
    i = 0
    while i < flat.size:
        j = i
        while j < flat.size and flat[j] == flat[i] and j - i < 255:
            j += 1
        out += bytes([int(flat[i]), j - i])
        i = j
    return bytes(out)


def binvox_file(model: np.ndarray, translate: str = "0 0 0", scale: str = "1",
                header: str | None = None) -> bytes:
    """``model[x][y][z]`` as binvox: dim X Y Z, stored with x slowest, then z, then y."""
    nx, ny, nz = model.shape
    head = header if header is not None else (
        f"#binvox 1\ndim {nx} {ny} {nz}\ntranslate {translate}\nscale {scale}\ndata\n")
    return head.encode("ascii") + runs(model.transpose(0, 2, 1).ravel().astype(np.uint8))


def test_axis_order_and_the_default_y_up() -> None:
    # a non-cubic grid tells the axes apart: x 3, y (up) 2, z 4
    model = np.zeros((3, 2, 4), dtype=bool)
    model[:, 0, :] = True          # a floor over the whole x-z plane
    model[2, 1, 0] = True          # one block on it at x=2, z=0
    data = binvox_file(model)
    assert detect_bytes(data, "noext") == "binvox"
    s = load_bytes(data, "a.binvox")
    # rows follow z (y up: north is -z), so z=0 is the first row
    assert s.heights.tolist() == [[1, 1, 2], [1, 1, 1], [1, 1, 1], [1, 1, 1]]


def test_up_z_reads_the_same_file_standing_on_z() -> None:
    model = np.zeros((3, 2, 4), dtype=bool)
    model[:, :, 0] = True
    model[0, 0, 1] = True
    s = load_bytes(binvox_file(model), "a.binvox", options=ReadOptions(up="z"))
    # z up: x right, y north (the last row is y=0)
    assert s.heights.tolist() == [[1, 1, 1], [2, 1, 1]]


def test_padding_is_cropped_and_the_lowest_voxel_rests_on_the_ground() -> None:
    model = np.zeros((8, 8, 8), dtype=bool)
    model[3:5, 2:4, 5:6] = True
    loaded = read_bytes(binvox_file(model), "a.binvox")
    assert loaded.structure.heights.tolist() == [[2, 2]]
    assert loaded.reading["empty_layers_below"] == 2
    assert loaded.reading["dim"] == [8, 8, 8]


def test_translate_and_scale_place_the_error_in_model_units() -> None:
    model = np.zeros((2, 3, 1), dtype=bool)
    model[0, :, 0] = True
    model[1, 2, 0] = True  # hangs over x=1 at y=2 with y=0..1 empty
    data = binvox_file(model, translate="10 20 30", scale="4")
    with pytest.raises(InputError) as loaded_error:
        load_bytes(data, "a.binvox")
    err = loaded_error.value
    assert err.code == "E203" and err.location.where == "voxel(1,0,2)"
    # voxel side 4 / 3; the hanging voxel's corner is (10 + 1*4/3, 20 + 2*4/3, 30)
    assert "model point (11.33, 22.67, 30)" in err.message
    reading = read_bytes(data, "a.binvox", options=ReadOptions(overhangs="fill")).reading
    assert reading["translate"] == [10.0, 20.0, 30.0] and reading["scale"] == 4.0
    assert abs(float(reading["voxel_side"]) - 4 / 3) < 1e-12  # type: ignore[arg-type]


@pytest.mark.parametrize(("data", "code", "line"), [
    (b"#binvox 2\ndim 1 1 1\ndata\n\x01\x01", "E321", 1),
    (b"#binvox 1\ndim 1 1\ndata\n\x01\x01", "E321", 2),
    (b"#binvox 1\ndim 1 1 1\ncolour red\ndata\n\x01\x01", "E321", 3),
    (b"#binvox 1\ntranslate 0 0 0\ndata\n\x01\x01", "E321", 3),
    (b"#binvox 1\ndim 1 1 1\ndim 1 1 1\ndata\n\x01\x01", "E321", 3),
    (b"#binvox 1\ndim 0 1 1\ndata\n", "E321", 2),
    (b"#binvox 1\r\ndim 1 1 1\r\ndata\r\n\x01\x01", "E321", 1),
    (b"#binvox 1\ndim 1 1 1\n" + b"scale 1\n" * 200, "E321", None),
    (b"binvox 1\ndim 1 1 1\ndata\n\x01\x01", "E321", 1),
])
def test_bad_headers_name_their_line(data: bytes, code: str, line: int | None) -> None:
    with pytest.raises(InputError) as err:
        load_bytes(data, "bad.binvox")
    assert err.value.code == code
    if line is not None:
        assert err.value.location.line == line
    assert err.value.render().startswith("bad.binvox:")


@pytest.mark.parametrize(("body", "code"), [
    (b"\x01\x07", "E303"),          # 7 of the 8 voxels
    (b"\x01\x08\x00", "E303"),      # a pair cut in half
    (b"\x01\x08\x00\x01", "E322"),  # one voxel too many
    (b"\x02\x08", "E322"),          # values are 0 or 1
])
def test_bad_data_is_placed_by_byte(body: bytes, code: str) -> None:
    with pytest.raises(InputError) as err:
        load_bytes(b"#binvox 1\ndim 2 2 2\ndata\n" + body, "bad.binvox")
    assert err.value.code == code
    assert err.value.location.where is not None
    assert err.value.location.where.startswith("byte(")


def test_a_huge_dim_is_refused_before_any_grid_is_built() -> None:
    with pytest.raises(InputError) as err:
        load_bytes(b"#binvox 1\ndim 100000 100000 100000\ndata\n\x00\xff", "huge.binvox")
    assert err.value.code == "E313"
    # within the limit but not backed by the data: truncated, and nothing allocated for it
    with pytest.raises(InputError) as err:
        load_bytes(b"#binvox 1\ndim 512 512 512\ndata\n\x00\xff", "thin.binvox")
    assert err.value.code == "E303"


def test_the_writer_round_trips_and_refuses_temporary_blocks() -> None:
    s = Structure(heights=np.array([[1, 2, 3], [0, 2, 0], [1, 1, 1]]), name="x")
    data = write(s)
    assert data.startswith(b"#binvox 1\ndim 3 3 3\n")
    assert load_bytes(data, "x.binvox") == s
    with pytest.raises(InputError) as err:
        write(Structure(heights=np.array([[1]]), temporary=np.array([[1]])))
    assert err.value.code == "E006"


def test_trimesh_reads_what_the_writer_wrote_the_same_way() -> None:
    trimesh = pytest.importorskip("trimesh")
    s = Structure(heights=np.array([[1, 2, 0], [3, 1, 1]]))
    grid = trimesh.exchange.binvox.load_binvox(io.BytesIO(write(s)))
    matrix = np.asarray(grid.matrix)  # trimesh's [x][y][z] with binvox's y up
    assert matrix.shape == (3, 3, 3)
    # our column (x, row) of height h is model x, z=row, y=0..h-1
    for row, line in enumerate(s.heights.tolist()):
        for x, h in enumerate(line):
            assert matrix[x, :, row].tolist() == [True] * h + [False] * (3 - h)
