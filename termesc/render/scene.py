"""The top view (the paper's Fig. 5A) as a list of drawing primitives.

One layout feeds both writers (:mod:`termesc.render.svg` and :mod:`termesc.render.raster`), so
an SVG and a PNG of the same input show the same thing at the same pixel positions.

Layout: a margin of one cell around the grid (where the entry and exit arrows touch the ground),
then a legend band of :data:`LEGEND_PX` below. The canvas is at least :data:`MIN_WIDTH_PX` wide
so the legend fits; a narrower grid is centred.

>>> canvas_size(3, 3, 40)
(400, 276)
>>> canvas_size(100, 100, 7)
(714, 790)
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np

from termesc.render import colours as c
from termesc.render.model import PictureInput, Site

LEGEND_PX = 76
MIN_WIDTH_PX = 400
#: Below this cell size the numbers are dropped unless asked for.
NUMBERS_MIN_CELL_PX = 14
#: Below this cell size cells have no border lines, so the thin arrows stand out.
BORDERS_MIN_CELL_PX = 10
#: Default cell size: the grid's longer side aims at this many pixels.
TARGET_GRID_PX = 720
#: A long thin grid's longer side may grow up to this, to keep its cells legible.
MAX_GRID_PX = 4 * TARGET_GRID_PX
MIN_CELL_PX = 4
MAX_CELL_PX = 48
LEGEND_FONT_PX = 13


# The items are named tuples: a big picture has a million of them, and a tuple is made several
# times faster than a frozen dataclass.
class Rect(NamedTuple):
    x: float
    y: float
    w: float
    h: float
    fill: str | None
    stroke: str | None = None
    stroke_px: float = 0.0
    cls: str = ""


class Hatch(NamedTuple):
    """Diagonal lines over a rectangle (temporary blocks)."""

    x: float
    y: float
    w: float
    h: float
    colour: str
    spacing_px: float
    cls: str = "temporary"


class Arrow(NamedTuple):
    x1: float
    y1: float
    x2: float
    y2: float
    colour: str
    width_px: float
    head_px: float
    cls: str = "edge"


class Circle(NamedTuple):
    cx: float
    cy: float
    r: float
    fill: str
    stroke: str | None = None
    stroke_px: float = 0.0
    cls: str = ""


class Text(NamedTuple):
    x: float
    y: float  # the vertical centre of the text
    text: str
    size_px: float
    colour: str
    anchor: str = "middle"  # "start" | "middle" | "end"
    cls: str = ""


Item = Rect | Hatch | Arrow | Circle | Text


@dataclass(frozen=True)
class Scene:
    width_px: int
    height_px: int
    background: str
    items: tuple[Item, ...]


def default_cell_px(width: int, depth: int) -> int:
    """A cell size that gives the grid about the area of a :data:`TARGET_GRID_PX` square.

    A square grid gets :data:`TARGET_GRID_PX` on each side. A long thin grid (a 1 x 200 wall)
    gets bigger cells than its longer side alone would allow, so its arrows and heights stay
    legible, with that side growing up to :data:`MAX_GRID_PX`.

    >>> default_cell_px(3, 3), default_cell_px(20, 20), default_cell_px(100, 100)
    (48, 36, 7)
    >>> default_cell_px(200, 1), default_cell_px(300, 10)
    (14, 9)
    """
    longest = max(width, depth, 1)
    by_area = math.isqrt(TARGET_GRID_PX * TARGET_GRID_PX // max(width * depth, 1))
    by_side = max(MAX_GRID_PX // longest, TARGET_GRID_PX // longest)
    return max(MIN_CELL_PX, min(MAX_CELL_PX, by_area, by_side))


def legend_scale(cell_px: int) -> float:
    """How much bigger than its normal size the legend is drawn: cells larger than the default
    ones (``--cell-px``) get captions in proportion.

    >>> legend_scale(20), legend_scale(96)
    (1.0, 2.0)
    """
    return max(1.0, cell_px / MAX_CELL_PX)


def canvas_size(width: int, depth: int, cell_px: int) -> tuple[int, int]:
    """Pixel size of the top view of a ``width`` x ``depth`` grid at ``cell_px``."""
    scale = legend_scale(cell_px)
    return (max((width + 2) * cell_px, round(MIN_WIDTH_PX * scale)),
            (depth + 2) * cell_px + round(LEGEND_PX * scale))


def text_width_px(text: str, size_px: float) -> float:
    """An estimate of rendered text width, the same for SVG and PNG layouts."""
    return 0.52 * size_px * len(text)


def _round(v: float) -> float:
    return round(v, 2)


#: Below this cell size the edges are not drawn one by one (they would be a uniform texture):
#: an overview of the flow takes their place, one arrow per tile of about FLOW_TILE_PX.
ARROWS_MIN_CELL_PX = 5
FLOW_TILE_PX = 36


def top_scene(pic: PictureInput, cell_px: int | None = None,
              show_numbers: bool | None = None) -> Scene:
    """Lay out the top view of ``pic``: cells, marks, arrows (or the flow) and legend.

    Linear in the number of sites and edges: colours are computed once per height.
    """
    cell = int(cell_px) if cell_px is not None else default_cell_px(pic.width, pic.depth)
    if cell < 1:
        raise ValueError("cell_px must be at least 1")
    numbers = cell >= NUMBERS_MIN_CELL_PX if show_numbers is None else show_numbers
    width_px, height_px = canvas_size(pic.width, pic.depth, cell)
    ox = (width_px - (pic.width + 2) * cell) // 2 + cell
    oy = cell
    max_h = pic.max_height
    target = pic.target
    grid = target.tolist()
    temp = pic.temporary.tolist()
    # every shade the picture uses, once (a height's colour was computed per site and edge)
    shade_of = {h: c.height_colour(h, max_h) for h in np.unique(target).tolist()}
    items: list[Item] = []

    def corner(site: Site) -> tuple[float, float]:
        return (ox + site[0] * cell, oy + site[1] * cell)

    def centre(site: Site) -> tuple[float, float]:
        return (ox + (site[0] + 0.5) * cell, oy + (site[1] + 0.5) * cell)

    line_px = max(1.0, cell / 28)
    items.append(Rect(ox, oy, pic.width * cell, pic.depth * cell, c.GRID_EMPTY, cls="grid"))
    border = c.GRID_LINE if cell >= BORDERS_MIN_CELL_PX else None
    ys, xs = np.nonzero(target > 0)
    sites = list(zip(xs.tolist(), ys.tolist(), strict=True))
    for x, y in sites:
        items.append(Rect(ox + x * cell, oy + y * cell, cell, cell, shade_of[grid[y][x]], border,
                          line_px, cls="site"))
    hatch_px = max(3.0, round(cell / 5, 2))
    for y, x in np.argwhere(pic.temporary > 0).tolist():
        items.append(Hatch(ox + x * cell, oy + y * cell, cell, cell, c.HATCH, hatch_px))

    # split and merge frames (Fig. 6): green outside, blue inside when a site is both
    frame_px = max(1.5, cell / 9)
    splits, merges = pic.split_sites(), pic.merge_sites()
    for site in sorted(splits | merges, key=lambda s: (s[1], s[0])):
        px, py = corner(site)
        if cell < BORDERS_MIN_CELL_PX:
            # a frame in a small cell would cover it (and its height colour) whole: mark the
            # lower corners instead, split left and merge right
            mark = max(2, round(cell * 0.3))
            if site in splits:
                items.append(Rect(px, py + cell - mark, mark, mark, c.SPLIT, cls="split"))
            if site in merges:
                items.append(Rect(px + cell - mark, py + cell - mark, mark, mark, c.MERGE,
                                  cls="merge"))
            continue
        inset = frame_px / 2 + line_px
        if site in splits:
            items.append(Rect(_round(px + inset), _round(py + inset), _round(cell - 2 * inset),
                              _round(cell - 2 * inset), None, c.SPLIT, frame_px, cls="split"))
            inset += frame_px
        if site in merges:
            items.append(Rect(_round(px + inset), _round(py + inset), _round(cell - 2 * inset),
                              _round(cell - 2 * inset), None, c.MERGE, frame_px, cls="merge"))

    if numbers:
        size = max(6.0, round(cell * 0.40, 1))
        small = max(5.0, round(cell * 0.24, 1))
        ink_of = {h: c.text_colour(colour) for h, colour in shade_of.items()}
        for x, y in sites:
            h = grid[y][x]
            cx, cy = centre((x, y))
            items.append(Text(cx, cy, str(h), size, ink_of[h], cls="num"))
            t = temp[y][x]
            if t > 0 and cell >= 24:
                px, py = corner((x, y))
                items.append(Text(_round(px + cell - 2 * line_px), _round(py + small * 0.7),
                                  f"t{t}", small, ink_of[h], anchor="end", cls="temp-count"))

    if cell >= ARROWS_MIN_CELL_PX:
        items.extend(_edge_arrows(pic, grid, shade_of, cell, numbers, centre))
    else:
        items.extend(_flow_overview(pic, cell, ox, oy))

    # the removal paths (Fig. 7A) are short: drawn at every size, beside the build path
    items.extend(_removal_arrows(pic, centre, cell, max(1.0, round(cell / 16, 2)),
                                 max(2.5, round(cell * 0.24, 2))))

    outside = pic.outside()
    ground_px = max(1.5, round(cell / 10, 2))
    ground_head = max(3.0, round(cell * 0.28, 2))
    mark_r = max(1.5, cell * 0.11, 3.0 if cell < ARROWS_MIN_CELL_PX else 0.0)
    entry_side = None
    if pic.entry is not None:
        ex, ey = centre(pic.entry)
        d = entry_side = pic.ground_direction(pic.entry, outside)
        if d is not None:
            items.append(Arrow(_round(ex + d[0] * cell * 0.95), _round(ey + d[1] * cell * 0.95),
                               _round(ex + d[0] * cell * 0.3), _round(ey + d[1] * cell * 0.3),
                               c.ENTRY, ground_px, ground_head, cls="entry"))
        px, py = corner(pic.entry)
        items.append(Circle(_round(px + mark_r + 2 * line_px), _round(py + mark_r + 2 * line_px),
                            _round(mark_r), c.ENTRY, cls="entry-marker"))
    for site in pic.exits:
        ex, ey = centre(site)
        d = pic.ground_direction(site, outside,
                                 avoid=entry_side if site == pic.entry else None)
        if d is not None:
            items.append(Arrow(_round(ex + d[0] * cell * 0.3), _round(ey + d[1] * cell * 0.3),
                               _round(ex + d[0] * cell * 0.95), _round(ey + d[1] * cell * 0.95),
                               c.EXIT, ground_px, ground_head, cls="exit"))
        px, py = corner(site)
        items.append(Circle(_round(px + cell - mark_r - 2 * line_px),
                            _round(py + mark_r + 2 * line_px), _round(mark_r), "#ffffff",
                            c.EXIT, max(1.0, mark_r / 2.5), cls="exit-marker"))

    items.extend(_legend(pic, width_px, (pic.depth + 2) * cell, splits, merges,
                         legend_scale(cell), flow=cell < ARROWS_MIN_CELL_PX and bool(pic.edges)))
    return Scene(width_px, height_px, c.BACKGROUND, tuple(items))


def _edge_arrows(pic: PictureInput, grid: list[list[int]], shade_of: dict[int, str], cell: int,
                 numbers: bool, centre: Any) -> list[Item]:
    """One arrow per edge: short ones across the cell border when numbers sit in the middle."""
    reach = 0.28 if numbers else 0.12
    arrow_px = max(1.0, round(cell / 16, 2))
    head_px = max(2.5, round(cell * (0.20 if numbers else 0.32), 2))
    quiet = cell < BORDERS_MIN_CELL_PX
    colour_of: dict[tuple[int, int], str] = {}
    out: list[Item] = []
    for a, b in pic.edges:
        key = (grid[a[1]][a[0]], grid[b[1]][b[0]])
        colour = colour_of.get(key)
        if colour is None:
            colour = colour_of[key] = _arrow_colour(shade_of, *key, quiet=quiet)
        ax, ay = centre(a)
        bx, by = centre(b)
        dx, dy = bx - ax, by - ay
        out.append(Arrow(_round(ax + dx * reach), _round(ay + dy * reach),
                         _round(bx - dx * reach), _round(by - dy * reach), colour, arrow_px,
                         head_px))
    return out


def _flow_overview(pic: PictureInput, cell: int, ox: int, oy: int) -> list[Item]:
    """Cells too small for one arrow per edge: one arrow per tile of cells, along the sum of
    the tile's edges (where the robots' routes go, on the whole), class ``flow``."""
    if not pic.edges:
        return []
    tile = max(1, math.ceil(FLOW_TILE_PX / cell))
    edges = np.asarray(pic.edges, dtype=np.int64).reshape(-1, 4)  # ax, ay, bx, by
    tiles_x, tiles_y = -(-pic.width // tile), -(-pic.depth // tile)
    index = (edges[:, 1] // tile) * tiles_x + edges[:, 0] // tile
    flow_x = np.bincount(index, weights=edges[:, 2] - edges[:, 0], minlength=tiles_x * tiles_y)
    flow_y = np.bincount(index, weights=edges[:, 3] - edges[:, 1], minlength=tiles_x * tiles_y)
    span_px = tile * cell
    length = 0.62 * span_px
    out: list[Item] = []
    for k in np.flatnonzero(np.hypot(flow_x, flow_y) > 0).tolist():
        tx, ty = k % tiles_x, k // tiles_x
        # the tile's centre, inside the grid for the last, partial tiles
        cx = ox + (tx * tile + min(tile, pic.width - tx * tile) / 2) * cell
        cy = oy + (ty * tile + min(tile, pic.depth - ty * tile) / 2) * cell
        norm = math.hypot(flow_x[k], flow_y[k])
        ux, uy = flow_x[k] / norm, flow_y[k] / norm
        out.append(Arrow(_round(cx - ux * length / 2), _round(cy - uy * length / 2),
                         _round(cx + ux * length / 2), _round(cy + uy * length / 2), c.INK,
                         max(1.5, span_px / 18), max(5.0, span_px / 4), cls="flow"))
    return out


def _removal_arrows(pic: PictureInput, centre: Callable[[Site], tuple[float, float]],
                    cell: int, width_px: float, head_px: float) -> list[Item]:
    """The removal paths as in Fig. 7A: arrows in a second colour, shifted to the right of
    their direction so that they stand beside the build path's arrows on the shared lanes."""
    items: list[Item] = []
    shift = 0.22 * cell
    for route in pic.removal_paths:
        for a, b in itertools.pairwise(route):
            (ax, ay), (bx, by) = centre(a), centre(b)
            dx, dy = (bx - ax) / cell, (by - ay) / cell
            nx, ny = -dy * shift, dx * shift  # to the right on the page (y grows downwards)
            items.append(Arrow(_round(ax + dx * cell * 0.2 + nx), _round(ay + dy * cell * 0.2 + ny),
                               _round(bx - dx * cell * 0.2 + nx), _round(by - dy * cell * 0.2 + ny),
                               c.REMOVAL, width_px, head_px, cls="removal"))
    return items


