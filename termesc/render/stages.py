"""Pictures of a staged structpath (format 1.2): one stage, a contact sheet of every stage, and
the pictures an animation across the stages draws its frames over.

The reader is tolerant on purpose: it reads what a picture needs (the design's heights, and per
stage its kind, label, heights, structpath or removal paths) and passes over every other key,
so that fields added to the format (a sensed hand-over, say) do not stop the pictures. The
verifier (:mod:`termesc.verify.stages`) judges the plan; this module only draws it.

A build stage is drawn at the heights it leaves, with its structpath; a removal stage at the
heights it starts from, with its removal paths. Blocks above the design (a scaffold the plan
takes down later, the blocks a removal stage takes away, those later removals take) are drawn
as temporary blocks.

>>> doc = {"structure": {"name": "row", "heights": [[1, 2, 1]]}, "kind": "stages",
...        "stages": [{"kind": "path", "heights": [[1, 0, 1], [2, 0, 1]], "entry": [0, 0],
...                    "exits": [[2, 0]], "edges": [[[0, 0], [1, 0]], [[1, 0], [2, 0]]]},
...                   {"kind": "path", "label": "level 2", "heights": [[1, 0, 2]],
...                    "entry": [0, 0], "exits": [[2, 0]], "sensed": {"new": "field"},
...                    "edges": [[[0, 0], [1, 0]], [[1, 0], [2, 0]]]}]}
>>> [(p.name, p.heights.tolist()) for p in stage_pictures(doc)]
[('row: stage 1 of 2', [[1, 1, 1]]), ('row: stage 2 of 2 (level 2)', [[1, 2, 1]])]
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from termesc.errors import InputError, UsageError
from termesc.render import colours as c
from termesc.render.items import Item, Scene, Text, fit_lines, shifted
from termesc.render.model import (
    IntArray,
    PictureInput,
    Site,
    edges_of,
    grid_of,
    site_on_grid,
)

#: A contact sheet aims at tiles about this many pixels on their longer side ...
TILE_PX = 240
#: ... and at most this wide in all (many stages get smaller tiles, down to MIN_TILE_CELL_PX).
SHEET_MAX_WIDTH_PX = 4800
MIN_TILE_CELL_PX = 2
CAPTION_FONT_PX = 13
#: Lines a stage's caption on a contact sheet may take (the rest is cut, ending in ``~``).
CAPTION_LINES = 3
GAP_PX = 12


def _fail(message: str, where: str | None = None) -> InputError:
    return InputError("E402", message, where=where)


@dataclass(frozen=True)
class StagedPictures:
    """The design and one picture per stage."""

    name: str
    design: IntArray
    stages: tuple[PictureInput, ...]
    labels: tuple[str, ...]


def read_staged(doc: dict[str, Any]) -> StagedPictures:
    """The pictures of every stage of a staged document (E402 where a stage cannot be drawn)."""
    struct = doc.get("structure")
    if not isinstance(struct, dict):
        raise _fail("a staged structpath needs a 'structure' object", "structure")
    design = grid_of(struct.get("heights"), "heights")
    raw_name = struct.get("name")
    name = raw_name if isinstance(raw_name, str) else "structure"
    items = doc.get("stages")
    if not isinstance(items, list) or not items:
        raise _fail("a staged structpath needs a non-empty 'stages' list", "stages")
    shape = design.shape
    current = np.zeros_like(design)
    pictures: list[PictureInput] = []
    labels: list[str] = []
    for k, item in enumerate(items):
        where = f"stages[{k}]"
        if not isinstance(item, dict) or item.get("kind") not in ("path", "graph", "removal"):
            raise _fail("a stage is an object of kind path, graph or removal", where)
        kind = str(item["kind"])
        start = current.copy()
        end = start.copy()
        is_build = kind != "removal"
        entry = None
        if is_build:
            entry = site_on_grid(item.get("entry"), shape, f"{where}.entry")
            if k == 0:
                start[entry[1], entry[0]] = max(1, int(start[entry[1], entry[0]]))
                end = start.copy()
        raw = item.get("heights", [])
        if not isinstance(raw, list):
            raise _fail("a stage's heights are a list of [x, y, height]", f"{where}.heights")
        for i, triple in enumerate(raw):
            if not (isinstance(triple, list) and len(triple) == 3 and all(
                    isinstance(v, int) and not isinstance(v, bool) for v in triple)
                    and triple[2] >= 0):
                raise _fail("a height is [x, y, height]", f"{where}.heights[{i}]")
            x, y = site_on_grid(triple[:2], shape, f"{where}.heights[{i}]")
            end[y, x] = triple[2]
        raw_label = item.get("label")
        label = raw_label if isinstance(raw_label, str) else ""
        labels.append(label)
        title = f"{name}: stage {k + 1} of {len(items)}" + (f" ({label})" if label else "")
        shown = end if is_build else start
        standing = np.maximum(shown, 0)
        permanent = np.minimum(standing, design)
        # every block above the design (a scaffold, a staircase, the help a removal stage or a
        # later one takes away); a removal stage's paths show what it takes
        temporary = standing - permanent
        exits: tuple[Site, ...] = ()
        edges: tuple[tuple[Site, Site], ...] = ()
        routes: list[tuple[Site, ...]] = []
        if is_build:
            raw_exits = item.get("exits", [])
            if not isinstance(raw_exits, list):
                raise _fail("exits must be a list", f"{where}.exits")
            exits = tuple(site_on_grid(e, shape, f"{where}.exits[{i}]")
                          for i, e in enumerate(raw_exits))
            edges = edges_of(item.get("edges", []), shape, f"{where}.edges")
        else:
            for r, route in enumerate(item.get("paths", [])
                                      if isinstance(item.get("paths"), list) else []):
                path = route.get("path") if isinstance(route, dict) else None
                if not isinstance(path, list):
                    raise _fail("a removal path needs a path", f"{where}.paths[{r}]")
                routes.append(tuple(site_on_grid(s, shape, f"{where}.paths[{r}].path[{i}]")
                                    for i, s in enumerate(path)))
        pictures.append(PictureInput(name=title, heights=permanent, temporary=temporary,
                                     kind=kind, entry=entry, exits=exits, edges=edges,
                                     engine=None, removal_paths=tuple(routes)))
        current = end
    scale = max(p.max_height for p in pictures)
    return StagedPictures(name, design, tuple(replace(p, height_scale=scale) for p in pictures),
                          tuple(labels))


def stage_pictures(doc: dict[str, Any]) -> list[PictureInput]:
    """One picture per stage, in order (see :func:`read_staged`)."""
    return list(read_staged(doc).stages)


def stage_picture(doc: dict[str, Any], number: int) -> PictureInput:
    """Stage ``number`` (1-based) of a staged document."""
    stages = read_staged(doc).stages
    if not 1 <= number <= len(stages):
        raise UsageError("E503", f"--stage {number}: this staged structpath has stages 1 to "
                         f"{len(stages)}")
    return stages[number - 1]


def film_pictures(doc: dict[str, Any]) -> tuple[PictureInput, StagedPictures]:
    """What an animation across the stages draws over: the design (with the highest scaffold
    any stage raises as temporary blocks, so that the colours cover every height a frame
    shows) and each stage's picture (its structpath, entry and exits)."""
    staged = read_staged(doc)
    above = np.zeros_like(staged.design)
    for pic in staged.stages:
        above = np.maximum(above, pic.target - np.minimum(pic.target, staged.design))
    first = staged.stages[0]
    base = PictureInput(name=staged.name, heights=staged.design, temporary=above, kind="stages",
                        entry=first.entry, exits=first.exits, edges=())
    return base, staged


