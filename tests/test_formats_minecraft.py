"""Minecraft files written byte by byte here (not with nbtlib, which termesc reads with), read
by termesc: Sponge v1-v3, Litematica, structure files; malformed ones; the .schem writer."""

from __future__ import annotations

import json
import tracemalloc
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner
from nbt_bytes import (
    BYTE_ARRAY,
    COMPOUND,
    END,
    INT,
    INT_ARRAY,
    LIST,
    LONG_ARRAY,
    SHORT,
    STRING,
    byte_array,
    compound,
    decode,
    entry,
    gz,
    int_,
    int_array,
    list_of,
    long_array,
    pack_longs,
    root,
    short,
    text,
    varints,
)

from termesc.cli import main
from termesc.errors import InputError
from termesc.formats import detect_bytes, load_bytes, read_bytes
from termesc.formats import nbt as nbt_module
from termesc.formats.options import ReadOptions

pytest.importorskip("nbtlib")

Block = tuple[int, int, int]  # Minecraft (x, y, z)

#: A design in Minecraft coordinates: a 3 x 3 x 2 (x, y, z) box of blocks; column (x=2, z=0)
#: is 3 high with scaffolding on top, column (x=0, z=1) is empty.
DESIGN: dict[Block, str] = {}
for _x in range(3):
    for _z in range(2):
        if (_x, _z) == (0, 1):
            continue
        DESIGN[(_x, 0, _z)] = "minecraft:stone"
DESIGN[(1, 1, 0)] = "minecraft:oak_planks[axis=y]"
DESIGN[(2, 1, 0)] = "minecraft:dirt"
DESIGN[(2, 2, 0)] = "minecraft:scaffolding[bottom=false,distance=0,waterlogged=false]"
#: Our top view of DESIGN: rows are Minecraft z; permanent heights, temporary blocks on top.
HEIGHTS = [[1, 2, 2], [0, 1, 1]]
TEMPORARY = [[0, 0, 1], [0, 0, 0]]


def grid_of(blocks: dict[Block, str], size: Block, air: str = "minecraft:air"
            ) -> tuple[list[str], list[int]]:
    """A palette and the palette index of every position, in Sponge order x + z*W + y*W*L."""
    w, h, length = size
    palette = [air, *sorted(set(blocks.values()))]
    cells = [palette.index(blocks.get((x, y, z), air))
             for y in range(h) for z in range(length) for x in range(w)]
    return palette, cells


def sponge(version: int, blocks: dict[Block, str], size: Block, *, name: str = "design",
           palette_order: list[str] | None = None, cells: list[int] | None = None,
           width_tag: int = SHORT) -> bytes:
    w, h, length = size
    palette, cell_list = grid_of(blocks, size)
    if palette_order is not None:
        palette = palette_order
    if cells is None:
        cells = cell_list
    palette_body = compound(*(entry(INT, state, int_(i)) for i, state in enumerate(palette)))
    dims = [entry(width_tag, "Width", short(w) if width_tag == SHORT else int_(w)),
            entry(SHORT, "Height", short(h)), entry(SHORT, "Length", short(length)),
            entry(INT_ARRAY, "Offset", int_array([0, 0, 0]))]
    meta = entry(COMPOUND, "Metadata", compound(entry(STRING, "Name", text(name))))
    data = byte_array(varints(cells))
    if version == 3:
        blocks_body = compound(entry(COMPOUND, "Palette", palette_body),
                               entry(BYTE_ARRAY, "Data", data))
        body = compound(entry(INT, "Version", int_(3)), entry(INT, "DataVersion", int_(3465)),
                        meta, *dims, entry(COMPOUND, "Blocks", blocks_body))
        return gz(root(compound(entry(COMPOUND, "Schematic", body))))
    fields = [entry(INT, "Version", int_(version)), *dims,
              entry(INT, "PaletteMax", int_(len(palette))),
              entry(COMPOUND, "Palette", palette_body), entry(BYTE_ARRAY, "BlockData", data)]
    if version == 2:
        fields += [entry(INT, "DataVersion", int_(2586)), meta]
    return gz(root(compound(*fields), name="Schematic"))


def vector(v: Block) -> bytes:
    return compound(entry(INT, "x", int_(v[0])), entry(INT, "y", int_(v[1])),
                    entry(INT, "z", int_(v[2])))


