"""Property: a random structure written in any format is sniffed and read back identical."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from termesc.errors import CODES, InputError
from termesc.formats import BY_NAME, detect_bytes, structure_from
from termesc.structure import Structure

TEXT_FORMATS = ("hmap", "csv", "yaml", "json", "layers")
BINARY_FORMATS = ("npy", "vox")
KEEPS_ENTRY = {"hmap", "csv", "yaml", "json"}
KEEPS_NAME = {"hmap", "csv", "yaml", "json", "layers"}

NAME_CHARS = "abcxyzABZ0189 _-.#:'\\\"é"
# Descriptions may hold any printable ASCII, '#' and ':' included; blanks collapse to one.
DESCRIPTION_CHARS = "".join(chr(c) for c in range(32, 127))
NAMES = st.text(NAME_CHARS, min_size=1, max_size=12).map(str.strip).filter(bool)
DESCRIPTIONS = st.text(DESCRIPTION_CHARS, max_size=30).map(lambda t: " ".join(t.split()))


@st.composite
def structures(draw: st.DrawFn) -> Structure:
    """A connected random height map, sometimes with temporary blocks and a fixed entry."""
    width = draw(st.integers(1, 7))
    depth = draw(st.integers(1, 6))
    cells = st.lists(st.integers(0, 6), min_size=width, max_size=width)
    heights = np.array(draw(st.lists(cells, min_size=depth, max_size=depth)), dtype=np.int64)
    heights.flat[draw(st.integers(0, width * depth - 1))] = draw(st.integers(1, 6))
    # Keep the largest component so the footprint is connected.
    largest = set(Structure(heights=heights).components[0])
    for y in range(depth):
        for x in range(width):
            if (x, y) not in largest:
                heights[y, x] = 0
    temporary = None
    if draw(st.booleans()):
        extra = np.array(draw(st.lists(st.lists(st.integers(0, 3), min_size=width,
                                                max_size=width),
                                       min_size=depth, max_size=depth)), dtype=np.int64)
        temporary = np.where(heights > 0, extra, 0)
    s = Structure(heights=heights, temporary=temporary)
    entry = None
    if s.entry_candidates and draw(st.booleans()):
        entry = draw(st.sampled_from(sorted(s.entry_candidates)))
    return Structure(heights=heights, temporary=temporary, entry=entry, name=draw(NAMES),
                     description=draw(DESCRIPTIONS))


@given(structures())
def test_every_writer_round_trips(s: Structure) -> None:
    for fmt in TEXT_FORMATS + BINARY_FORMATS:
        write = BY_NAME[fmt].write
        assert write is not None
        data = write(s)
        found = detect_bytes(data, "noextension")
        # A one-column CSV has no separator and reads as the same height map in hmap.
        assert found == fmt or (fmt == "csv" and found == "hmap" and s.width == 1), found
        back = structure_from(BY_NAME[found].read(data, "noextension"), "noextension")
        back.validate()
        assert np.array_equal(back.heights, s.heights), fmt
        assert (back.temporary is None) == (s.temporary is None), fmt
        if s.temporary is not None:
            assert back.temporary is not None and np.array_equal(back.temporary, s.temporary)
        assert back.entry == (s.entry if fmt in KEEPS_ENTRY else None), fmt
        if fmt in KEEPS_NAME:
            assert (back.name, back.description) == (s.name, s.description), fmt
        assert back.heights.dtype == np.int64


SEEDS = sorted(
    p for p in (Path(__file__).resolve().parent.parent / "samples").iterdir()
    if p.is_file() and p.suffix not in (".py", ".md")
)


@given(st.sampled_from(SEEDS), st.integers(0, 10_000), st.binary(max_size=8),
       st.sampled_from(("cut", "replace", "insert")), st.sampled_from((None, *BY_NAME)))
def test_damaged_files_give_input_errors_only(seed: Path, at: int, junk: bytes, how: str,
                                              forced: str | None) -> None:
    """Whatever the damage, a reader answers with a Structure or an InputError, never a crash."""
    data = seed.read_bytes()
    at %= len(data) + 1
    if how == "cut":
        data = data[:at]
    elif how == "replace":
        data = data[:at] + junk + data[at + len(junk):]
    else:
        data = data[:at] + junk + data[at:]
    try:
        fmt = forced or detect_bytes(data, seed.name)
        structure_from(BY_NAME[fmt].read(data, seed.name), seed.name).validate()
    except InputError as err:
        assert err.code in CODES
        assert err.render().startswith(seed.name)
