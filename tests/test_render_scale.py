"""Pictures that scale: linear work, a level of detail that stays readable, captions that grow
with the cells, the path in the iso view, and progress for long renders."""

from __future__ import annotations

import io
import itertools
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from click.testing import CliRunner
from PIL import Image

from termesc.cli import main
from termesc.render import colours, picture_bytes
from termesc.render import scene as scene_module
from termesc.render.model import picture_input
from termesc.render.scene import ARROWS_MIN_CELL_PX, Arrow, Text, default_cell_px, top_scene
from termesc.verify import document_for


def _serpentine(width: int, depth: int, heights: Any = None) -> dict[str, Any]:
    rows = heights if heights is not None else [[1] * width for _ in range(depth)]
    order = [(x if y % 2 == 0 else width - 1 - x, y) for y in range(depth) for x in range(width)]
    return document_for(rows, list(itertools.pairwise(order)), kind="path",
                        path=order)


def test_each_height_gets_its_colour_once(monkeypatch: pytest.MonkeyPatch) -> None:
    calls: list[tuple[int, int]] = []
    real = colours.height_colour

    def counted(height: int, max_height: int) -> str:
        calls.append((height, max_height))
        return real(height, max_height)

    monkeypatch.setattr(colours, "height_colour", counted)
    heights = [[1 + (x + y) % 3 for x in range(40)] for y in range(40)]
    pic = picture_input(_serpentine(40, 40, heights))
    top_scene(pic, cell_px=16)
    # once per height for the cells, once per swatch of the legend: not once per site or edge
    assert len(calls) <= 2 * pic.max_height + 2 < 1600


def test_the_picture_computes_its_heights_once() -> None:
    pic = picture_input(_serpentine(30, 30))
    first = pic.target
    assert pic.target is first and pic.max_height == 1


def test_small_cells_draw_the_flow_instead_of_one_arrow_per_edge() -> None:
    pic = picture_input(_serpentine(200, 200))
    cell = default_cell_px(200, 200)
    assert cell < ARROWS_MIN_CELL_PX
    scene = top_scene(pic, cell)
    classes = [getattr(item, "cls", "") for item in scene.items]
    assert classes.count("edge") == 0 and "num" not in classes
    flow = [item for item in scene.items if isinstance(item, Arrow) and item.cls == "flow"]
    # one arrow per tile of cells, where the rows run east and west in turn
    assert 0 < len(flow) <= (200 * cell // scene_module.FLOW_TILE_PX + 1) ** 2
    assert any(isinstance(i, Text) and i.text.startswith("flow") for i in scene.items)
    big = top_scene(pic, ARROWS_MIN_CELL_PX)
    assert [getattr(i, "cls", "") for i in big.items].count("edge") == 200 * 200 - 1


def test_the_legend_grows_with_the_cells() -> None:
    pic = picture_input(_serpentine(4, 3))
    def legend_font(cell: int) -> float:
        return max(i.size_px for i in top_scene(pic, cell).items
                   if isinstance(i, Text) and i.cls == "legend")
    assert legend_font(20) == 13 and legend_font(96) == 26


def test_the_iso_view_of_a_structpath_draws_the_path(tmp_path: Path) -> None:
    doc = _serpentine(5, 4, [[1, 2, 2, 2, 1]] * 4)
    with_path = picture_bytes(picture_input(doc), "png", view="iso", cell_px=32)
    plain = dict(doc, edges=[], exits=[], kind="graph")
    blocks_only = picture_bytes(picture_input(plain), "png", view="iso", cell_px=32)
    a = np.asarray(Image.open(io.BytesIO(with_path)))
    b = np.asarray(Image.open(io.BytesIO(blocks_only)))
    ink = np.all(a == colours.hex_to_rgb(colours.INK), axis=2)
    assert a.shape == b.shape and ink.sum() > np.all(b == colours.hex_to_rgb(colours.INK),
                                                     axis=2).sum() + 50


def test_the_command_says_when_the_iso_view_leaves_the_path_out(tmp_path: Path) -> None:
    import json

    doc = tmp_path / "s.structpath.json"
    doc.write_text(json.dumps(_serpentine(6, 2)))
    result = CliRunner().invoke(main, ["render", str(doc), "-o", str(tmp_path / "s.png"),
                                       "--view", "iso", "--cell-px", "4"])
    assert result.exit_code == 0
    assert "the iso view draws the blocks only: the structpath is drawn from --cell-px 8" \
        in result.stderr


@pytest.mark.parametrize("fmt", ["png", "svg"])
def test_a_long_render_reports_its_progress(fmt: str) -> None:
    seen: list[tuple[int, int]] = []
    picture_bytes(picture_input(_serpentine(40, 40)), fmt, cell_px=6,
                  progress=lambda done, total: seen.append((done, total)))
    assert seen and seen[-1][0] == seen[-1][1] > 3000
    assert [d for d, _ in seen] == sorted(d for d, _ in seen)
