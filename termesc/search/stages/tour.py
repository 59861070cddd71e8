"""A quick search for one path through a layer stage, tried before the exact model.

The path visits every site of the stage once, between 4-neighbours, from a site the walkway
can feed to a site beside a way down, and keeps the no-sandwich rule (no site comes after both
of its opposite neighbours). A depth-first search that steps, as Warnsdorff's rule does, to
the neighbour with the fewest free neighbours, never takes a site that would leave a free
neighbour between two earlier ones, and stops after a budget of steps. On the bands of a large
layer it finds most paths in milliseconds where a CP-SAT solve takes a quarter of a second.
Before searching it checks the chessboard colours (:func:`parity_allows`), which rule a path
out for certain; past that it proves nothing when it fails:
:func:`termesc.search.stages.cpsat.order_layer` then decides.
"""

from __future__ import annotations

import sys
from collections.abc import Collection

from termesc.structure import Site

#: Steps the search may take, per site of the stage.
STEPS_PER_SITE = 30


def _four(site: Site) -> tuple[Site, Site, Site, Site]:
    x, y = site
    return ((x + 1, y), (x - 1, y), (x, y + 1), (x, y - 1))


def parity_allows(order: list[Site], starts: Collection[Site], ends: Collection[Site]) -> bool:
    """The grid is bipartite: a path through every site alternates colours, so with an even
    count it starts and ends on different colours, with an odd count on the commoner one."""
    black = sum((x + y) % 2 == 0 for x, y in order)
    white = len(order) - black
    if abs(black - white) > 1:
        return False

    def colours(group: Collection[Site]) -> set[int]:
        return {(x + y) % 2 for x, y in group}

    if black == white:
        return bool(colours(starts)) and bool(colours(ends)) and (
            len(colours(starts) | colours(ends)) == 2)
    major = 0 if black > white else 1
    return major in colours(starts) and major in colours(ends)


class _Tour:
    def __init__(self, sites: Collection[Site], ends: Collection[Site],
                 before: Collection[Site], steps: int,
                 cut: Collection[frozenset[Site]] = ()) -> None:
        self.inside = set(sites)
        self.cut = cut
        self.before = set(before)
        self.counted = self.before | self.inside
        self.ends = set(ends)
        self.done: set[Site] = set()
        self.path: list[Site] = []
        self.budget = steps

    def may_take(self, s: Site) -> bool:
        # the search's innermost test: ``counted`` neighbours are at the level before the
        # stage ends (so they can sandwich), earlier ones are before it or done
        counted, before, done, inside = self.counted, self.before, self.done, self.inside
        x, y = s
        for a, b in (((x, y - 1), (x, y + 1)), ((x - 1, y), (x + 1, y))):
            if a in counted and b in counted and (a in before or a in done) \
                    and (b in before or b in done):
                return False
        for u in _four(s):  # a free neighbour whose far side is done would be trapped
            if u in inside and u not in done:
                far = (2 * u[0] - x, 2 * u[1] - y)
                if far in counted and (far in before or far in done):
                    return False
        return True

    def free(self, c: Site) -> int:
        return sum(1 for u in _four(c) if u in self.inside and u not in self.done)

    def descend(self, s: Site) -> bool:
        self.budget -= 1
        if self.budget < 0:
            return False
        self.done.add(s)
        self.path.append(s)
        if len(self.path) == len(self.inside):
            if s in self.ends:
                return True
        else:
            inside, done = self.inside, self.done
            nexts = [u for u in _four(s)
                     if u in inside and u not in done and self.may_take(u)
                     and (not self.cut or frozenset((s, u)) not in self.cut)]
            if len(nexts) > 1:
                nexts.sort(key=lambda u: (self.free(u), u in self.ends, u[1], u[0]))
            for u in nexts:
                if self.descend(u):
                    return True
                if self.budget < 0:
                    break
        self.done.discard(s)
        self.path.pop()
        return False


def quick_order(sites: Collection[Site], *, starts: Collection[Site], ends: Collection[Site],
                before: Collection[Site], steps_per_site: int = STEPS_PER_SITE,
                cut: Collection[frozenset[Site]] = ()) -> list[Site] | None:
    """A path through ``sites`` keeping the rules of :func:`~.cpsat.order_layer` (a neighbour
    in ``before`` comes first; any other neighbour outside ``sites`` never sandwiches), and
    never stepping between the neighbours of a pair in ``cut``; None when the chessboard
    colours rule every such path out, or when the budget runs out first.

    >>> quick_order([(0, 0), (1, 0), (2, 0)], starts=[(0, 0)], ends=[(2, 0)], before=[])
    [(0, 0), (1, 0), (2, 0)]
    """
    tour = _Tour(sites, ends, before, steps_per_site * max(len(sites), 1), cut)
    if not tour.inside or not parity_allows(list(tour.inside),
                                            [s for s in starts if s in tour.inside],
                                            tour.ends & tour.inside):
        return None  # no path through every site could end as asked
    limit = sys.getrecursionlimit()
    sys.setrecursionlimit(max(limit, 4 * len(tour.inside) + 100))
    try:
        for first in sorted((s for s in starts if s in tour.inside),
                            key=lambda s: (tour.free(s), s[1], s[0])):
            if tour.may_take(first) and tour.descend(first):
                return list(tour.path)
            if tour.budget < 0:
                return None
    finally:
        sys.setrecursionlimit(limit)
    return None