def palette_list(states: list[str]) -> bytes:
    items = []
    for state in states:
        block, _, props = state.partition("[")
        fields = [entry(STRING, "Name", text(block))]
        if props:
            pairs = [p.split("=") for p in props.rstrip("]").split(",")]
            fields.append(entry(COMPOUND, "Properties",
                                compound(*(entry(STRING, k, text(v)) for k, v in pairs))))
        items.append(compound(*fields))
    return list_of(COMPOUND, items)


def region(position: Block, size: Block, blocks: dict[Block, str], *,
           short_by: int = 0, extra_palette: int = 0, longs: list[int] | None = None) -> bytes:
    """A Litematica region; ``blocks`` relative to its minimum corner (or ``longs`` as given)."""
    sx, sy, sz = (abs(v) for v in size)
    palette = ["minecraft:air", *sorted(set(blocks.values()))]
    palette += [f"minecraft:filler_{i}" for i in range(extra_palette)]
    if longs is None:
        cells = [palette.index(blocks.get((x, y, z), "minecraft:air"))
                 for y in range(sy) for z in range(sz) for x in range(sx)]
        longs = pack_longs(cells, max(2, (len(palette) - 1).bit_length()))
    return compound(entry(COMPOUND, "Position", vector(position)),
                    entry(COMPOUND, "Size", vector(size)),
                    entry(LIST, "BlockStatePalette", palette_list(palette)),
                    entry(LONG_ARRAY, "BlockStates", long_array(longs[:len(longs) - short_by])),
                    entry(LIST, "Entities", list_of(END, [])))


def litematic(regions: dict[str, bytes], name: str = "lite") -> bytes:
    meta = compound(entry(STRING, "Name", text(name)),
                    entry(STRING, "Description", text("made byte by byte")))
    return gz(root(compound(entry(INT, "Version", int_(6)),
                            entry(INT, "MinecraftDataVersion", int_(3465)),
                            entry(COMPOUND, "Metadata", meta),
                            entry(COMPOUND, "Regions",
                                  compound(*(entry(COMPOUND, k, v) for k, v in
                                             regions.items()))))))


def structure(blocks: dict[Block, str], size: list[int], *, palettes: bool = False,
              listed_air: bool = True, state_shift: int = 0) -> bytes:
    states = ["minecraft:air", *sorted(set(blocks.values()))]
    w, h, length = (max(v, 1) for v in size)
    positions = ([(x, y, z) for y in range(h) for z in range(length) for x in range(w)]
                 if listed_air else sorted(blocks))
    entries = [compound(entry(LIST, "pos", list_of(INT, [int_(x), int_(y), int_(z)])),
                        entry(INT, "state", int_(states.index(blocks.get(
                            (x, y, z), "minecraft:air")) + state_shift)))
               for x, y, z in positions]
    palette = (entry(LIST, "palettes", list_of(LIST, [palette_list(states)])) if palettes
               else entry(LIST, "palette", palette_list(states)))
    return gz(root(compound(entry(INT, "DataVersion", int_(3465)),
                            entry(LIST, "size", list_of(INT, [int_(v) for v in size])),
                            palette, entry(LIST, "blocks", list_of(COMPOUND, entries)),
                            entry(LIST, "entities", list_of(END, [])))))


def _temporary(s: object) -> list[list[int]]:
    t = s.temporary  # type: ignore[attr-defined]
    return np.zeros_like(s.heights).tolist() if t is None else t.tolist()  # type: ignore[attr-defined]


# -- reading the layouts --------------------------------------------------------------------------
@pytest.mark.parametrize("version", [1, 2, 3])
def test_sponge_schematics_of_every_version(version: int) -> None:
    data = sponge(version, DESIGN, (3, 3, 2))
    assert detect_bytes(data, "noext") == "schem"
    loaded = read_bytes(data, "d.schem")
    s = loaded.structure
    assert s.heights.tolist() == HEIGHTS
    assert _temporary(s) == TEMPORARY
    assert loaded.reading["layout"] == f"Sponge schematic v{version}"
    assert s.name == ("design" if version > 1 else "d")


def test_palettes_beyond_127_entries_use_multi_byte_varints() -> None:
    blocks = {(x, 0, 0): f"minecraft:block_{x}" for x in range(200)}
    palette = ["minecraft:air"] + [f"minecraft:block_{x}" for x in range(200)]
    data = sponge(3, blocks, (200, 1, 1), palette_order=palette,
                  cells=[x + 1 for x in range(200)])
    assert load_bytes(data, "wide.schem").heights.tolist() == [[1] * 200]


