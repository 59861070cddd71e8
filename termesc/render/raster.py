"""Pillow drawing of a :class:`~termesc.render.scene.Scene`, and PNG bytes.

Fonts come from ``ImageFont.load_default(size=...)`` (Pillow's bundled scalable font), so no
font file is needed; without FreeType, Pillow's fixed bitmap font is used instead.
"""

from __future__ import annotations

import io
import math
from functools import lru_cache

from PIL import Image, ImageDraw, ImageFont

from termesc.render.colours import hex_to_rgb
from termesc.render.scene import Arrow, Circle, Hatch, Rect, Scene, Text

Font = ImageFont.FreeTypeFont | ImageFont.ImageFont
RGB = tuple[int, int, int]


@lru_cache(maxsize=64)
def font(size_px: float) -> Font:
    """Pillow's default font at about ``size_px`` pixels (bitmap fallback without FreeType)."""
    try:
        return ImageFont.load_default(size=max(1.0, size_px))
    except (TypeError, ImportError, OSError):  # old Pillow or no FreeType
        return ImageFont.load_default()


def _rgb(colour: str) -> RGB:
    return hex_to_rgb(colour)


def _hatch(image: Image.Image, item: Hatch) -> None:
    """Lines x + y = s across the rectangle, ``spacing_px`` apart (perpendicular distance).

    Drawn into a mask of the rectangle's own size, so that thick lines are cut at its edges.
    """
    left, top = round(item.x), round(item.y)
    w, h = max(1, round(item.w)), max(1, round(item.h))
    mask = Image.new("L", (w, h), 0)
    pen = ImageDraw.Draw(mask)
    step = item.spacing_px * math.sqrt(2.0)
    width = max(1, round(item.spacing_px / 7))
    s = step / 2
    while s < w + h:
        # the segment of x + y = s that crosses the mask, extended past it: the mask cuts it
        pen.line([(s + width, -width), (-width, s + width)], fill=255, width=width)
        s += step
    image.paste(_rgb(item.colour), (left, top, left + w, top + h), mask)


def _arrow(draw: ImageDraw.ImageDraw, item: Arrow) -> None:
    dx, dy = item.x2 - item.x1, item.y2 - item.y1
    length = math.hypot(dx, dy)
    colour = _rgb(item.colour)
    if length == 0:
        return
    ux, uy = dx / length, dy / length
    head = min(item.head_px, length)
    half = head * 0.5
    bx, by = item.x2 - ux * head, item.y2 - uy * head
    draw.line([(item.x1, item.y1), (bx + ux * 0.5, by + uy * 0.5)], fill=colour,
              width=max(1, round(item.width_px)))
    draw.polygon([(item.x2, item.y2), (bx - uy * half, by + ux * half),
                  (bx + uy * half, by - ux * half)], fill=colour)


def draw_scene(scene: Scene) -> Image.Image:
    """An RGB image of ``scene``."""
    image = Image.new("RGB", (scene.width_px, scene.height_px), _rgb(scene.background))
    draw = ImageDraw.Draw(image)
    anchors = {"start": "lm", "middle": "mm", "end": "rm"}
    for item in scene.items:
        if isinstance(item, Rect):
            box = (item.x, item.y, item.x + item.w - 1, item.y + item.h - 1)
            if item.fill is not None:
                draw.rectangle(box, fill=_rgb(item.fill))
            if item.stroke is not None and item.stroke_px > 0:
                # SVG strokes are centred on the edge; Pillow draws them inside the box
                half = item.stroke_px / 2
                outer = (box[0] - half, box[1] - half, box[2] + half, box[3] + half)
                draw.rectangle(outer, outline=_rgb(item.stroke),
                               width=max(1, round(item.stroke_px)))
        elif isinstance(item, Hatch):
            _hatch(image, item)
        elif isinstance(item, Arrow):
            _arrow(draw, item)
        elif isinstance(item, Circle):
            box = (item.cx - item.r, item.cy - item.r, item.cx + item.r, item.cy + item.r)
            outline = _rgb(item.stroke) if item.stroke is not None else None
            draw.ellipse(box, fill=_rgb(item.fill), outline=outline,
                         width=max(1, round(item.stroke_px)) if outline else 0)
        else:
            assert isinstance(item, Text)
            f = font(item.size_px)
            anchor = anchors.get(item.anchor, "mm") if isinstance(f, ImageFont.FreeTypeFont) \
                else None
            draw.text((item.x, item.y), item.text, fill=_rgb(item.colour), font=f,
                      anchor=anchor)
    return image


def png_bytes(image: Image.Image) -> bytes:
    """PNG bytes with no time stamp or other varying metadata (same image, same bytes)."""
    buffer = io.BytesIO()
    image.save(buffer, format="PNG", optimize=True)
    return buffer.getvalue()
