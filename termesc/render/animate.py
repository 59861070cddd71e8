"""Animated GIF of a simulation: heights changing, robots as marks, the file size bounded.

Each frame is the top view of the grid padded by one cell (robots on the ground walk there),
drawn straight into a fixed palette so every frame shares one colour table and the output is the
same bytes for the same frames. Carrying robots are filled red, empty ones hollow.

>>> import numpy as np, os, tempfile
>>> from termesc.simulate.frames import Frame, RobotMark
>>> doc = {"structure": {"name": "row", "heights": [[1, 1]]}, "kind": "path",
...        "entry": [0, 0], "exits": [[1, 0]], "edges": [[[0, 0], [1, 0]]]}
>>> frames = [Frame(0, np.array([[1, 0]]), (RobotMark(0, -1, 0, True, False),)),
...           Frame(3, np.array([[1, 1]]), (RobotMark(0, 2, 0, False, False),))]
>>> write_gif(frames, doc, os.path.join(tempfile.mkdtemp(), "run.gif"))
2
"""

from __future__ import annotations

import io
import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt
from PIL import Image, ImageDraw

from termesc.errors import InputError, UsageError
from termesc.fileio import atomic_write_bytes
from termesc.render import colours as c
from termesc.render.model import PictureInput, picture_input
from termesc.render.raster import font
from termesc.simulate.frames import Frame

HEADER_PX = 18
FRAME_MS = 80
LAST_FRAME_MS = 1500
#: Default cell size: the padded grid's longer side aims at this many pixels.
TARGET_PX = 480
MIN_CELL_PX = 3
MAX_CELL_PX = 32
#: When the file is too big, frames are dropped down to this many before cells shrink.
MIN_FRAMES_BEFORE_SHRINKING = 24
#: Cells shrink down to this size before frames are dropped below the minimum above.
MIN_CELL_BEFORE_DROPPING_PX = 3

# palette indices
BG, EMPTY, UNBUILT, LINE, INK, RED, WHITE, FIRST_HEIGHT = range(8)
MAX_SHADES = 240