def test_every_air_is_empty_and_everything_else_is_a_block() -> None:
    blocks = {(0, 0, 0): "minecraft:cave_air", (1, 0, 0): "minecraft:void_air",
              (2, 0, 0): "minecraft:structure_void", (3, 0, 0): "minecraft:water[level=0]",
              (4, 0, 0): "minecraft:poppy", (5, 0, 0): "stone"}
    s = load_bytes(sponge(3, blocks, (6, 1, 1)), "a.schem")
    assert s.heights.tolist() == [[0, 0, 0, 1, 1, 1]]


def test_the_temporary_block_can_be_chosen() -> None:
    blocks = {(0, 0, 0): "minecraft:stone", (0, 1, 0): "minecraft:glass",
              (1, 0, 0): "minecraft:scaffolding"}
    data = sponge(3, blocks, (2, 2, 1))
    default = load_bytes(data, "a.schem")
    assert default.heights.tolist() == [[2, 0]] and _temporary(default) == [[0, 1]]
    for chosen in ("minecraft:glass", "glass", "GLASS"):
        s = load_bytes(data, "a.schem", options=ReadOptions(temporary_block=chosen))
        assert s.heights.tolist() == [[1, 1]] and _temporary(s) == [[1, 0]]


def test_empty_layers_below_are_removed_and_overhangs_are_errors() -> None:
    floating = {(0, 2, 0): "minecraft:stone", (1, 2, 0): "minecraft:stone"}
    loaded = read_bytes(sponge(3, floating, (2, 4, 1)), "f.schem")
    assert loaded.structure.heights.tolist() == [[1, 1]]
    assert loaded.reading["empty_layers_below"] == 2
    # on a floor, two pillars under a lintel: the middle column is empty at y=1
    bridge = {(x, y, 0): "minecraft:stone" for x in range(3) for y in range(3)
              if (x, y) != (1, 1)}
    data = sponge(3, bridge, (3, 3, 1))
    with pytest.raises(InputError) as err:
        load_bytes(data, "b.schem")
    assert err.value.code == "E203" and "Minecraft x=1, y=2, z=0" in err.value.message
    assert err.value.location.where == "voxel(1,0,2)"
    fill = load_bytes(data, "b.schem", options=ReadOptions(overhangs="fill"))
    assert fill.heights.tolist() == [[3, 3, 3]]
    drop = load_bytes(data, "b.schem", options=ReadOptions(overhangs="drop"))
    assert drop.heights.tolist() == [[3, 1, 3]]


def test_litematica_reads_every_region_negative_sizes_included() -> None:
    floor = {(x, 0, z): "minecraft:stone" for x in range(5) for z in range(3)}
    # 5 palette entries: 3 bits an entry, so entries span two longs
    roof = {(x, 0, z): "minecraft:oak_planks" for x in range(3) for z in range(2)}
    data = litematic({"floor": region((0, 0, 0), (5, 1, 3), floor, extra_palette=3),
                      "roof": region((3, 1, 2), (-3, 1, -2), roof)})
    assert detect_bytes(data, "noext") == "litematic"
    loaded = read_bytes(data, "l.litematic")
    assert loaded.structure.heights.tolist() == [[1, 1, 1, 1, 1], [1, 2, 2, 2, 1],
                                                 [1, 2, 2, 2, 1]]
    assert loaded.structure.name == "lite"
    assert loaded.structure.description == "made byte by byte"
    assert set(loaded.reading["regions"]) == {"floor", "roof"}  # type: ignore[arg-type]


def test_a_litematica_preview_image_before_the_regions_does_not_hide_them() -> None:
    floor = {(x, 0, z): "minecraft:stone" for x in range(2) for z in range(2)}
    preview = entry(COMPOUND, "Metadata", compound(
        entry(INT_ARRAY, "PreviewImageData", int_array(list(range(140 * 140))))))
    data = gz(root(compound(entry(INT, "Version", int_(6)), preview,
                            entry(COMPOUND, "Regions",
                                  compound(entry(COMPOUND, "r",
                                                 region((0, 0, 0), (2, 1, 2), floor)))))))
    assert detect_bytes(data, "noext") == "litematic"
    assert load_bytes(data, "noext").heights.tolist() == [[1, 1], [1, 1]]


