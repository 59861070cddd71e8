"""Heights on the grid and the cells that stand: helpers the fills and the plan by
construction share (:mod:`.fill`, :mod:`.sure`), and the staircase removal
(:mod:`.helped`).

``lifted`` raises heights to the lowest with no step of more than a block between neighbours
(the envelope), ``spill`` gives the height water would stand at, ``trenches`` the cells
between two neighbours more than 2 above them; ``parts_nothing`` and ``keeps_joined`` say
whether a cell's going leaves what stands joined (robots find a removal path's start by
walking round the marker's part of the structure), and ``marker_part`` is that part.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable, Iterator
from typing import Any

import numpy as np
import numpy.typing as npt

from termesc.structure import OFFSETS, Site, steps_within

IntArray = npt.NDArray[np.int64]


def lifted(h: IntArray) -> IntArray:
    """``h`` raised to the lowest heights with no step of more than a block between
    neighbours: each cell the most, over the cells, of their height less their distance."""
    full = h.copy()
    while True:
        raised = with_sides(full, full - 1, np.maximum)
        if (raised == full).all():
            return full
        full = raised


def spill(h: IntArray) -> IntArray:
    """The height water would stand at on each cell of ``h``: the least, over the ways from
    the cell to the grid's edge, of the highest cell on the way (the cell's own included)."""
    w = np.full_like(h, int(h.max()) + 1)
    w[0, :], w[-1, :], w[:, 0], w[:, -1] = h[0, :], h[-1, :], h[:, 0], h[:, -1]
    while True:
        low = np.maximum(with_sides(w, w, np.minimum), h)
        if (low == w).all():
            return w
        w = low


def with_sides(a: IntArray, side: IntArray, op: Callable[..., Any]) -> IntArray:
    """``a`` combined by ``op`` (np.maximum or np.minimum) with ``side`` shifted one cell
    each way along both axes: each cell against its four neighbours' values."""
    out = a.copy()
    out[1:, :] = op(out[1:, :], side[:-1, :])
    out[:-1, :] = op(out[:-1, :], side[1:, :])
    out[:, 1:] = op(out[:, 1:], side[:, :-1])
    out[:, :-1] = op(out[:, :-1], side[:, 1:])
    return out


def trenches(h: IntArray) -> npt.NDArray[np.bool_]:
    """The cells standing between two neighbours on one axis more than 2 above them (a
    neighbour beyond the grid's edge counts as none)."""
    padded = np.pad(h, 1, constant_values=np.iinfo(np.int64).min)
    over = h + 2
    across = (padded[1:-1, :-2] > over) & (padded[1:-1, 2:] > over)
    along = (padded[:-2, 1:-1] > over) & (padded[2:, 1:-1] > over)
    return np.asarray(across | along)


def sides(c: Site) -> Iterator[Site]:
    """The four cells beside ``c``, N, E, S, W."""
    return ((c[0] + dx, c[1] + dy) for dx, dy in OFFSETS)


#: The eight cells round a cell, in turn (each shares a side with the next).
_RING = ((0, -1), (1, -1), (1, 0), (1, 1), (0, 1), (-1, 1), (-1, 0), (-1, -1))


def parts_nothing(c: Site, standing: set[Site]) -> bool:
    """Whether the standing cells beside ``c`` stay joined to one another round it once it
    goes (they form one run round it that holds every standing side neighbour): then its
    going parts nothing."""
    x, y = c
    up = [(x + dx, y + dy) in standing for dx, dy in _RING]
    runs = 0
    for i in range(8):
        # a run starts here; count it where it holds a side neighbour (even places)
        if up[i] and not up[i - 1]:
            j, side = i, False
            while up[j % 8] and j < i + 8:
                side |= j % 2 == 0
                j += 1
            runs += side
    if all(up):
        return True
    return runs <= 1


def keeps_joined(c: Site, standing: set[Site], left: set[Site], marker: Site) -> bool:
    """Whether every cell of ``left`` but ``c`` stays joined to ``marker`` over ``standing``
    once ``c`` goes."""
    reached = steps_within(standing - {c}, marker)
    return all(z in reached for z in left if z != c)


def shortest_way(starts: list[Site], goals: set[Site], banned: set[Site],
                 step: Callable[[Site, Site], bool]) -> list[Site] | None:
    """A shortest way from one of ``starts`` to one of ``goals`` avoiding ``banned``, each step
    ``a -> b`` one that ``step(a, b)`` allows (the cells in turn, or None)."""
    came: dict[Site, Site | None] = {s: None for s in starts if s not in banned}
    queue = deque(came)
    while queue:
        u = queue.popleft()
        if u in goals:
            path = [u]
            while (prev := came[path[-1]]) is not None:
                path.append(prev)
            return path[::-1]
        ux, uy = u
        for dx, dy in OFFSETS:
            z = (ux + dx, uy + dy)
            if z not in came and z not in banned and step(u, z):
                came[z] = u
                queue.append(z)
    return None


def marker_part(full: IntArray, marker: Site) -> dict[Site, int]:
    """The cells of the marker's part of what stands (``full`` at least 1 high), each with
    its steps from the marker over that part: where robots walking round the part find a
    removal path's start (the verifier's E655).

    >>> sorted(marker_part(np.array([[1, 1, 0, 1]]), (0, 0)))
    [(0, 0), (1, 0)]
    """
    standing = {(int(x), int(y)) for y, x in np.argwhere(full >= 1)}
    return steps_within(standing, marker)
