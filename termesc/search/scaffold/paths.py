"""Build paths over a staircase and the part it serves, made directly when the part is a
rectangle: up one lane, over the whole part from one lane top's neighbour to the other's, down
the other lane. Towers and plateaus of any size get their path at once this way; every other
shape goes to the single-path engines.
"""

from __future__ import annotations

from termesc.structure import Site


def rectangle_tour(cells: set[Site], start: Site, end: Site) -> list[Site] | None:
    """A walk over every cell of a full rectangle from corner ``start`` to its neighbour ``end``
    (each cell once), or None when the shape or the ends do not allow it.

    >>> rectangle_tour({(0, 0), (1, 0), (0, 1), (1, 1)}, (0, 0), (0, 1))
    [(0, 0), (1, 0), (1, 1), (0, 1)]
    """
    xs = [c[0] for c in cells]
    ys = [c[1] for c in cells]
    x0, x1, y0, y1 = min(xs), max(xs), min(ys), max(ys)
    width, depth = x1 - x0 + 1, y1 - y0 + 1
    if width * depth != len(cells) or width * depth % 2 or min(width, depth) < 2:
        return None
    if abs(start[0] - end[0]) + abs(start[1] - end[1]) != 1:
        return None
    # map the rectangle so that start is (0, 0) and end is (0, 1): flips, then a transpose
    flip_x = start[0] == x1
    flip_y = start[1] == y1
    if start[0] not in (x0, x1) or start[1] not in (y0, y1):
        return None

    def to_local(c: Site) -> Site:
        x = x1 - c[0] if flip_x else c[0] - x0
        y = y1 - c[1] if flip_y else c[1] - y0
        return x, y

    def to_grid(c: Site, transposed: bool) -> Site:
        x, y = (c[1], c[0]) if transposed else c
        return (x1 - x if flip_x else x0 + x, y1 - y if flip_y else y0 + y)

    local_end = to_local(end)
    transposed = local_end == (1, 0)
    w, d = (depth, width) if transposed else (width, depth)
    if (local_end[1], local_end[0]) != (0, 1) and local_end != (0, 1):
        return None
    tour: list[Site] = [(x, 0) for x in range(w)]
    if (w - 1) % 2 == 1:  # snake the columns w-1 .. 1 over rows 1 .. d-1, ending at the bottom
        for i, x in enumerate(range(w - 1, 0, -1)):
            rows = range(1, d) if i % 2 == 0 else range(d - 1, 0, -1)
            tour += [(x, y) for y in rows]
    elif (d - 1) % 2 == 1:  # snake the rows 1 .. d-1 over columns w-1 .. 1, ending at column 1
        for i, y in enumerate(range(1, d)):
            cols = range(w - 1, 0, -1) if i % 2 == 0 else range(1, w)
            tour += [(x, y) for x in cols]
    else:
        return None
    tour += [(0, y) for y in range(d - 1, 0, -1)]
    return [to_grid(c, transposed) for c in tour]
