"""Pieces every reader shares: the parsed record, text decoding, cells and voxel columns."""

from __future__ import annotations

import re
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from termesc.errors import InputError
from termesc.structure import IntArray, Site

#: The tallest column any reader accepts; taller is almost surely a typo or a corrupt file.
MAX_HEIGHT = 4096
#: The widest or deepest grid any reader accepts.
MAX_SIDE = 4096


@dataclass(frozen=True)
class Parsed:
    """What a reader found, before it becomes a :class:`~termesc.structure.Structure`."""

    heights: IntArray
    temporary: IntArray | None = None
    entry: Site | None = None
    name: str | None = None
    description: str = ""
    #: Where cell ``(x, y)`` is written (1-based line and column), for text formats; lets
    #: structure-level errors (disconnected, bad entry) point into the file.
    locate_cell: Callable[[int, int], tuple[int | None, int | None]] | None = None


#: A function giving the place of a voxel ``(x, y, z)`` as InputError keyword arguments.
Locate = Callable[[int, int, int], dict[str, Any]]


def decode_text(data: bytes, path: str) -> str:
    """UTF-8 text without a byte-order mark, or E004 naming the line of the bad byte."""
    if data.startswith(b"\xef\xbb\xbf"):
        data = data[3:]
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = data.count(b"\n", 0, exc.start) + 1
        col = exc.start - (data.rfind(b"\n", 0, exc.start) + 1) + 1
        raise InputError(
            "E004",
            f"not UTF-8 text: byte 0x{data[exc.start]:02x} at offset {exc.start}",
            path=path, line=line, col=col,
        ) from exc


HEADER = re.compile(r"^\s*#\s*(name|description)\s*:\s?(.*?)\s*$", re.IGNORECASE)


def header_field(line: str) -> tuple[str, str] | None:
    """``# name: X`` or ``# description: Y`` header comment, as ``(key, value)``."""
    match = HEADER.match(line)
    if match is None:
        return None
    return match.group(1).lower(), match.group(2)


CELL = re.compile(r"^(?:(\.)|(\d+))(?:\+(\d+))?(\*)?$")


@dataclass(frozen=True)
class Cell:
    """One height-map cell: permanent height, temporary blocks on top, fixed-entry mark."""

    height: int
    temporary: int = 0
    is_entry: bool = False


def parse_cell(token: str, path: str, line: int, col: int) -> Cell:
    """Parse ``.``, ``3``, ``3+2``, ``1*`` or ``0+2``; raise with the token's place."""
    match = CELL.match(token)
    if match is None:
        if re.fullmatch(r"-\d+.*", token):
            raise InputError("E103", f"negative height {token!r}", path=path, line=line,
                             col=col)
        if re.fullmatch(r"[.\d]+[+*].*|[+*].*", token):
            raise InputError(
                "E104",
                f"bad cell {token!r}: write H, H+T (T temporary blocks on H) or H* (entry)",
                path=path, line=line, col=col,
            )
        raise InputError("E101", f"not an integer height: {token!r}", path=path, line=line,
                         col=col)
    dot, digits, temp, star = match.groups()
    height = 0 if dot else int(digits)
    temporary = int(temp) if temp else 0
    if height > MAX_HEIGHT or temporary > MAX_HEIGHT:
        raise InputError("E107", f"height {token!r} is above the limit of {MAX_HEIGHT}",
                         path=path, line=line, col=col)
    return Cell(height, temporary, star is not None)


def format_cell(height: int, temporary: int, is_entry: bool, zero: str) -> str:
    """The text form of a cell, the inverse of :func:`parse_cell`.

    >>> format_cell(3, 2, False, "."), format_cell(1, 0, True, "."), format_cell(0, 0, False, ".")
    ('3+2', '1*', '.')
    """
    text = zero if height == 0 and temporary == 0 else str(height)
    if temporary:
        text += f"+{temporary}"
    if is_entry:
        text += "*"
    return text


@dataclass(frozen=True)
class PlacedCell:
    cell: Cell
    line: int
    col: int


