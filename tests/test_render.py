"""Pictures of structures and structpaths: sizes, arrows, marks, numbers, iso view, CLI."""

from __future__ import annotations

import json
import time
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from click.testing import CliRunner
from hypothesis import given, settings
from hypothesis import strategies as st
from PIL import Image

from termesc.cli import main
from termesc.errors import InputError, UsageError
from termesc.render import colours, render
from termesc.render.iso import iso_size, size_of
from termesc.render.model import picture_input
from termesc.render.scene import ARROWS_MIN_CELL_PX, default_cell_px
from termesc.structure import Structure

SVG = "{http://www.w3.org/2000/svg}"
LEGEND_PX = 76
MIN_WIDTH_PX = 400


def expected_top_size(width: int, depth: int, cell_px: int) -> tuple[int, int]:
    """The documented layout: one cell of margin around the grid, a legend band below."""
    return (max((width + 2) * cell_px, MIN_WIDTH_PX), (depth + 2) * cell_px + LEGEND_PX)


# A 3x3 ring: the entry (0, 0) splits east and south, the branches merge at the exit (2, 1).
RING: dict[str, Any] = {
    "format": "termesc.structpath",
    "format_version": "1.0",
    "structure": {"name": "ring", "width": 3, "depth": 3,
                  "heights": [[1, 1, 1], [1, 0, 1], [2, 2, 1]]},
    "kind": "graph",
    "entry": [0, 0],
    "exits": [[2, 1]],
    "edges": [[[0, 0], [1, 0]], [[0, 0], [0, 1]], [[1, 0], [2, 0]], [[0, 1], [0, 2]],
              [[0, 2], [1, 2]], [[1, 2], [2, 2]], [[2, 0], [2, 1]], [[2, 2], [2, 1]]],
}


def svg_root(path: Path) -> ET.Element:
    return ET.parse(path).getroot()


def by_class(root: ET.Element, cls: str) -> list[ET.Element]:
    return [e for e in root.iter() if cls in (e.get("class") or "").split()]