def test_litematica_packing_across_long_boundaries() -> None:
    # 7 states (3 bits): 64 is no multiple of 3, so entries 21, 42... straddle two longs
    states = [f"minecraft:b{i}" for i in range(6)]
    blocks = {(x, 0, 0): states[x % 6] for x in range(50)}
    blocks.update({(x, 1, 0): states[(x + 1) % 6] for x in range(50) if x % 7})
    data = litematic({"row": region((0, 0, 0), (50, 2, 1), blocks)})
    heights = load_bytes(data, "r.litematic").heights.tolist()
    assert heights == [[1 if x % 7 == 0 else 2 for x in range(50)]]


@pytest.mark.parametrize("palettes", [False, True])
def test_structure_files(palettes: bool) -> None:
    data = structure(DESIGN, [3, 3, 2], palettes=palettes)
    assert detect_bytes(data, "noext") == "nbt"
    s = load_bytes(data, "d.nbt")
    assert s.heights.tolist() == HEIGHTS
    assert _temporary(s) == TEMPORARY
    sparse = load_bytes(structure(DESIGN, [3, 3, 2], listed_air=False), "d.nbt")
    assert sparse == s


# -- malformed files ------------------------------------------------------------------------------
def _error(data: bytes, name: str, **options: object) -> InputError:
    with pytest.raises(InputError) as err:
        load_bytes(data, name, options=ReadOptions(**options))  # type: ignore[arg-type]
    assert err.value.render().startswith(name)
    return err.value


