"""From a grid of voxels to TERMES columns: what mesh, Minecraft and binvox readers share.

A reader makes occupancy ``[z][y][x]`` (0 empty, 1 block, 2 temporary block; ``y`` the row of
the top view, ``z`` up) and hands it to :func:`settle`, which lowers it to the ground, applies
the overhang policy and says what it did. Grids are checked against :data:`MAX_VOXELS` before
anything of their size is allocated.

>>> occ = np.zeros((3, 1, 2), dtype=np.int8); occ[1, 0, 0] = occ[2, 0, 0] = occ[1, 0, 1] = 1
>>> grid, facts = settle(occ, "fill", "a", lambda x, y, z: f"voxel({x},{y},{z})")
>>> grid[:, 0, :].tolist(), facts["empty_layers_below"]
([[1, 1], [1, 0]], 1)
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np
import numpy.typing as npt

from termesc.errors import InputError
from termesc.formats._common import MAX_SIDE
from termesc.formats.options import Overhangs

#: The most voxels any reader builds (a 512 x 512 x 512 grid): 128 MiB as bytes.
MAX_VOXELS = 1 << 27
#: For each up axis, the model axes (and signs) that become our x, north and z. Our rows run
#: south (against north). z up: x right, y north; y up: x right, z south; x up: y right, z north.
FRAMES: dict[str, tuple[tuple[int, float], tuple[int, float], tuple[int, float]]] = {
    "z": ((0, 1.0), (1, 1.0), (2, 1.0)),
    "y": ((0, 1.0), (2, -1.0), (1, 1.0)),
    "x": ((1, 1.0), (2, 1.0), (0, 1.0)),
}

Occupancy = npt.NDArray[np.int8]
#: The place of voxel ``(x, y, z)`` (our coordinates) as an error's ``where``.
Where = Callable[[int, int, int], str]
#: Extra words about voxel ``(x, y, z)`` for a message (its place in the file's own axes).
Describe = Callable[[int, int, int], str]


def check_grid(sides: tuple[int, int, int], path: str, what: str, hint: str = "",
               where: str | None = None) -> None:
    """E313 when a grid of ``sides`` blocks would be too large to build (any axis order).

    >>> try:
    ...     check_grid((600, 600, 600), "a.stl", "the grid")
    ... except InputError as err:
    ...     print(err.message)
    the grid would be 600 x 600 x 600 = 216,000,000 voxels, more than the limit of 134,217,728
    """
    count = math.prod(sides)
    text = " x ".join(str(n) for n in sides)
    if any(n > MAX_SIDE for n in sides):
        message = f"{what} would be {text} blocks, more than {MAX_SIDE} on a side"
    elif count > MAX_VOXELS:
        message = (f"{what} would be {text} = {count:,} voxels, more than the limit of "
                   f"{MAX_VOXELS:,}")
    else:
        return
    raise InputError("E313", message + (f"; {hint}" if hint else ""), path=path, where=where)


def settle(occupancy: Occupancy, policy: Overhangs, path: str, where: Where, *,
           describe: Describe | None = None, crop: bool = False,
           empty_message: str = "no blocks") -> tuple[Occupancy, dict[str, Any]]:
    """Lower ``occupancy`` to the ground, apply the overhang ``policy``; the grid and the facts.

    ``crop`` also trims empty rows and columns of the top view. ``where`` gets the voxel's
    place in the structure read, ``describe`` its place in ``occupancy`` as given. A column
    with a gap (an empty voxel below a block) is E203 under the ``error`` policy; ``fill``
    fills every gap with permanent blocks, ``drop`` keeps only the run that stands on the
    ground.
    """
    filled = occupancy > 0
    layers = np.flatnonzero(filled.any(axis=(1, 2)))
    if layers.size == 0:
        raise InputError("E201", f"empty structure: {empty_message}", path=path)
    facts: dict[str, Any] = {"empty_layers_below": int(layers[0])}
    z0, y0, x0 = int(layers[0]), 0, 0
    grid = occupancy[z0:layers[-1] + 1]
    filled = filled[z0:layers[-1] + 1]
    if crop:
        rows = np.flatnonzero(filled.any(axis=(0, 2)))
        cols = np.flatnonzero(filled.any(axis=(0, 1)))
        y0, x0 = int(rows[0]), int(cols[0])
        grid = grid[:, y0:rows[-1] + 1, x0:cols[-1] + 1]
        filled = filled[:, y0:rows[-1] + 1, x0:cols[-1] + 1]
    # a gap: an empty voxel with a block somewhere above it in its column
    above = np.logical_or.accumulate(filled[::-1], axis=0)[::-1]
    gaps = above & ~filled
    gap_columns = gaps.any(axis=0)
    facts["columns_with_gaps"] = int(gap_columns.sum())
    facts["overhangs"] = policy
    if not gap_columns.any():
        return np.ascontiguousarray(grid), facts
    if policy == "error":
        shifted: Describe | None = None
        if describe is not None:
            told = describe

            def shifted(x: int, y: int, z: int) -> str:
                return told(x + x0, y + y0, z + z0)
        _refuse_gap(filled, np.asarray(gap_columns, dtype=bool), path, where, shifted)
    if policy == "fill":
        facts["blocks_filled"] = int(gaps.sum())
        grid = np.where(gaps, np.int8(1), grid).astype(np.int8)
    else:
        standing = np.logical_and.accumulate(filled, axis=0)
        facts["blocks_dropped"] = int((filled & ~standing).sum())
        grid = np.where(standing, grid, np.int8(0)).astype(np.int8)
        if not standing.any():
            raise InputError("E201", "empty structure: no block stands on the ground",
                             path=path)
    return np.ascontiguousarray(grid), facts


def _refuse_gap(filled: npt.NDArray[np.bool_], gap_columns: npt.NDArray[np.bool_], path: str,
                where: Where, describe: Describe | None) -> None:
    """E203 for the first column with a gap (row-major), naming the gap and what hangs."""
    ys, xs = np.nonzero(gap_columns)
    x, y = int(xs[0]), int(ys[0])
    column = filled[:, y, x]
    gap_start = int(np.argmin(column))  # the first empty voxel: a block lies above it
    top_of_gap = gap_start + int(np.argmax(column[gap_start:])) - 1
    hang_start = top_of_gap + 1
    rest = column[hang_start:]
    hang_end = hang_start + (int(np.argmin(rest)) - 1 if not rest.all() else rest.size - 1)
    gap = f"z={gap_start}" if gap_start == top_of_gap else f"z={gap_start}..{top_of_gap}"
    hang = f"z={hang_start}" if hang_start == hang_end else f"z={hang_start}..{hang_end}"
    more = int(gap_columns.sum()) - 1
    extra = f" ({describe(x, y, hang_start)})" if describe is not None else ""
    raise InputError(
        "E203",
        f"column (x={x}, y={y}) has a gap: nothing at {gap} beneath blocks at {hang}{extra}"
        + (f"; {more} more column(s) have gaps" if more else "")
        + ". TERMES columns are solid from the ground: use --overhangs fill (fill beneath) "
          "or --overhangs drop (keep what stands on the ground)",
        path=path, where=where(x, y, hang_start),
    )