def test_ring_svg_has_one_arrow_per_edge_and_marks_split_and_merge(tmp_path: Path) -> None:
    out = tmp_path / "ring.svg"
    render(RING, str(out))
    root = svg_root(out)
    assert len(by_class(root, "edge")) == len(RING["edges"])
    sites = by_class(root, "site")
    assert len(sites) == 8
    splits, merges = by_class(root, "split"), by_class(root, "merge")
    assert len(splits) == 1 and splits[0].get("stroke") == colours.SPLIT
    assert len(merges) == 1 and merges[0].get("stroke") == colours.MERGE
    # the split frame sits in the entry cell (0, 0), the merge frame in the exit cell (2, 1)
    cell = default_cell_px(3, 3)
    site_x = {(int(float(s.get("x", 0))), int(float(s.get("y", 0)))) for s in sites}
    x0 = min(x for x, _ in site_x)
    y0 = min(y for _, y in site_x)
    sx, sy = float(splits[0].get("x", 0)), float(splits[0].get("y", 0))
    mx, my = float(merges[0].get("x", 0)), float(merges[0].get("y", 0))
    assert (int((sx - x0) // cell), int((sy - y0) // cell)) == (0, 0)
    assert (int((mx - x0) // cell), int((my - y0) // cell)) == (2, 1)
    assert len(by_class(root, "entry")) == 1
    assert len(by_class(root, "exit")) == 1


def test_ring_png_shows_split_green_and_merge_blue(tmp_path: Path) -> None:
    cell = 40
    out = tmp_path / "ring.png"
    render(RING, str(out), cell_px=cell)
    image = Image.open(out).convert("RGB")
    assert image.size == expected_top_size(3, 3, cell)
    ox = (image.size[0] - 5 * cell) // 2 + cell
    oy = cell

    def frame_pixels(site: tuple[int, int]) -> set[tuple[int, int, int]]:
        x, y = site
        # a strip just inside the cell's left edge, below the corner markers, where frames are
        xs = range(ox + x * cell + 2, ox + x * cell + 7)
        ys = range(oy + y * cell + cell // 3, oy + y * cell + 2 * cell // 3)
        return {image.getpixel((px, py)) for px in xs for py in ys}  # type: ignore[misc]

    assert colours.hex_to_rgb(colours.SPLIT) in frame_pixels((0, 0))
    assert colours.hex_to_rgb(colours.MERGE) in frame_pixels((2, 1))
    assert colours.hex_to_rgb(colours.SPLIT) not in frame_pixels((1, 1))
    assert colours.hex_to_rgb(colours.MERGE) not in frame_pixels((1, 0))


def test_structure_view_has_no_arrows(tmp_path: Path) -> None:
    s = Structure.from_rows([[1, 2, 1], [0, 1, 0]], name="bump")
    out = tmp_path / "bump.svg"
    render(s, str(out))
    root = svg_root(out)
    assert by_class(root, "edge") == []
    assert len(by_class(root, "site")) == 4
    assert sorted(t.text or "" for t in by_class(root, "num")) == ["1", "1", "1", "2"]


def test_numbers_at_small_size_and_none_at_100_by_100(tmp_path: Path) -> None:
    small = tmp_path / "small.svg"
    render(RING, str(small))
    assert len(by_class(svg_root(small), "num")) == 8
    rng = np.random.default_rng(5)
    big = Structure(heights=rng.integers(1, 6, size=(100, 100)), name="big")
    out = tmp_path / "big.svg"
    render(big, str(out))
    root = svg_root(out)
    assert by_class(root, "num") == []
    assert len(by_class(root, "site")) == 10_000
    cell = default_cell_px(100, 100)
    assert (int(root.get("width", 0)), int(root.get("height", 0))) == \
        expected_top_size(100, 100, cell)
    forced = tmp_path / "forced.svg"
    render(big, str(forced), show_numbers=True)
    assert len(by_class(svg_root(forced), "num")) == 10_000
    hidden = tmp_path / "hidden.svg"
    render(RING, str(hidden), show_numbers=False)
    assert by_class(svg_root(hidden), "num") == []


def test_arrows_thin_on_small_cells(tmp_path: Path) -> None:
    widths = {}
    for cell in (48, 6):
        out = tmp_path / f"ring{cell}.svg"
        render(RING, str(out), cell_px=cell)
        widths[cell] = float(by_class(svg_root(out), "edge")[0].get("stroke-width", 0))
    assert widths[6] < widths[48]


def test_temporary_blocks_are_hatched_and_counted(tmp_path: Path) -> None:
    s = Structure(heights=np.array([[1, 1, 3, 1]]), temporary=np.array([[0, 1, 0, 0]]))
    out = tmp_path / "temp.svg"
    render(s, str(out), cell_px=40)
    root = svg_root(out)
    assert len(by_class(root, "temporary")) == 1
    assert [t.text for t in by_class(root, "temp-count")] == ["t1"]
    legend = " ".join(t.text or "" for t in by_class(root, "legend"))
    assert "temporary (1)" in legend
    # the shade follows the target height: the hatched cell (1 + 1 = 2) differs from a 1
    fills = [r.get("fill") for r in by_class(root, "site")]
    assert fills[1] == colours.height_colour(2, 3) != fills[0]


@pytest.mark.parametrize("cell_px", [3, 17, 48])
def test_png_and_svg_sizes_follow_the_layout(tmp_path: Path, cell_px: int) -> None:
    s = Structure.from_rows([[1, 2, 3, 2, 1]] * 4)
    png, svg = tmp_path / "s.png", tmp_path / "s.svg"
    render(s, str(png), cell_px=cell_px)
    render(s, str(svg), cell_px=cell_px)
    with Image.open(png) as image:
        assert image.format == "PNG"
        assert image.size == expected_top_size(5, 4, cell_px)
    root = svg_root(svg)
    assert (int(root.get("width", 0)), int(root.get("height", 0))) == \
        expected_top_size(5, 4, cell_px)


def test_same_input_gives_the_same_bytes(tmp_path: Path) -> None:
    for ext in ("svg", "png"):
        a, b = tmp_path / f"a.{ext}", tmp_path / f"b.{ext}"
        render(RING, str(a))
        render(RING, str(b))
        assert a.read_bytes() == b.read_bytes()


def test_iso_view_of_a_tiny_structure(tmp_path: Path) -> None:
    s = Structure(heights=np.array([[1, 2], [1, 0]]), temporary=np.array([[0, 1], [0, 0]]))
    out = tmp_path / "iso.png"
    render(s, str(out), view="iso", cell_px=20)
    image = Image.open(out).convert("RGB")
    # at least 400 wide for the legend; (W + D) a/2 + 2a + the rise of the tallest column
    # above the ground's back corner (column (1, 0): 3 a - a/2 = 25) + the legend (76)
    assert image.size == size_of(picture_input(s), 20) == (400, 20 + 20 + 25 + 76)
    assert image.size[1] < iso_size(2, 2, 3, 20)[1]  # no empty band above the blocks
    pixels = {tuple(int(v) for v in p) for p in np.asarray(image).reshape(-1, 3)}
    # tops in the height colours of the top view, temporary blocks in their own colour
    assert colours.hex_to_rgb(colours.height_colour(1, 3)) in pixels
    assert colours.hex_to_rgb(colours.height_colour(2, 3)) in pixels
    assert colours.hex_to_rgb(colours.ISO_TEMPORARY[0]) in pixels
    background = colours.hex_to_rgb(colours.BACKGROUND)
    assert sum(1 for p in pixels if p != background) > 3


def test_iso_view_of_a_tall_tower_keeps_its_top_on_the_canvas(tmp_path: Path) -> None:
    s = Structure.from_rows([[40]])
    out = tmp_path / "tower.png"
    render(s, str(out), view="iso", cell_px=8)
    image = Image.open(out).convert("RGB")
    top = colours.hex_to_rgb(colours.height_colour(40, 40))
    ys = [y for y in range(image.size[1]) if image.getpixel((image.size[0] // 2, y)) == top]
    assert ys and min(ys) >= 0 and max(ys) < 4 + 4 * 3  # the top face is near the top margin


def test_iso_is_svg_or_png_and_unknown_extensions_are_refused(tmp_path: Path) -> None:
    render(RING, str(tmp_path / "x.svg"), view="iso")
    assert (tmp_path / "x.svg").read_text().count("<polygon") > 8
    (tmp_path / "x.svg").unlink()
    with pytest.raises(InputError) as unknown:  # E006: exit 3, as docs/errors.md says
        render(RING, str(tmp_path / "x.jpg"))
    assert unknown.value.code == "E006"
    with pytest.raises(UsageError):
        render(RING, str(tmp_path / "x.png"), view="side")
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("change", [
    {"structure": {"heights": [[1, 2], [3]]}},
    {"structure": {"heights": [[1, -2]]}},
    {"entry": [7, 0]},
    {"edges": [[[0, 0]]]},
    {"kind": "tree"},
])
def test_bad_documents_are_input_errors(tmp_path: Path, change: dict[str, Any]) -> None:
    doc = {**RING, **change}
    with pytest.raises(InputError):
        render(doc, str(tmp_path / "bad.svg"))
    assert not (tmp_path / "bad.svg").exists()


def test_picture_input_reads_split_and_merge_sites() -> None:
    pic = picture_input(RING)
    assert pic.split_sites() == {(0, 0)}
    assert pic.merge_sites() == {(2, 1)}


# -- big structures (peer benchmarks, read here with numpy: they are plain CSV) ----------------

def _peer(peer_dir: Path, name: str) -> Structure:
    heights = np.loadtxt(peer_dir / name, delimiter=",", dtype=np.int64, ndmin=2)
    return Structure(heights=heights, name=name)


def test_vittoria_renders_in_seconds(tmp_path: Path, peer_dir: Path) -> None:
    s = _peer(peer_dir, "Vittoria_complete.csv")
    assert s.block_count == 69_848
    start = time.perf_counter()
    render(s, str(tmp_path / "v.png"), view="iso")
    render(s, str(tmp_path / "v.svg"))
    assert time.perf_counter() - start < 10
    with Image.open(tmp_path / "v.png") as image:
        assert image.size[0] > 500


# -- every sample, through the CLI ------------------------------------------------------------

def _sample_files() -> list[Path]:
    root = Path(__file__).resolve().parent.parent / "samples"
    skip = {".md", ".py", ".txt"}
    return sorted(p for p in root.rglob("*")
                  if p.is_file() and not p.name.startswith(".") and p.suffix not in skip)


def _load(path: Path) -> Structure | dict[str, Any]:
    from termesc.render.source import read_picture_source

    try:
        return read_picture_source(str(path))
    except InputError as err:  # some samples are deliberately bad input
        pytest.skip(f"{path.name} does not load: {err.render()}")


@pytest.mark.parametrize("sample", _sample_files(), ids=lambda p: p.name)
def test_every_sample_renders_png_and_svg(tmp_path: Path, sample: Path) -> None:
    obj = _load(sample)
    pic = picture_input(obj)
    cell = default_cell_px(pic.width, pic.depth)
    size = expected_top_size(pic.width, pic.depth, cell)
    render(obj, str(tmp_path / "s.png"))
    render(obj, str(tmp_path / "s.svg"))
    with Image.open(tmp_path / "s.png") as image:
        image.verify()
    with Image.open(tmp_path / "s.png") as image:
        assert image.size == size
    root = svg_root(tmp_path / "s.svg")
    assert root.tag == f"{SVG}svg"
    assert (int(root.get("width", 0)), int(root.get("height", 0))) == size
    assert len(by_class(root, "site")) == int((pic.target > 0).sum())
    assert len(by_class(root, "edge")) == len(pic.edges)


def test_cli_renders_a_structpath_file(tmp_path: Path) -> None:
    src = tmp_path / "ring.structpath.json"
    src.write_text(json.dumps(RING), encoding="utf-8")
    runner = CliRunner()
    out = tmp_path / "ring.svg"
    result = runner.invoke(main, ["render", str(src), "-o", str(out), "--cell-px", "30"])
    assert result.exit_code == 0, result.output
    root = svg_root(out)
    assert len(by_class(root, "edge")) == 8
    assert int(root.get("width", 0)) == expected_top_size(3, 3, 30)[0]
    iso = tmp_path / "ring.png"
    result = runner.invoke(main, ["render", str(src), "-o", str(iso), "--view", "iso"])
    assert result.exit_code == 0, result.output
    assert Image.open(iso).format == "PNG"


def test_cli_errors_exit_codes(tmp_path: Path) -> None:
    src = tmp_path / "ring.json"
    src.write_text(json.dumps(RING), encoding="utf-8")
    runner = CliRunner()
    result = runner.invoke(main, ["render", str(src), "-o", str(tmp_path / "x.bmp")])
    assert result.exit_code == 3  # E006 is an input error, as for every unwritable format
    assert "error[E006]" in result.output
    result = runner.invoke(main, ["render", str(src), "-o", str(tmp_path / "x.svg"),
                                  "--view", "iso", "--style", "nope"])
    assert result.exit_code == 2
    result = runner.invoke(main, ["render", str(tmp_path / "missing.hmap"), "-o",
                                  str(tmp_path / "x.svg")])
    assert result.exit_code == 3
    assert "error[E001]" in result.output
    bad = tmp_path / "bad.json"
    bad.write_text('{"format": "termesc.structpath", "kind": ', encoding="utf-8")
    result = runner.invoke(main, ["render", str(bad), "-o", str(tmp_path / "x.svg")])
    assert result.exit_code == 3
    assert "error[E401]" in result.output
    assert "Traceback" not in result.output
    assert not (tmp_path / "x.svg").exists()


def test_huge_pictures_are_refused_before_drawing(tmp_path: Path) -> None:
    with pytest.raises(UsageError, match="pixels"):
        render(Structure.from_rows([[1] * 50] * 50), str(tmp_path / "x.png"), cell_px=5000)
    with pytest.raises(UsageError, match="too big"):
        render(Structure.from_rows([[10**7]]), str(tmp_path / "x.png"), view="iso")
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("rows", [[[1]], [[0, 0, 0], [0, 1, 0]], [[3, 0, 3], [1, 0, 1]]])
def test_odd_shapes_render(tmp_path: Path, rows: list[list[int]]) -> None:
    s = Structure.from_rows(rows)
    for name, view in (("top.png", "top"), ("top.svg", "top"), ("iso.png", "iso")):
        render(s, str(tmp_path / name), view=view)
        assert (tmp_path / name).stat().st_size > 0
    root = svg_root(tmp_path / "top.svg")
    assert len(by_class(root, "site")) == sum(1 for r in rows for h in r if h > 0)


@pytest.mark.parametrize("module", ["colours", "model", "scene", "svg", "iso", "animate",
                                    "items", "stages", "__init__", "termesc.gallery"])
def test_render_doctests(module: str) -> None:
    import doctest
    import importlib

    name = ("termesc.render" if module == "__init__" else module if "." in module
            else f"termesc.render.{module}")
    result = doctest.testmod(importlib.import_module(name))
    assert result.failed == 0
    assert result.attempted > 0


def test_png_hatches_temporary_cells(tmp_path: Path) -> None:
    s = Structure(heights=np.array([[1, 1, 1]]), temporary=np.array([[0, 2, 0]]))
    cell = 40
    out = tmp_path / "t.png"
    render(s, str(out), cell_px=cell, show_numbers=False)
    rgb = np.asarray(Image.open(out).convert("RGB"))
    ox = (rgb.shape[1] - 5 * cell) // 2 + cell
    hatch = np.array(colours.hex_to_rgb(colours.HATCH))

    def hatch_pixels(x: int) -> int:
        block = rgb[cell + 2: 2 * cell - 2, ox + x * cell + 2: ox + (x + 1) * cell - 2]
        return int((np.abs(block.astype(int) - hatch).sum(axis=2) < 30).sum())

    assert hatch_pixels(1) > 40
    assert hatch_pixels(0) == 0 and hatch_pixels(2) == 0


@st.composite
def documents(draw: st.DrawFn) -> dict[str, Any]:
    """A random grid with random edges between 4-adjacent sites (not necessarily safe)."""
    width = draw(st.integers(1, 12))
    depth = draw(st.integers(1, 12))
    heights = draw(st.lists(st.lists(st.integers(0, 30), min_size=width, max_size=width),
                            min_size=depth, max_size=depth))
    sites = [(x, y) for y in range(depth) for x in range(width) if heights[y][x] > 0]
    pairs = [((x, y), (x + dx, y + dy)) for x, y in sites for dx, dy in ((1, 0), (0, 1))
             if (x + dx, y + dy) in set(sites)]
    chosen = draw(st.lists(st.sampled_from(pairs), unique=True) if pairs else st.just([]))
    edges = [[list(b), list(a)] if draw(st.booleans()) else [list(a), list(b)]
             for a, b in chosen]
    entry = list(draw(st.sampled_from(sites))) if sites else [0, 0]
    doc: dict[str, Any] = {"structure": {"name": "random", "heights": heights}, "kind": "graph",
                           "entry": entry, "exits": [list(s) for s in sites[-2:]],
                           "edges": edges}
    if draw(st.booleans()):
        doc["structure"]["temporary"] = [[draw(st.integers(0, 2)) if h else 0 for h in row]
                                         for row in heights]
    return doc


@settings(max_examples=25, deadline=None)
@given(doc=documents(), cell_px=st.integers(3, 30))
def test_random_documents_render_with_one_arrow_per_edge(doc: dict[str, Any],
                                                         cell_px: int) -> None:
    import tempfile

    pic = picture_input(doc)
    with tempfile.TemporaryDirectory() as tmp:
        svg, png = Path(tmp) / "r.svg", Path(tmp) / "r.png"
        render(doc, str(svg), cell_px=cell_px)
        render(doc, str(png), cell_px=cell_px)
        root = svg_root(svg)
        if cell_px >= ARROWS_MIN_CELL_PX:
            assert len(by_class(root, "edge")) == len(doc["edges"])
        else:  # cells too small for one arrow per edge: the flow instead
            assert not by_class(root, "edge")
            # at most one arrow per tile, none where a tile's edges cancel out
            assert len(by_class(root, "flow")) <= len(doc["edges"])
        assert len(by_class(root, "site")) == int((pic.target > 0).sum())
        assert len(by_class(root, "split")) == len(pic.split_sites())
        assert len(by_class(root, "merge")) == len(pic.merge_sites())
        with Image.open(png) as image:
            assert image.size == expected_top_size(pic.width, pic.depth, cell_px)


def test_every_peer_structure_renders_top_and_iso(tmp_path: Path, peer_dir: Path) -> None:
    from termesc.render.iso import default_iso_cell_px
    from termesc.render.source import read_picture_source

    for csv in sorted(peer_dir.glob("*.csv")):
        obj = read_picture_source(csv)
        pic = picture_input(obj)
        render(obj, str(tmp_path / "top.png"))
        render(obj, str(tmp_path / "iso.png"), view="iso")
        with Image.open(tmp_path / "top.png") as image:
            assert image.size == expected_top_size(pic.width, pic.depth,
                                                   default_cell_px(pic.width, pic.depth))
        cell = default_iso_cell_px(pic.width, pic.depth, pic.max_height)
        with Image.open(tmp_path / "iso.png") as image:
            assert image.size == size_of(pic, cell)
            assert max(image.size) <= 2000, csv.name