def test_truncated_gzip() -> None:
    data = sponge(3, DESIGN, (3, 3, 2))
    for cut in (len(data) // 2, len(data) - 4, 12):
        assert _error(data[:cut], "cut.schem").code == "E303"


def test_corrupt_gzip_and_not_nbt_at_all() -> None:
    data = bytearray(sponge(3, DESIGN, (3, 3, 2)))
    data[20] ^= 0xFF
    assert _error(bytes(data), "bad.schem").code in ("E315", "E303")
    assert _error(b"\x08\x00\x00hello", "str.nbt").code == "E315"


def test_wrong_tag_types_name_the_field() -> None:
    err = _error(sponge(3, DESIGN, (3, 3, 2), width_tag=INT), "w.schem")
    assert err.code == "E316" and err.location.where == "nbt(Schematic.Width)"
    assert "must be Short, not Int" in err.message
    no_palette = gz(root(compound(entry(COMPOUND, "Schematic", compound(
        entry(INT, "Version", int_(3)), entry(SHORT, "Width", short(1)),
        entry(SHORT, "Height", short(1)), entry(SHORT, "Length", short(1)),
        entry(COMPOUND, "Blocks", compound(entry(BYTE_ARRAY, "Data", byte_array([0])))))))))
    err = _error(no_palette, "p.schem")
    assert err.code == "E316" and "Schematic.Blocks.Palette" in err.message
    names = gz(root(compound(entry(LIST, "size", list_of(STRING, [text("3")])),
                             entry(LIST, "palette", list_of(END, [])),
                             entry(LIST, "blocks", list_of(END, [])))))
    err = _error(names, "s.nbt")
    assert err.code == "E316" and "size must be a List of Int" in err.message


def test_palette_index_out_of_range() -> None:
    palette, cells = grid_of(DESIGN, (3, 3, 2))
    cells[4] = len(palette) + 5
    err = _error(sponge(3, DESIGN, (3, 3, 2), cells=cells), "i.schem")
    assert err.code == "E317" and "refers to palette entry" in err.message
    assert "Minecraft (x=1, y=0, z=1)" in err.message
    err = _error(structure(DESIGN, [3, 3, 2], state_shift=7), "i.nbt")
    assert err.code == "E317"
    blocks = {(x, 0, 0): "minecraft:stone" for x in range(4)}
    reg = region((0, 0, 0), (4, 1, 1), blocks)
    # palette of 2 entries (2 bits): write index 3 into the first block
    reg = reg.replace(long_array(pack_longs([1, 1, 1, 1], 2)),
                      long_array(pack_longs([3, 1, 1, 1], 2)))
    assert _error(litematic({"r": reg}), "i.litematic").code == "E317"


def test_negative_and_zero_sizes() -> None:
    assert _error(structure(DESIGN, [-3, 3, 2]), "n.nbt").code == "E318"
    assert _error(structure(DESIGN, [3, 0, 2]), "z.nbt").code == "E318"
    zero = region((0, 0, 0), (0, 1, 1), {})
    assert _error(litematic({"r": zero}), "z.litematic").code == "E318"
    # Sponge sides are unsigned shorts: -1 is 65535, far beyond the 4096 limit
    err = _error(sponge(3, DESIGN, (-1, 3, 2)), "n.schem")
    assert err.code == "E313" and "65535" in err.message


def test_sizes_of_2_to_the_31_are_refused_before_anything_is_allocated() -> None:
    tracemalloc.start()
    try:
        assert _error(structure(DESIGN, [2 ** 31 - 1, 1, 1], listed_air=False),
                      "huge.nbt").code == "E313"
        big = region((0, 0, 0), (2 ** 31 - 1, 2 ** 31 - 1, 1), {}, longs=[0, 0])
        assert _error(litematic({"r": big}), "huge.litematic").code == "E313"
        # a byte array that claims 2**31 - 1 bytes and holds 3
        claim = gz(root(compound(entry(COMPOUND, "Schematic", compound(
            entry(INT, "Version", int_(3)),
            entry(BYTE_ARRAY, "Data", byte_array([1, 2, 3], declared=2 ** 31 - 1)))))))
        assert _error(claim, "claim.schem").code == "E303"
        # a list of 2**31 - 1 End tags costs no bytes at all: refused, not iterated
        ends = gz(root(compound(entry(COMPOUND, "Schematic", compound()),
                                entry(LIST, "x", list_of(END, [], declared=2 ** 31 - 1)))))
        assert _error(ends, "ends.schem").code == "E315"
        ints = gz(root(compound(entry(LIST, "Regions", list_of(INT, [], declared=2 ** 31 - 1)))))
        assert _error(ints, "ints.litematic").code == "E303"
        # Width x Height x Length at the voxel limit, backed by three bytes
        thin = gz(root(compound(entry(COMPOUND, "Schematic", compound(
            entry(INT, "Version", int_(3)), entry(SHORT, "Width", short(4096)),
            entry(SHORT, "Height", short(8)), entry(SHORT, "Length", short(4096)),
            entry(COMPOUND, "Blocks", compound(
                entry(COMPOUND, "Palette", compound(entry(INT, "minecraft:air", int_(0)))),
                entry(BYTE_ARRAY, "Data", byte_array([0, 0, 0])))))))))
        assert _error(thin, "thin.schem").code == "E318"
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert peak < 16 << 20  # not one of these built a grid of its declared size


def test_negative_lengths_unknown_tags_and_deep_nesting() -> None:
    negative = gz(root(compound(entry(BYTE_ARRAY, "Data", int_(-5) + b"abcdef"))))
    err = _error(negative, "neg.schem")
    assert err.code == "E315" and "negative length" in err.message
    assert err.location.where is not None and err.location.where.startswith("byte(")
    unknown = gz(root(compound(bytes([42]) + text("x"))))
    assert _error(unknown, "tag.schem").code == "E315"
    deep = b"".join(bytes([LIST]) + int_(1) for _ in range(600))
    nested = gz(root(compound(entry(LIST, "Schematic", deep[5:] + bytes([END]) + int_(0)))))
    err = _error(nested, "deep.schem")
    assert err.code == "E315" and "deeper than 512" in err.message


def test_a_gzip_bomb_stops_at_the_limit(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(nbt_module, "MAX_UNPACKED_BYTES", 10_000)
    padding = entry(BYTE_ARRAY, "pad", byte_array(bytes(50_000)))
    bomb = gz(root(compound(entry(COMPOUND, "Schematic", compound()), padding)))
    assert _error(bomb, "bomb.schem").code == "E320"


def test_data_that_does_not_match_the_sizes() -> None:
    _palette, cells = grid_of(DESIGN, (3, 3, 2))
    err = _error(sponge(3, DESIGN, (3, 3, 2), cells=cells[:-1]), "short.schem")
    assert err.code == "E318" and "holds 17 block(s)" in err.message
    over = varints([0]) + bytes([0x80, 0x80, 0x80, 0x80, 0x80, 0x01])
    bad = gz(root(compound(entry(COMPOUND, "Schematic", compound(
        entry(INT, "Version", int_(3)), entry(SHORT, "Width", short(2)),
        entry(SHORT, "Height", short(1)), entry(SHORT, "Length", short(1)),
        entry(COMPOUND, "Blocks", compound(
            entry(COMPOUND, "Palette", compound(entry(INT, "minecraft:air", int_(0)))),
            entry(BYTE_ARRAY, "Data", byte_array(over)))))))))
    assert _error(bad, "varint.schem").code == "E315"
    blocks = {(x, 0, 0): "minecraft:stone" for x in range(40)}
    short_longs = region((0, 0, 0), (40, 1, 1), blocks, short_by=1)
    assert _error(litematic({"r": short_longs}), "s.litematic").code == "E318"
    moved = gz(root(compound(
        entry(LIST, "size", list_of(INT, [int_(1), int_(1), int_(1)])),
        entry(LIST, "palette", palette_list(["minecraft:stone"])),
        entry(LIST, "blocks", list_of(COMPOUND, [compound(
            entry(LIST, "pos", list_of(INT, [int_(5), int_(0), int_(0)])),
            entry(INT, "state", int_(0)))])))))
    assert _error(moved, "o.nbt").code == "E318"


def test_unsupported_layouts() -> None:
    legacy = gz(root(compound(entry(SHORT, "Width", short(1)), entry(SHORT, "Height", short(1)),
                              entry(SHORT, "Length", short(1)),
                              entry(STRING, "Materials", text("Alpha")),
                              entry(BYTE_ARRAY, "Blocks", byte_array([1]))), "Schematic"))
    err = _error(legacy, "old.schem")
    assert err.code == "E319" and "legacy MCEdit" in err.message
    assert _error(gz(root(compound(entry(INT, "Level", int_(1))))), "w.nbt").code == "E319"
    v4 = gz(root(compound(entry(COMPOUND, "Schematic", compound(
        entry(INT, "Version", int_(4)))))))
    assert _error(v4, "v4.schem").code == "E319"


# -- the writer -------------------------------------------------------------------------------
def test_the_schem_writer_writes_sponge_v3_as_the_specification_lays_it_out() -> None:
    data = load_bytes(sponge(3, DESIGN, (3, 3, 2)), "d.schem")
    from termesc.formats.minecraft import write_schem

    name, doc = decode(write_schem(data))
    assert name == "" and set(doc) == {"Schematic"}
    schem = doc["Schematic"]
    assert schem["Version"] == 3 and (schem["Width"], schem["Height"], schem["Length"]) == (
        3, 3, 2)
    palette = schem["Blocks"]["Palette"]
    assert palette["minecraft:air"] == 0
    back = {v: k for k, v in palette.items()}
    cells = schem["Blocks"]["Data"]
    seen = {(i % 3, i // 6, (i // 3) % 2): back[c] for i, c in enumerate(cells)
            if back[c] != "minecraft:air"}
    assert set(seen) == set(DESIGN)
    assert [p for p, b in seen.items() if b == "minecraft:scaffolding"] == [(2, 2, 0)]


@pytest.mark.parametrize("maker", ["schem", "litematic", "nbt"])
def test_convert_to_schem_keeps_every_block(tmp_path: Path, maker: str) -> None:
    source = tmp_path / f"design.{maker}"
    source.write_bytes({"schem": sponge(2, DESIGN, (3, 3, 2)),
                        "litematic": litematic({"all": region((0, 0, 0), (3, 3, 2), DESIGN)}),
                        "nbt": structure(DESIGN, [3, 3, 2])}[maker])
    out = tmp_path / "out.schem"
    runner = CliRunner()
    result = runner.invoke(main, ["convert", str(source), str(out)])
    assert result.exit_code == 0, result.output
    _, doc = decode(out.read_bytes())
    schem = doc["Schematic"]
    back = {v: k for k, v in schem["Blocks"]["Palette"].items()}
    w, length = schem["Width"], schem["Length"]
    written = {(i % w, i // (w * length), (i // w) % length): back[c]
               for i, c in enumerate(schem["Blocks"]["Data"]) if back[c] != "minecraft:air"}
    assert set(written) == set(DESIGN)  # every block, at its place
    temporary = {p for p, b in DESIGN.items() if b.startswith("minecraft:scaffolding")}
    assert {p for p, b in written.items() if b == "minecraft:scaffolding"} == temporary
    again = tmp_path / "again.schem"
    assert runner.invoke(main, ["convert", str(out), str(again)]).exit_code == 0
    assert again.read_bytes() == out.read_bytes()
    info = runner.invoke(main, ["info", str(source), "--json"])
    assert json.loads(info.stdout)["reading"]["blocks_in_file"] == len(DESIGN)
    compiled = runner.invoke(main, ["compile", str(source), "-o", str(tmp_path / "d.json")])
    assert compiled.exit_code in (0, 1), compiled.output