def _arrow_colour(shade_of: dict[int, str], ta: int, tb: int, quiet: bool = False) -> str:
    """Black over light cells, white over dark ones (the arrow crosses both).

    ``quiet`` (small cells, where arrows cover much of each cell): a darker or lighter tone of
    the cell's own colour instead, so the heights still read under a dense field of arrows.
    """
    light = (c.luminance(shade_of[ta]) + c.luminance(shade_of[tb])) / 2 > 0.45
    if quiet:
        own = shade_of[ta]
        return c.shade(own, 0.45) if light else c.shade(own, 1.55)
    return c.INK if light else "#ffffff"


def _count(n: int, noun: str) -> str:
    """``1 site``, ``3 sites``."""
    return f"{n} {noun}{'' if n == 1 else 's'}"


def _legend(pic: PictureInput, width_px: int, top_px: float, splits: frozenset[Site],
            merges: frozenset[Site], scale: float = 1.0, flow: bool = False) -> list[Item]:
    """Three lines: a title, the height scale, and a key to the marks (``scale`` times the
    normal size)."""
    k = scale

    def px(v: float) -> float:
        # whole pixels, so that the key's marks sit on the pixel grid as at the normal size
        return float(round(v * k)) if k != 1.0 else v

    font = px(LEGEND_FONT_PX)
    left = px(8.0)
    items: list[Item] = []
    sites = int((pic.target > 0).sum())
    title = f"{pic.name}: "
    if pic.kind is not None:
        title += f"{pic.kind}" + (f" ({pic.engine})" if pic.engine else "") + ", "
    title += f"{_count(sites, 'site')}, {_count(int(pic.heights.sum()), 'block')}"
    max_chars = int((width_px - 2 * left) / (0.52 * font))
    if len(title) > max_chars:
        title = title[: max(0, max_chars - 1)] + "~"
    items.append(Text(left, top_px + px(10), title, font, c.INK, anchor="start", cls="legend"))

    # height scale: one swatch per height, labels below where they do not crowd
    row_y = top_px + px(20)
    label = "height"
    items.append(Text(left, row_y + px(10), label, font, c.INK, anchor="start", cls="legend"))
    x0 = left + text_width_px(label, font) + px(8)
    max_h = max(pic.max_height, 1)
    room = width_px - x0 - px(12)
    # one swatch per height while each gets 2 px; beyond that, evenly spaced heights from 1 to
    # the top (a tall structure's scale must still end at its top height, inside the picture)
    n = max(2, min(max_h, int(room // 2))) if max_h > 1 else 1
    shown = [1 + round(i * (max_h - 1) / (n - 1)) for i in range(n)] if n > 1 else [1]
    swatch = min(px(18.0), room / n)
    label_every = 1
    while label_every * swatch < text_width_px(str(max_h), font - px(2)) + px(5):
        label_every += 1
    labelled = set(range(0, n, label_every))
    if n - 1 not in labelled:
        # the top height always gets its label; the one before goes if they would touch
        labelled.discard(max(labelled))
        labelled.add(n - 1)
    for i, h in enumerate(shown):
        sx = x0 + i * swatch
        items.append(Rect(_round(sx), row_y, _round(swatch), px(12), c.height_colour(h, max_h),
                          cls="legend-swatch"))
        if i in labelled:
            items.append(Text(_round(sx + swatch / 2), row_y + px(20), str(h), font - px(2),
                              c.INK, cls="legend"))

    # key to the marks present in this picture
    key_y = top_px + px(62)
    x = left
    keys: list[tuple[str, str]] = []
    if pic.entry is not None:
        keys.append(("entry", "entry"))
    if pic.exits:
        keys.append(("exit", f"exit{'s' if len(pic.exits) > 1 else ''}"))
    if splits:
        keys.append(("split", "split"))
    if merges:
        keys.append(("merge", "merge"))
    temp_count = int(pic.temporary.sum())
    if temp_count:
        keys.append(("temporary", f"temporary ({temp_count})"))
    if flow:
        keys.append(("flow", "flow (cells too small for one arrow per edge)"))
    if pic.removal_paths:
        keys.append(("removal", "removal path"))
    for kind, text in keys:
        if kind == "entry":
            items.append(Circle(x + px(6), key_y, px(4), c.ENTRY, cls="legend"))
        elif kind == "exit":
            items.append(Circle(x + px(6), key_y, px(4), "#ffffff", c.EXIT, px(1.5),
                                cls="legend"))
        elif kind in ("split", "merge"):
            items.append(Rect(x + px(1), key_y - px(5), px(10), px(10), None,
                              c.SPLIT if kind == "split" else c.MERGE, px(2.5), cls="legend"))
        elif kind == "flow":
            items.append(Arrow(x, key_y, x + px(12), key_y, c.INK, px(1.5), px(5),
                               cls="legend"))
        elif kind == "removal":
            items.append(Arrow(x, key_y, x + px(12), key_y, c.REMOVAL, px(2.0), px(5.0),
                               cls="legend"))
        else:
            items.append(Rect(x, key_y - px(6), px(12), px(12), c.GRID_EMPTY, c.GRID_LINE, px(1),
                              cls="legend"))
            items.append(Hatch(x, key_y - px(6), px(12), px(12), c.HATCH, px(3.0), cls="legend"))
        items.append(Text(x + px(16), key_y, text, font, c.INK, anchor="start", cls="legend"))
        x += px(16) + text_width_px(text, font) + px(12)
    return items
