"""Hypothesis on the mesh, Minecraft and binvox readers (derandomized in CI, see conftest.py):
damaged files give located input errors and never anything else; random valid files give the
structure an independent computation expects."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from nbt_bytes import (
    BYTE_ARRAY,
    COMPOUND,
    INT,
    SHORT,
    byte_array,
    compound,
    entry,
    gz,
    int_,
    short,
    varints,
)
from nbt_bytes import root as nbt_root

from termesc.errors import CODES, InputError, UsageError
from termesc.formats import BY_NAME, load_bytes, read_bytes, save
from termesc.formats.options import ReadOptions
from termesc.formats.voxelize import box_triangles
from termesc.structure import Structure

SAMPLES = Path(__file__).resolve().parent.parent / "samples"
NEW_FORMATS = ("stl", "obj", "ply", "off", "gltf", "3mf", "schem", "litematic", "nbt", "binvox")
SEEDS = {"stl": "ridge.stl", "obj": "dais.obj", "ply": "mound.ply", "off": "wedge.off",
         "gltf": "hall.glb", "3mf": "steps.3mf", "schem": "tower.schem",
         "litematic": "hut.litematic", "nbt": "well.nbt", "binvox": "cone.binvox"}
OPTIONS = st.builds(ReadOptions, overhangs=st.sampled_from([None, "fill", "drop"]),
                    size=st.sampled_from([None, 3, 8]))

pytest.importorskip("trimesh")
pytest.importorskip("nbtlib")


def _read_or_refuse(data: bytes, name: str, fmt: str | None, options: ReadOptions) -> None:
    try:
        read_bytes(data, name, format=fmt, options=options)
    except (InputError, UsageError) as err:
        assert err.code in CODES
        assert err.render().startswith(name)


@settings(max_examples=150)
@given(st.sampled_from(NEW_FORMATS), st.integers(0, 1 << 20), st.binary(max_size=16),
       st.sampled_from(("cut", "replace", "insert", "flip")), st.booleans(), OPTIONS)
def test_damaged_new_format_files_give_input_errors_only(fmt: str, at: int, junk: bytes,
                                                         how: str, forced: bool,
                                                         options: ReadOptions) -> None:
    data = (SAMPLES / SEEDS[fmt]).read_bytes()
    at %= len(data) + 1
    if how == "cut":
        data = data[:at]
    elif how == "replace":
        data = data[:at] + junk + data[at + len(junk):]
    elif how == "insert":
        data = data[:at] + junk + data[at:]
    elif at < len(data):
        data = data[:at] + bytes([data[at] ^ 0xFF]) + data[at + 1:]
    _read_or_refuse(data, SEEDS[fmt], fmt if forced else None, options)


@settings(max_examples=100)
@given(st.sampled_from(NEW_FORMATS), st.binary(max_size=200))
def test_random_bytes_as_any_new_format(fmt: str, data: bytes) -> None:
    _read_or_refuse(data, f"random.{fmt}", fmt, ReadOptions())


# -- valid random files against an independent answer ---------------------------------------------
@st.composite
def column_grids(draw: st.DrawFn) -> np.ndarray:
    """Random occupancy [x][y][z] (y up), every column solid from the ground, connected."""
    w, d = draw(st.integers(1, 5)), draw(st.integers(1, 5))
    heights = np.array(draw(st.lists(st.integers(1, 4), min_size=w * d, max_size=w * d)))
    heights = heights.reshape(w, d)
    model = np.zeros((w, 4, d), dtype=bool)
    for x in range(w):
        for z in range(d):
            model[x, :heights[x, z], z] = True
    return model


@given(column_grids(), st.integers(0, 3))
def test_random_binvox_grids_read_as_their_columns(model: np.ndarray, pad: int) -> None:
    from test_formats_binvox import binvox_file

    padded = np.zeros(tuple(n + pad for n in model.shape), dtype=bool)
    padded[:model.shape[0], :model.shape[1], :model.shape[2]] = model
    s = load_bytes(binvox_file(padded), "r.binvox")
    # y up: our x is model x, our rows model z, heights the filled count of each column
    assert s.heights.tolist() == model.sum(axis=1).T.tolist()


@given(st.lists(st.tuples(st.integers(0, 4), st.integers(0, 4), st.integers(1, 3),
                          st.integers(1, 3), st.integers(1, 4)), min_size=1, max_size=5))
def test_random_stacks_of_boxes_read_as_their_tops(boxes: list[tuple[int, ...]]) -> None:
    # boxes stand on the ground (z from 0): the top view is the tallest box over each cell
    tops = np.zeros((8, 8), dtype=int)
    for x, y, w, d, h in boxes:
        tops[y:y + d, x:x + w] = np.maximum(tops[y:y + d, x:x + w], h)
    triangles = np.concatenate([box_triangles((x, y, 0), (x + w, y + d, h))
                                for x, y, w, d, h in boxes])
    stl = _stl(triangles)
    footprint = tops > 0
    rows, cols = np.flatnonzero(footprint.any(axis=1)), np.flatnonzero(footprint.any(axis=0))
    expected = tops[rows[0]:rows[-1] + 1, cols[0]:cols[-1] + 1][::-1]  # north up the page
    try:
        s = load_bytes(stl, "boxes.stl", options=ReadOptions(pitch=1.0))
    except InputError as err:  # boxes side by side can leave the footprint in pieces
        assert err.code == "E202"
        return
    assert s.heights.tolist() == expected.tolist()


def _stl(triangles: np.ndarray) -> bytes:
    import struct

    out = bytearray(b"\0" * 80) + struct.pack("<I", len(triangles))
    for t in triangles.astype("<f4"):
        out += b"\0" * 12 + t.tobytes() + b"\0\0"
    return bytes(out)


@given(st.integers(1, 4), st.integers(1, 4), st.integers(1, 4), st.data())
def test_random_sponge_schematics_agree_with_their_palette(w: int, h: int, length: int,
                                                           data: st.DataObject) -> None:
    states = ["minecraft:air", "minecraft:stone", "minecraft:scaffolding", "minecraft:cave_air"]
    cells = data.draw(st.lists(st.integers(0, 4), min_size=w * h * length,
                               max_size=w * h * length))
    palette = compound(*(entry(INT, s, int_(i)) for i, s in enumerate(states)))
    blocks = compound(entry(COMPOUND, "Palette", palette),
                      entry(BYTE_ARRAY, "Data", byte_array(varints(cells))))
    body = compound(entry(INT, "Version", int_(3)), entry(SHORT, "Width", short(w)),
                    entry(SHORT, "Height", short(h)), entry(SHORT, "Length", short(length)),
                    entry(COMPOUND, "Blocks", blocks))
    file = gz(nbt_root(compound(entry(COMPOUND, "Schematic", body))))
    grid = np.array(cells).reshape(h, length, w)  # [y][z][x]
    try:
        loaded = read_bytes(file, "r.schem", options=ReadOptions(overhangs="fill"))
    except InputError as err:
        if (grid == 4).any():
            assert err.code == "E317"  # a palette index beyond the palette
        elif not np.isin(grid, (1, 2)).any():
            assert err.code == "E201"
        else:
            assert err.code in ("E202", "E206")  # pieces, or stone on scaffolding
        return
    assert not (grid == 4).any()
    solid = np.isin(grid, (1, 2))
    layers = np.flatnonzero(solid.any(axis=(1, 2)))
    top = np.where(solid.any(axis=0), h - np.argmax(solid[::-1], axis=0), 0) - layers[0]
    top = np.maximum(top, 0)
    s = loaded.structure
    total = s.heights + (s.temporary if s.temporary is not None else 0)
    assert total.tolist() == top.tolist()


@given(st.lists(st.lists(st.integers(0, 5), min_size=3, max_size=3), min_size=2, max_size=4))
def test_structures_round_trip_through_schem(tmp_path_factory: pytest.TempPathFactory,
                                             rows: list[list[int]]) -> None:
    heights = np.array(rows)
    heights[0, 0] = max(heights[0, 0], 1)
    keep = set(Structure(heights=heights).components[0])
    for y in range(heights.shape[0]):
        for x in range(heights.shape[1]):
            if (x, y) not in keep:
                heights[y, x] = 0
    temporary = np.where(heights > 0, heights % 2, 0)
    s = Structure(heights=heights, temporary=temporary, name="r")
    path = tmp_path_factory.mktemp("schem") / "r.schem"
    save(s, path)
    back = BY_NAME["schem"].read(path.read_bytes(), str(path))
    assert back.heights.tolist() == s.heights.tolist()
    assert (back.temporary if back.temporary is not None else np.zeros_like(heights)
            ).tolist() == temporary.tolist()
