"""Isometric block view (PNG): permanent and temporary blocks in different colours, the
temporary ones hatched as in the top view.

A structpath is drawn on the blocks' tops (an arrow per edge, the entry filled red and the
exits white) from tiles of PATH_MIN_CELL_PX up. Columns are drawn back to front (painter's
order on ``x + y``); each column is three faces (top, front, side) split where temporary
blocks start, not one polygon per block, and a side face is drawn only above the neighbour
that hides its lower part. Block seams are drawn when blocks are big enough to show them.
Projection: ``sx = (x - y) * a``, ``sy = (x + y) * a / 2 - z * a`` where ``a`` is half the
tile width (``cell_px // 2``).

>>> iso_size(3, 2, 4, 16)
(56, 68)
"""

from __future__ import annotations

import math

import numpy as np
from PIL import Image, ImageDraw

from termesc.render import colours as c
from termesc.render.model import PictureInput

#: Default drawing aims at about this many pixels on the image's longer side.
TARGET_PX = 1400
MIN_CELL_PX = 4
MAX_CELL_PX = 64
#: Block seams are drawn when a block is at least this many pixels tall.
SEAMS_MIN_PX = 5


def default_iso_cell_px(width: int, depth: int, max_height: int) -> int:
    """Tile width (even) so the image stays near :data:`TARGET_PX` pixels.

    >>> default_iso_cell_px(3, 3, 3), default_iso_cell_px(82, 65, 38)
    (64, 18)
    """
    # width ~ (W + D) a, height ~ (W + D) a / 2 + H a, with a = cell / 2
    span = max(width + depth, (width + depth) / 2 + max_height, 1)
    a = int(TARGET_PX // span)
    return max(MIN_CELL_PX, min(MAX_CELL_PX, 2 * a))


def _half(cell_px: int) -> int:
    return max(2, cell_px // 2)


def iso_size(width: int, depth: int, max_height: int, cell_px: int) -> tuple[int, int]:
    """Pixel size of the iso view: (W + D) a + 2m by (W + D) a/2 + H a + 2m, m = a."""
    a = _half(cell_px)
    b = a // 2
    margin = a
    return ((width + depth) * a + 2 * margin, (width + depth) * b + max_height * a + 2 * margin)


def iso_image(pic: PictureInput, cell_px: int | None = None) -> Image.Image:
    """Draw the blocks of ``pic`` (target heights, temporary blocks on top) in isometric view."""
    cell = cell_px if cell_px is not None else default_iso_cell_px(
        pic.width, pic.depth, pic.max_height)
    if cell < 1:
        raise ValueError("cell_px must be at least 1")
    a = _half(cell)
    b = a // 2
    zpx = a
    size = iso_size(pic.width, pic.depth, pic.max_height, cell)
    image = Image.new("RGB", size, c.hex_to_rgb(c.BACKGROUND))
    draw = ImageDraw.Draw(image)
    ox = a + pic.depth * a
    oy = a + pic.max_height * zpx

    def pt(x: float, y: float, z: float) -> tuple[float, float]:
        return (ox + (x - y) * a, oy + (x + y) * b - z * zpx)

    w, d = pic.width, pic.depth
    draw.polygon([pt(0, 0, 0), pt(w, 0, 0), pt(w, d, 0), pt(0, d, 0)],
                 fill=c.hex_to_rgb(c.ISO_GROUND))
    perm = pic.heights
    target = pic.target
    rgb = {name: tuple(c.hex_to_rgb(v) for v in faces)
           for name, faces in (("p", c.ISO_PERMANENT), ("t", c.ISO_TEMPORARY))}
    edge = c.hex_to_rgb(c.ISO_EDGE)
    hatch = c.hex_to_rgb(c.ISO_HATCH)
    seams = zpx >= SEAMS_MIN_PX
    padded = np.zeros((d + 2, w + 2), dtype=np.int64)
    padded[1:-1, 1:-1] = target

    order = sorted(((x, y) for y in range(d) for x in range(w) if target[y, x] > 0),
                   key=lambda s: (s[0] + s[1], s[0]))
    # the structpath on the tops: an edge is drawn right after the later of its two columns,
    # so that the columns in front of it (drawn later) hide it as they hide the blocks
    rank = {site: k for k, site in enumerate(order)}
    edges_after: dict[int, list[tuple[tuple[int, int], tuple[int, int]]]] = {}
    if draws_path(pic, cell):
        for tail, head in pic.edges:
            edges_after.setdefault(max(rank[tail], rank[head]), []).append((tail, head))

    def top_centre(site: tuple[int, int]) -> tuple[float, float]:
        return pt(site[0] + 0.5, site[1] + 0.5, int(target[site[1], site[0]]))

    ink = c.hex_to_rgb(c.INK)
    path_px = max(1, a // 5)
    marks: dict[tuple[int, int], tuple[int, int, int]] = {
        site: c.hex_to_rgb("#ffffff") for site in pic.exits}
    if pic.entry is not None:
        marks[pic.entry] = c.hex_to_rgb(c.ENTRY)
    for k, (x, y) in enumerate(order):
        top = int(target[y, x])
        p = int(perm[y, x])
        # the +y face (lower left) is hidden below the +y neighbour's top, likewise for +x
        for face, lo in ((1, int(padded[y + 2, x + 1])), (2, int(padded[y + 1, x + 2]))):
            if lo >= top:
                continue
            for z0, z1, key in ((lo, min(p, top), "p"), (max(lo, p), top, "t")):
                if z1 <= z0:
                    continue
                if face == 1:
                    quad = [pt(x, y + 1, z0), pt(x + 1, y + 1, z0), pt(x + 1, y + 1, z1),
                            pt(x, y + 1, z1)]
                else:
                    quad = [pt(x + 1, y + 1, z0), pt(x + 1, y, z0), pt(x + 1, y, z1),
                            pt(x + 1, y + 1, z1)]
                draw.polygon(quad, fill=rgb[key][face], outline=edge)
                if key == "t":
                    _hatch(draw, quad, hatch)
            if seams:
                for z in range(lo + 1, top):
                    if face == 1:
                        draw.line([pt(x, y + 1, z), pt(x + 1, y + 1, z)], fill=edge)
                    else:
                        draw.line([pt(x + 1, y + 1, z), pt(x + 1, y, z)], fill=edge)
        key = "t" if top > p else "p"
        quad = [pt(x, y, top), pt(x + 1, y, top), pt(x + 1, y + 1, top), pt(x, y + 1, top)]
        draw.polygon(quad, fill=rgb[key][0], outline=edge)
        if key == "t":
            _hatch(draw, quad, hatch)
        for site_a, site_b in edges_after.get(k, ()):
            _iso_arrow(draw, top_centre(site_a), top_centre(site_b), ink, path_px, a * 0.45)
        if draws_path(pic, cell) and (x, y) in marks:
            cx, cy = top_centre((x, y))
            r = max(2.0, a * 0.22)
            draw.ellipse((cx - r, cy - r / 2, cx + r, cy + r / 2), fill=marks[(x, y)],
                         outline=ink)
    return image


#: The structpath is drawn on the blocks' tops from this tile width up; smaller tiles show the
#: blocks alone (the caller says so).
PATH_MIN_CELL_PX = 8


def draws_path(pic: PictureInput, cell_px: int) -> bool:
    """Whether :func:`iso_image` draws the structpath of ``pic`` at ``cell_px``."""
    return pic.is_structpath and bool(pic.edges) and cell_px >= PATH_MIN_CELL_PX


def _iso_arrow(draw: ImageDraw.ImageDraw, start: tuple[float, float], end: tuple[float, float],
               colour: tuple[int, int, int], width: int, head_px: float) -> None:
    (x1, y1), (x2, y2) = start, end
    length = math.hypot(x2 - x1, y2 - y1)
    if length == 0:
        return
    ux, uy = (x2 - x1) / length, (y2 - y1) / length
    # from a quarter of the way to three quarters: the arrows of a path do not touch
    sx, sy = x1 + ux * length * 0.25, y1 + uy * length * 0.25
    ex, ey = x2 - ux * length * 0.25, y2 - uy * length * 0.25
    head = min(head_px, length * 0.4)
    bx, by = ex - ux * head, ey - uy * head
    draw.line([(sx, sy), (bx, by)], fill=colour, width=width)
    draw.polygon([(ex, ey), (bx - uy * head / 2, by + ux * head / 2),
                  (bx + uy * head / 2, by - ux * head / 2)], fill=colour)


def _hatch(draw: ImageDraw.ImageDraw, quad: list[tuple[float, float]],
           colour: tuple[int, int, int]) -> None:
    """Four lines across a face, parallel to its diagonal from corner 1 to corner 3."""
    q0, q1, q2, q3 = quad

    def lerp(p: tuple[float, float], q: tuple[float, float], f: float) -> tuple[float, float]:
        return (p[0] + (q[0] - p[0]) * f, p[1] + (q[1] - p[1]) * f)

    for f in (0.4, 0.8):
        draw.line([lerp(q0, q1, f), lerp(q0, q3, f)], fill=colour)
        draw.line([lerp(q2, q1, f), lerp(q2, q3, f)], fill=colour)
