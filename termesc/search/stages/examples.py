"""Generated structures with an ordering obstacle (Vittoria's, in small), for tests and benchmarks.

Each *cell* is a high block (a wall, a spire, or an arch of heights) with a ramp down to the ground
on its far side, and a low ridge hugging its near corner: an L of height ``ridge`` on
ground one lower. At the corner the wall site's two walkable neighbours are wall sites, and its
other two are ridge sites that nothing reaches from the wall at the ridge's level (the ridge
touches the wall only across a cliff, and the ground beside it is lower), so by the no-sandwich
rule both wall neighbours must come after the corner and nothing can come before it: no
structpath exists (the forced-edge proof of docs/graph-mode.md). Cells are tiled on a grid of
ground to reach a size.

>>> heights = wall_cell(4, 4, 4)
>>> heights.shape, int(heights.max())
((7, 10), 4)
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

IntArray = npt.NDArray[np.int64]

#: The ridge's height; the ground around a cell is one lower.
RIDGE = 2


def wall_cell(width: int, depth: int, wall: int, *, arch: bool = False) -> IntArray:
    """One cell: a block ``width`` x ``depth`` of height ``wall`` (with ``arch``, heights that
    rise by one a column from ``RIDGE + 2`` at the corner to ``wall`` and fall again), its ramp
    (as wide as the block), and the ridge."""
    if wall < RIDGE + 2 or width < 2 or depth < 2:
        raise ValueError("a cell needs wall >= RIDGE + 2, width >= 2 and depth >= 2")
    a, b, c = 2, 2 + width - 1, depth - 1
    profile = [wall] * width
    if arch:
        low = RIDGE + 2
        profile = [min(wall, low + i, low + width - 1 - i) for i in range(width)]
    end = profile[-1]
    grid = np.full((depth + 3, b + end + 1), RIDGE - 1, dtype=np.int64)
    grid[0:c + 1, a:b + 1] = np.array(profile, dtype=np.int64)[None, :]
    for k in range(1, end):
        grid[0:c + 1, b + k] = end - k
    grid[0:c + 2, a - 1] = RIDGE
    grid[c + 1, a - 1:b + 1] = RIDGE
    return grid


def tiled(cell: IntArray, columns: int, rows: int) -> IntArray:
    """``columns`` x ``rows`` copies of ``cell`` on ground of height ``RIDGE - 1``, a row of
    ground between them (so each copy keeps its own obstacle)."""
    depth, width = cell.shape
    grid = np.full((rows * (depth + 1), columns * (width + 1)), RIDGE - 1, dtype=np.int64)
    for j in range(rows):
        for i in range(columns):
            y, x = j * (depth + 1), i * (width + 1)
            grid[y:y + depth, x:x + width] = cell
    return grid


#: The generated families: name -> (cell, what it is).
FAMILIES: dict[str, tuple[IntArray, str]] = {
    "wall": (wall_cell(8, 2, 6), "a thin high wall (8 x 2, height 6) beside a ridge"),
    "spire": (wall_cell(2, 2, 7), "a spire (2 x 2, height 7) beside a ridge"),
    "arch": (wall_cell(7, 3, 7, arch=True), "an arch of heights 4-7-4 (7 x 3) beside a ridge"),
}


def generated(family: str, copies: tuple[int, int]) -> IntArray:
    """The heights of ``family`` tiled ``copies`` = (columns, rows) times."""
    return tiled(FAMILIES[family][0], *copies)
