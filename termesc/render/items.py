"""The drawing primitives every picture is made of, and the scene that holds them.

One layout feeds both writers (:mod:`termesc.render.svg` and :mod:`termesc.render.raster`): the
top view (:mod:`termesc.render.scene`) and the iso view (:mod:`termesc.render.iso`) are lists
of these items, so an SVG and a PNG of the same input show the same thing at the same pixels.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple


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


class Polygon(NamedTuple):
    """A filled polygon (the faces of the iso view): ``points`` are x, y pairs, flattened."""

    points: tuple[float, ...]
    fill: str
    stroke: str | None = None
    stroke_px: float = 0.0
    cls: str = ""


class Line(NamedTuple):
    """A straight line without a head (block seams, arrow shafts of the iso view)."""

    x1: float
    y1: float
    x2: float
    y2: float
    colour: str
    width_px: float
    cls: str = ""


class Ellipse(NamedTuple):
    """An axis-aligned ellipse (marks lying on the tops of the iso view's blocks)."""

    cx: float
    cy: float
    rx: float
    ry: float
    fill: str
    stroke: str | None = None
    stroke_px: float = 0.0
    cls: str = ""


Item = Rect | Hatch | Arrow | Circle | Text | Polygon | Line | Ellipse


@dataclass(frozen=True)
class Scene:
    width_px: int
    height_px: int
    background: str
    items: tuple[Item, ...]


def text_width_px(text: str, size_px: float) -> float:
    """An estimate of rendered text width, the same for SVG and PNG layouts."""
    return 0.52 * size_px * len(text)


def fit_lines(text: str, width_px: float, size_px: float, lines: int = 1) -> list[str]:
    """``text`` broken at spaces into at most ``lines`` lines that fit ``width_px`` by
    :func:`text_width_px`; where it needs more, the last line is cut and ends in ``~``.

    >>> fit_lines("stage 7 of 9 (removal of staircase 2): removal", 150, 13, 2)
    ['stage 7 of 9 (removal', 'of staircase 2): remo~']
    >>> fit_lines("short", 150, 13, 2)
    ['short']
    """
    import textwrap

    chars = max(1, int(width_px / (0.52 * size_px)))
    out = textwrap.wrap(text, chars, break_long_words=True, break_on_hyphens=False) or [""]
    if len(out) > lines:
        rest = " ".join(out[lines - 1:])
        out = [*out[:lines - 1], rest[:max(0, chars - 1)] + "~"]
    return out




def shifted(item: Item, dx: float, dy: float) -> Item:
    """``item`` moved by ``dx``, ``dy`` pixels (pictures laid side by side, as a contact sheet).

    >>> shifted(Line(0, 0, 1, 1, "#000000", 1.0), 10, 5)[:4]
    (10, 5, 11, 6)
    """
    if isinstance(item, Polygon):
        moved = tuple(v + (dx if k % 2 == 0 else dy) for k, v in enumerate(item.points))
        return item._replace(points=moved)
    if isinstance(item, (Arrow, Line)):
        return item._replace(x1=item.x1 + dx, y1=item.y1 + dy, x2=item.x2 + dx,
                             y2=item.y2 + dy)
    if isinstance(item, (Circle, Ellipse)):
        return item._replace(cx=item.cx + dx, cy=item.cy + dy)
    return item._replace(x=item.x + dx, y=item.y + dy)