def stage_of_frames(steps: Sequence[int], staged: StagedPictures,
                    stage_steps: Sequence[int]) -> list[tuple[PictureInput, str]]:
    """For frames at ``steps`` of a run across the stages: each frame's stage picture and its
    caption (``stage_steps``: the steps each stage took, in order; a frame on the boundary
    belongs to the stage it ends).

    >>> pic = PictureInput("a", np.ones((1, 1), np.int64), np.zeros((1, 1), np.int64),
    ...                    "path", (0, 0), (), ())
    >>> staged = StagedPictures("a", pic.heights, (pic, pic), ("", "level 2"))
    >>> [caption for _, caption in stage_of_frames([0, 5, 6, 9], staged, [5, 4])]
    ['stage 1/2', 'stage 1/2', 'stage 2/2: level 2', 'stage 2/2: level 2']
    """
    ends = list(itertools.accumulate(stage_steps))
    count = len(staged.stages)
    out = []
    k = 0
    for step in steps:
        while k < len(ends) - 1 and step > ends[k]:
            k += 1
        k = min(k, count - 1)
        label = staged.labels[k]
        out.append((staged.stages[k], f"stage {k + 1}/{count}" + (f": {label}" if label else "")))
    return out


def contact_sheet(doc: dict[str, Any], cell_px: int | None = None) -> Scene:
    """Every stage's top view, in reading order, each under its caption, with one legend."""
    from termesc.render.legend import LEGEND_PX, legend_items
    from termesc.render.scene import top_scene

    staged = read_staged(doc)
    count = len(staged.stages)
    depth, width = staged.design.shape
    columns = max(1, math.ceil(math.sqrt(count * depth / max(width, 1))))
    columns = min(columns, count)
    if cell_px is None:
        cell = TILE_PX // (max(width, depth) + 2)
        cell = min(cell, (SHEET_MAX_WIDTH_PX // columns) // (width + 2))
        cell = max(MIN_TILE_CELL_PX, cell)
    else:
        cell = cell_px
    tiles = [top_scene(pic, cell, legend=False) for pic in staged.stages]
    tile_w = max(t.width_px for t in tiles)
    tile_h = max(t.height_px for t in tiles)
    # each caption on at most CAPTION_LINES lines of its tile's width, so that long stage
    # labels do not run into the next tile's
    texts = [fit_lines(f"{pic.name.split(': ', 1)[-1]}: {pic.kind}", tile_w - 4,
                       CAPTION_FONT_PX, CAPTION_LINES) for pic in staged.stages]
    line_px = CAPTION_FONT_PX + 3
    caption = max(len(t) for t in texts) * line_px + 5
    rows = math.ceil(count / columns)
    sheet_w = columns * tile_w + (columns + 1) * GAP_PX
    body_h = rows * (tile_h + caption) + (rows + 1) * GAP_PX
    items: list[Item] = [Text(GAP_PX, GAP_PX / 2 + CAPTION_FONT_PX / 2,
                              f"{staged.name}: {count} stage{'s' * (count != 1)}",
                              CAPTION_FONT_PX + 2, c.INK, anchor="start", cls="title")]
    for k, (lines, tile) in enumerate(zip(texts, tiles, strict=True)):
        row, col = divmod(k, columns)
        x0 = GAP_PX + col * (tile_w + GAP_PX)
        y0 = GAP_PX * 2 + row * (tile_h + caption + GAP_PX)
        items.extend(Text(x0 + 2, y0 + (i + 0.5) * line_px + 2, line, CAPTION_FONT_PX, c.INK,
                          anchor="start", cls="caption") for i, line in enumerate(lines))
        items.extend(shifted(item, x0 + (tile_w - tile.width_px) / 2, y0 + caption)
                     for item in tile.items)
    first = staged.stages[0]
    design = PictureInput(name=staged.name, heights=staged.design,
                          temporary=np.zeros_like(staged.design), kind="stages",
                          entry=first.entry, exits=first.exits, edges=())
    items.extend(legend_items(design, sheet_w, GAP_PX + body_h, frozenset(), frozenset(),
                              note="the design; each stage drawn above"))
    return Scene(sheet_w, GAP_PX + body_h + LEGEND_PX, c.BACKGROUND, tuple(items))