def grid_to_parsed(rows: list[list[PlacedCell]], path: str, *, name: str | None,
                   description: str) -> Parsed:
    """Rows of placed cells (already checked for equal length) into heights and the entry."""
    if not rows:
        raise InputError("E201", "empty structure: no rows of cells", path=path)
    heights = np.array([[c.cell.height for c in row] for row in rows], dtype=np.int64)
    temporary = np.array([[c.cell.temporary for c in row] for row in rows], dtype=np.int64)
    entries = [(x, y, c) for y, row in enumerate(rows) for x, c in enumerate(row)
               if c.cell.is_entry]
    if len(entries) > 1:
        _, _, second = entries[1]
        raise InputError(
            "E108",
            f"more than one fixed entry ({len(entries)} cells marked '*'); mark only one",
            path=path, line=second.line, col=second.col,
        )
    entry = (entries[0][0], entries[0][1]) if entries else None
    check_side(heights.shape, path)

    def locate_cell(x: int, y: int) -> tuple[int | None, int | None]:
        cell = rows[y][x]
        return cell.line, cell.col

    return Parsed(heights, temporary if temporary.any() else None, entry, name, description,
                  locate_cell)


def check_side(shape: tuple[int, ...], path: str, where: str | None = None) -> None:
    if any(n > MAX_SIDE for n in shape):
        raise InputError("E107", f"grid of {shape} is larger than {MAX_SIDE} on a side",
                         path=path, where=where)


def voxels_to_parsed(occupancy: npt.NDArray[np.int64], path: str, locate: Locate, *,
                     name: str | None = None, description: str = "") -> Parsed:
    """Occupancy ``[z][y][x]`` (0 empty, 1 permanent, 2 temporary), bottom first, to heights.

    Every column must be solid from the ground up (E203, naming the lowest hanging voxel), and
    temporary blocks may only sit on top of the permanent ones (E206).

    >>> occ = np.array([[[1, 1]], [[2, 0]]])
    >>> p = voxels_to_parsed(occ, "x", lambda x, y, z: {})
    >>> p.heights.tolist(), p.temporary.tolist()
    ([[1, 1]], [[1, 0]])
    """
    depth_z = occupancy.shape[0]
    check_side(occupancy.shape, path)
    filled = occupancy > 0
    # A column is solid when its filled count equals the index of its top voxel plus one.
    counts = filled.sum(axis=0)
    solid = np.all(filled == (np.arange(depth_z)[:, None, None] < counts[None, :, :]), axis=0)
    if not solid.all():
        ys, xs = np.nonzero(~solid)
        # The first offender in row-major order; name its lowest voxel above a gap.
        x, y = int(xs[0]), int(ys[0])
        column = filled[:, y, x]
        gap = int(np.argmin(column))
        z = gap + int(np.argmax(column[gap:]))
        raise InputError(
            "E203",
            f"overhanging voxel (x={x}, y={y}, z={z}): the cell below it (z={z - 1}) is empty",
            path=path, **locate(x, y, z),
        )
    permanent = occupancy == 1
    temp = occupancy == 2
    heights = permanent.sum(axis=0).astype(np.int64)
    temporary = temp.sum(axis=0).astype(np.int64)
    # Permanent voxels must all lie below the temporary ones of their column.
    bad = permanent & (np.arange(depth_z)[:, None, None] >= heights[None, :, :])
    if bad.any():
        zs, ys, xs = np.nonzero(bad)
        order = np.lexsort((zs, xs, ys))[0]
        x, y, z = int(xs[order]), int(ys[order]), int(zs[order])
        raise InputError(
            "E206",
            f"permanent block (x={x}, y={y}, z={z}) sits on a temporary block; "
            "temporary blocks go on top",
            path=path, **locate(x, y, z),
        )
    return Parsed(heights, temporary if temporary.any() else None, None, name, description)


def heights_to_voxels(heights: IntArray, temporary: IntArray | None) -> npt.NDArray[np.int8]:
    """The inverse of :func:`voxels_to_parsed`: occupancy ``[z][y][x]`` with 1 and 2."""
    temp = temporary if temporary is not None else np.zeros_like(heights)
    top = int((heights + temp).max()) if heights.size else 0
    z = np.arange(top)[:, None, None]
    occ = np.zeros((top, *heights.shape), dtype=np.int8)
    occ[z < heights[None]] = 1
    occ[(z >= heights[None]) & (z < (heights + temp)[None])] = 2
    return occ