def default_gif_cell_px(width: int, depth: int) -> int:
    """Cell size for a ``width`` x ``depth`` grid (padded by one cell on each side).

    The padded grid gets about the area of a :data:`TARGET_PX` square, its longer side at most
    four times that: a long thin wall gets cells big enough to see its robots.

    >>> default_gif_cell_px(3, 3), default_gif_cell_px(82, 65), default_gif_cell_px(200, 1)
    (32, 6, 9)
    """
    longest = max(width, depth) + 2
    by_area = math.isqrt(TARGET_PX * TARGET_PX // ((width + 2) * (depth + 2)))
    by_side = max(4 * TARGET_PX // longest, TARGET_PX // longest)
    return max(MIN_CELL_PX, min(MAX_CELL_PX, by_area, by_side))


def gif_size(width: int, depth: int, cell_px: int) -> tuple[int, int]:
    """Pixel size of each frame: the grid padded by one cell, and a header line above."""
    return ((width + 2) * cell_px, (depth + 2) * cell_px + HEADER_PX)


@dataclass(frozen=True)
class _Palette:
    flat: list[int]
    shades: int  # how many height shades follow FIRST_HEIGHT

    def height_index(self, height: npt.NDArray[np.int64], max_height: int) -> npt.NDArray[Any]:
        if max_height <= self.shades:
            return FIRST_HEIGHT + height - 1
        scaled = (height - 1) * (self.shades - 1) // max(max_height - 1, 1)
        return FIRST_HEIGHT + scaled


def _palette(max_height: int) -> _Palette:
    fixed = [c.BACKGROUND, c.GRID_EMPTY, c.UNBUILT, "#ffffff", c.INK, c.ROBOT_CARRYING,
             c.ROBOT_EMPTY]
    shades = max(1, min(max_height, MAX_SHADES))
    if max_height <= MAX_SHADES:
        heights = [c.height_colour(h, max_height) for h in range(1, shades + 1)]
    else:
        heights = [c.height_colour(1 + round(i * (max_height - 1) / (shades - 1)), max_height)
                   for i in range(shades)]
    flat: list[int] = []
    for colour in fixed + heights:
        flat.extend(c.hex_to_rgb(colour))
    flat.extend([0, 0, 0] * (256 - len(flat) // 3))
    return _Palette(flat, shades)


def _frame_image(frame: Frame, pic: PictureInput, cell: int, palette: _Palette,
                 index: int) -> Image.Image:
    heights = np.asarray(frame.heights, dtype=np.int64)
    if heights.shape != pic.target.shape:
        raise ValueError(f"frame {index} (step {frame.step}) has heights of shape "
                         f"{heights.shape}, the structure is {pic.target.shape}")
    target = pic.target
    grid = np.full(target.shape, EMPTY, dtype=np.int64)
    grid[target > 0] = UNBUILT
    built = heights > 0
    grid[built] = palette.height_index(heights[built], pic.max_height)
    padded = np.full((pic.depth + 2, pic.width + 2), BG, dtype=np.uint8)
    padded[1:-1, 1:-1] = grid.astype(np.uint8)
    pixels = np.repeat(np.repeat(padded, cell, axis=0), cell, axis=1)
    if cell >= 6:
        # thin cell borders inside the grid, so neighbouring equal heights stay apart
        inner = pixels[cell:-cell, cell:-cell]
        inner[::cell, :] = LINE
        inner[:, ::cell] = LINE
    standing = heights > pic.heights  # temporary blocks in place now: hatched, as in the top view
    if cell >= 4 and standing.any():
        offsets = np.add.outer(np.arange(cell), np.arange(cell)) % max(3, cell // 3) == 0
        for y, x in zip(*np.nonzero(standing), strict=True):
            block = pixels[(y + 1) * cell:(y + 2) * cell, (x + 1) * cell:(x + 2) * cell]
            block[offsets] = INK
    width_px, height_px = gif_size(pic.width, pic.depth, cell)
    full = np.full((height_px, width_px), BG, dtype=np.uint8)
    full[HEADER_PX:, :] = pixels
    image = Image.fromarray(full, mode="P")
    image.putpalette(palette.flat)
    draw = ImageDraw.Draw(image)

    # robots: several on one cell are spread over its quarters
    by_cell: dict[tuple[int, int], list[int]] = {}
    for i, mark in enumerate(frame.robots):
        by_cell.setdefault((mark.x, mark.y), []).append(i)
    for (x, y), members in sorted(by_cell.items()):
        cx = (x + 1.5) * cell
        cy = HEADER_PX + (y + 1.5) * cell
        crowded = len(members) > 1
        r = cell * (0.26 if crowded else 0.32)
        for k, i in enumerate(members):
            mark = frame.robots[i]
            ox = oy = 0.0
            if crowded:
                angle = 2 * math.pi * k / len(members)
                ox, oy = 0.22 * cell * math.cos(angle), 0.22 * cell * math.sin(angle)
            box = (cx + ox - r, cy + oy - r, cx + ox + r, cy + oy + r)
            draw.ellipse(box, fill=RED if mark.has_block else WHITE, outline=INK,
                         width=max(1, round(cell / 12)))

    carrying = sum(1 for m in frame.robots if m.has_block)
    blocks = int(heights.sum())
    total = int(target.sum())
    f = font(12)
    parts = [f"step {frame.step}", f"blocks {blocks}/{total}",
             f"carrying {carrying}/{len(frame.robots)}"]
    if pic.temporary.any():
        parts.insert(2, f"temporary {int((heights - pic.heights).clip(min=0).sum())}/"
                        f"{int(pic.temporary.sum())}")
    text = parts[0]
    for part in parts[1:]:
        longer = f"{text}   {part}"
        if draw.textlength(longer, font=f) > width_px - 8:
            break
        text = longer
    draw.text((4, HEADER_PX / 2), text, fill=INK, font=f, anchor="lm")
    return image


def _encode(images: list[Image.Image]) -> bytes:
    buffer = io.BytesIO()
    durations = [FRAME_MS] * len(images)
    durations[-1] = LAST_FRAME_MS
    images[0].save(buffer, format="GIF", save_all=True, append_images=images[1:],
                   duration=durations, loop=0, optimize=False)
    return buffer.getvalue()


def _evenly(indices: list[int], keep: int) -> list[int]:
    """``keep`` of ``indices`` spread evenly, the first and the last always kept."""
    if keep >= len(indices):
        return indices
    if keep <= 1:
        return [indices[-1]]
    n = len(indices) - 1
    return sorted({indices[round(i * n / (keep - 1))] for i in range(keep)})


def gif_bytes(frames: list[Frame], pic: PictureInput, *, cell_px: int | None = None,
              max_bytes: int = 5_000_000) -> tuple[bytes, int]:
    """GIF bytes of ``frames`` under ``max_bytes``, and the number of frames they hold."""
    if not frames:
        raise ValueError("an animation needs at least one frame")
    if max_bytes <= 0:
        raise UsageError("E503", "the animation size limit must be positive")
    cell = cell_px if cell_px is not None else default_gif_cell_px(pic.width, pic.depth)
    if cell < 1:
        raise UsageError("E503", f"cell size must be at least 1 pixel, not {cell}")
    palette = _palette(pic.max_height)
    chosen = list(range(len(frames)))
    cache: dict[tuple[int, int], Image.Image] = {}
    while True:
        images = []
        for i in chosen:
            key = (i, cell)
            if key not in cache:
                cache[key] = _frame_image(frames[i], pic, cell, palette, i)
            images.append(cache[key])
        data = _encode(images)
        if len(data) <= max_bytes:
            with Image.open(io.BytesIO(data)) as check:
                return data, int(getattr(check, "n_frames", 1))
        ratio = max_bytes / len(data)
        floor_frames = min(MIN_FRAMES_BEFORE_SHRINKING, len(frames))
        if len(chosen) > floor_frames:
            chosen = _evenly(chosen, max(floor_frames, int(len(chosen) * ratio * 0.9)))
        elif cell > MIN_CELL_BEFORE_DROPPING_PX:
            cell = max(MIN_CELL_BEFORE_DROPPING_PX, min(cell - 1, int(cell * math.sqrt(ratio))))
        elif len(chosen) > 1:
            chosen = _evenly(chosen, max(1, min(len(chosen) - 1, int(len(chosen) * ratio))))
        elif cell > 1:
            cell -= 1
        else:
            raise UsageError("E503", f"even one frame of one-pixel cells takes {len(data)} "
                             f"bytes, more than the limit of {max_bytes}")
        cache = {k: v for k, v in cache.items() if k[1] == cell}


def write_gif(frames: list[Frame], document: dict[str, Any], path: str, *,
              cell_px: int | None = None, max_bytes: int = 5_000_000) -> int:
    """Write an animated GIF of ``frames`` over the structpath ``document``; return frames written.

    When the file would exceed ``max_bytes``, frames are dropped evenly (the first and last are
    kept) down to :data:`MIN_FRAMES_BEFORE_SHRINKING`, then cells shrink, then more frames go.
    """
    if not path.lower().endswith(".gif"):
        # a GIF under another name (out.png) would mislead whatever opens it by its extension
        raise InputError("E006", "animations are written as GIF only: use a .gif output",
                         path=path)
    pic = picture_input(document)
    data, count = gif_bytes(frames, pic, cell_px=cell_px, max_bytes=max_bytes)
    atomic_write_bytes(path, data)
    return count
