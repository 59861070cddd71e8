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


def candidates(structure: Structure) -> Iterator[tuple[str, list[Site]]]:
    """Every constructive order with its family name, cheapest first."""
    for order in serpentines(structure):
        yield "serpentine", order
