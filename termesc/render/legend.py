"""The legend under a picture: a title, the height scale, and a key to the marks present.

Shared by the top view (:mod:`termesc.render.scene`) and the iso view
(:mod:`termesc.render.iso`), so that both name a structure and scale its heights alike.
"""

from __future__ import annotations

from termesc.render import colours as c
from termesc.render.items import (
    Arrow,
    Circle,
    Hatch,
    Item,
    Rect,
    Text,
    fit_lines,
    text_width_px,
)
from termesc.render.model import PictureInput, Site

LEGEND_FONT_PX = 13
#: The legend's height at its normal size.
LEGEND_PX = 76


def _round(v: float) -> float:
    return round(v, 2)


def _count(n: int, noun: str) -> str:
    """``1 site``, ``3 sites``."""
    return f"{n} {noun}{'' if n == 1 else 's'}"



def legend_items(pic: PictureInput, width_px: int, top_px: float, splits: frozenset[Site],
                 merges: frozenset[Site], scale: float = 1.0, flow: bool = False,
                 temporary_fill: str | None = None, note: str = "",
                 removal: bool = True) -> list[Item]:
    """Three lines: a title, the height scale, and a key to the marks (``scale`` times the
    normal size). ``temporary_fill``: the colour temporary blocks are drawn in (the iso view),
    instead of the top view's hatching; ``note`` ends the title (what the view leaves out);
    ``removal``: whether the removal paths are drawn (a key for them)."""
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
    temp_count = int(pic.temporary.sum())
    if temp_count:
        title += f", {temp_count} temporary"
    if note:
        title += f"; {note}"
    title = fit_lines(title, width_px - 2 * left, font)[0]
    items.append(Text(left, top_px + px(10), title, font, c.INK, anchor="start", cls="legend"))

    # height scale: one swatch per height, labels below where they do not crowd
    row_y = top_px + px(20)
    label = "height"
    items.append(Text(left, row_y + px(10), label, font, c.INK, anchor="start", cls="legend"))
    x0 = left + text_width_px(label, font) + px(8)
    max_h = max(pic.colour_max, 1)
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
    if temp_count:
        keys.append(("temporary", f"temporary ({temp_count})"))
    if flow:
        keys.append(("flow", "flow (cells too small for one arrow per edge)"))
    if pic.removal_paths and removal:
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
        elif temporary_fill is not None:
            items.append(Rect(x, key_y - px(6), px(12), px(12), temporary_fill, c.ISO_EDGE, px(1),
                              cls="legend"))
        else:
            items.append(Rect(x, key_y - px(6), px(12), px(12), c.GRID_EMPTY, c.GRID_LINE, px(1),
                              cls="legend"))
            items.append(Hatch(x, key_y - px(6), px(12), px(12), c.HATCH, px(3.0), cls="legend"))
        items.append(Text(x + px(16), key_y, text, font, c.INK, anchor="start", cls="legend"))
        x += px(16) + text_width_px(text, font) + px(12)
    return items
