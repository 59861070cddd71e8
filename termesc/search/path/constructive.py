"""Constructive paths for the common easy shapes: serpentines (boustrophedons) and ring sweeps.

Each generator proposes whole orders; :func:`candidates` lists them and the engine keeps the
first that :func:`termesc.search.rules.path_violation` accepts, so a candidate that does not fit
the heights is simply skipped. This is what makes 10,000-site rectangles take well under a second.

>>> from termesc.structure import Structure
>>> s = Structure.from_rows([[1, 1, 1], [1, 1, 1]])
>>> next(serpentines(s))
[(0, 0), (1, 0), (2, 0), (2, 1), (1, 1), (0, 1)]
"""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np

from termesc.structure import Site, Structure


def _runs(cells: list[int]) -> list[tuple[int, int]] | None:
    """The sorted coordinates as one interval ``(lo, hi)``, or None if there are gaps."""
    if not cells:
        return []
    lo, hi = cells[0], cells[-1]
    return [(lo, hi)] if hi - lo + 1 == len(cells) else None


def _lines(structure: Structure, by_rows: bool) -> list[tuple[int, int, int]] | None:
    """Each row (or column) of the footprint as one interval: (line, lo, hi); None if not."""
    target = structure.target
    count = structure.depth if by_rows else structure.width
    out: list[tuple[int, int, int]] = []
    for k in range(count):
        line = target[k, :] if by_rows else target[:, k]
        cells = [int(i) for i in line.nonzero()[0]]
        runs = _runs(cells)
        if runs is None:
            return None
        if runs:
            out.append((k, runs[0][0], runs[0][1]))
    return out


def _serpentine(lines: list[tuple[int, int, int]], by_rows: bool,
                first_forward: bool) -> list[Site] | None:
    """Sweep the lines in order, each starting next to where the previous one ended."""
    order: list[Site] = []
    prev_end: int | None = None
    for n, (k, lo, hi) in enumerate(lines):
        if n == 0:
            forward = first_forward
        elif prev_end == lo:
            forward = True
        elif prev_end == hi:
            forward = False
        else:
            return None
        span = range(lo, hi + 1) if forward else range(hi, lo - 1, -1)
        order.extend(((i, k) if by_rows else (k, i)) for i in span)
        prev_end = hi if forward else lo
    return order


def serpentines(structure: Structure) -> Iterator[list[Site]]:
    """Boustrophedons by rows and by columns, from each end and in both first directions."""
    for by_rows in (True, False):
        lines = _lines(structure, by_rows)
        if lines is None:
            continue
        for reverse in (False, True):
            seq = list(reversed(lines)) if reverse else lines
            for first_forward in (True, False):
                order = _serpentine(seq, by_rows, first_forward)
                if order is not None:
                    yield order


def _ring_shape(occupied: np.ndarray) -> tuple[int, int, int, int] | None:
    """For a full bounding box minus one rectangular courtyard strictly inside it, the band
    thicknesses (top, bottom, left, right); else None."""
    depth, width = occupied.shape
    holes = ~occupied
    if not holes.any():
        return None
    ys, xs = holes.nonzero()
    x0, x1, y0, y1 = int(xs.min()), int(xs.max()), int(ys.min()), int(ys.max())
    if int(holes.sum()) != (x1 - x0 + 1) * (y1 - y0 + 1):
        return None
    if x0 == 0 or y0 == 0 or x1 == width - 1 or y1 == depth - 1:
        return None
    return y0, depth - 1 - y1, x0, width - 1 - x1


def _ring_order(width: int, depth: int, top: int, bottom: int, left: int,
                right: int) -> list[Site] | None:
    """A sweep of a rectangular ring, in its own coordinates, or None if its sizes do not fit.

    The left band (with the bottom-left corner) by columns, the bottom band by columns up to the
    first column of the right band, then Gamma-shaped lanes, each a row of the top band joined
    to a column of the right band, alternating direction, the outermost lane ending on a corner.
    """
    if top != right or (width - right - left + 1) % 2 == 0:
        return None
    order: list[Site] = []
    for x in range(left):                      # phase A: must end at the bottom of column left-1
        down = (left - 1 - x) % 2 == 0
        ys = range(top, depth) if down else range(depth - 1, top - 1, -1)
        order.extend((x, y) for y in ys)
    for i, x in enumerate(range(left, width - right + 1)):   # phase B: ends at the top
        ys = range(depth - 1, depth - bottom - 1, -1) if i % 2 == 0 \
            else range(depth - bottom, depth)
        order.extend((x, y) for y in ys)
    up_left = True                             # lane right-1 starts above phase B's end
    for r in range(right - 1, -1, -1):
        col = width - 1 - r
        low = depth - bottom - 1 if r == right - 1 else depth - 1
        lane = [(col, y) for y in range(low, r, -1)] + [(col, r)] + \
            [(x, r) for x in range(col - 1, -1, -1)]
        order.extend(lane if up_left else reversed(lane))
        up_left = not up_left
    return order


def _ring_order_loops(width: int, depth: int, top: int, bottom: int, left: int,
                      right: int) -> list[Site] | None:
    """A second ring sweep, for rings whose top, right and bottom bands are equally thick.

    The left band by columns, then U-shaped lanes (a top row, a right column and a bottom row
    of one ring), innermost first, alternating direction, each joining the next at the left
    edge; the outermost ends on a left corner. It fits rings of any parity.
    """
    k = top
    if not (top == right == bottom) or depth - 2 * k < 1:
        return None
    order: list[Site] = []
    for x in range(left):                      # columns, ending at the bottom of column left-1
        down = (left - 1 - x) % 2 == 0
        ys = range(k, depth - k + 1) if down else range(depth - k, k - 1, -1)
        order.extend((x, y) for y in ys)
    forward = True                             # bottom row -> right column -> top row
    for j in range(k - 1, -1, -1):
        col = width - 1 - j
        first_x = left if j == k - 1 else 0
        lane = [(x, depth - 1 - j) for x in range(first_x, col + 1)] + \
            [(col, y) for y in range(depth - 2 - j, j, -1)] + \
            [(x, j) for x in range(col, -1, -1)]
        order.extend(lane if forward else reversed(lane))
        forward = not forward
    return order


def ring_sweeps(structure: Structure) -> Iterator[list[Site]]:
    """Sweeps of a rectangular courtyard ring, in each of the 8 orientations that fit."""
    x_min, y_min, x_max, y_max = structure.bounding_box
    occupied = structure.target[y_min:y_max + 1, x_min:x_max + 1] > 0
    for transpose in (False, True):
        grid = occupied.T if transpose else occupied
        for flip_x in (False, True):
            for flip_y in (False, True):
                view = grid[::-1 if flip_y else 1, ::-1 if flip_x else 1]
                shape = _ring_shape(view)
                if shape is None:
                    return
                depth, width = view.shape
                for family in (_ring_order, _ring_order_loops):
                    order = family(width, depth, *shape)
                    if order is None:
                        continue
                    out: list[Site] = []
                    for x, y in order:
                        gx = width - 1 - x if flip_x else x
                        gy = depth - 1 - y if flip_y else y
                        if transpose:
                            gx, gy = gy, gx
                        out.append((gx + x_min, gy + y_min))
                    yield out


def candidates(structure: Structure) -> Iterator[tuple[str, list[Site]]]:
    """Every constructive order with its family name, cheapest first."""
    for order in serpentines(structure):
        yield "serpentine", order
    for order in ring_sweeps(structure):
        yield "ring sweep", order
