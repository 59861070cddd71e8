"""A greedy visiting order that keeps every local rule by construction.

Sites are placed one at a time (a topological order); every walkable edge is then oriented from
the earlier to the later site. When a site is placed, its successors are exactly its neighbours
not yet placed, so the rules can be judged at that moment and never change afterwards:

* it has a placed walkable neighbour (a predecessor), unless it is the entry;
* it has an unplaced walkable neighbour (a successor), unless it can be an exit;
* on each axis whose two neighbours are sites, one of them is an unplaced walkable neighbour
  (a direct successor serves the no-sandwich rule); an axis with cliffs on both sides is left to
  the exact checker, which looks for longer routes.

A site is placed only if placing it does not leave an unplaced neighbour unable to meet these
rules later. Among the sites that may be placed, the one with the lowest priority (the walking
distance from the entry by default) goes first. Near a cliff this defers the sites away from it
until the sites along it are placed, which is what the no-sandwich rule asks there.

>>> from termesc.structure import Structure
>>> from termesc.search.grid_rules import SiteGrid, check_orientation
>>> grid = SiteGrid.from_structure(Structure.from_rows([[1, 1, 1], [1, 1, 1]]))
>>> result = greedy_order(grid, 0, np.arange(6))
>>> result.complete, check_orientation(grid, orient_by_order(grid, result.rank), 0)
(True, [])
"""

from __future__ import annotations

import heapq
import time
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from termesc.search.grid_rules import AXES, BoolArray, IntArray, SiteGrid, orient_by_potential


def orient_by_order(grid: SiteGrid, order: IntArray) -> BoolArray:
    """Every walkable edge from the earlier to the later site of ``order`` (a rank per site)."""
    return orient_by_potential(grid, order)


@dataclass(frozen=True)
class GreedyOutcome:
    """The rank of every site (complete when ``stuck`` is empty), and the sites left waiting."""

    rank: IntArray
    placed: int
    stuck: tuple[int, ...]

    @property
    def complete(self) -> bool:
        return self.placed == int(self.rank.shape[0])


def greedy_order(grid: SiteGrid, entry: int, priority: npt.ArrayLike, *,
                 strict: frozenset[int] = frozenset(),
                 reachable: npt.NDArray[np.bool_] | None = None,
                 deadline: float | None = None) -> GreedyOutcome:
    """A rank per site (the visiting order); sites never placed keep rank -1.

    On an axis with a cliff (a neighbour across a step of 2 or more), a site outside ``strict``
    may count on reaching the neighbour beyond the cliff by a longer route, as long as that
    neighbour is placed later (and, when ``reachable`` is given, lies in its walkable component
    at that level); the exact checker then judges the promise, and the caller moves the sites
    whose promise failed into ``strict`` and tries again.
    """
    n = grid.size
    nbr = grid.nbr.T.tolist()
    walk = grid.walkable.T.tolist()
    cand = grid.is_candidate.tolist()
    hope = (reachable if reachable is not None else ~grid.walkable).T.tolist()
    prio = np.asarray(priority).tolist()
    placed = [False] * n
    queued = [False] * n
    rank = [-1] * n

    def rules_hold(x: int, extra: int) -> bool:
        """Whether ``x`` could still be placed once ``extra`` (or nobody, -1) is placed too."""
        nb, wk = nbr[x], walk[x]

        def free(d: int) -> bool:
            j = nb[d]
            return j >= 0 and wk[d] and not placed[j] and j != extra

        def later(d: int) -> bool:
            j = nb[d]
            return not wk[d] and hope[x][d] and not placed[j] and j != extra

        if not cand[x] and not any(free(d) for d in range(4)):
            return False
        hopeful = x not in strict
        for a, b in AXES:
            if nb[a] < 0 or nb[b] < 0:
                continue
            if free(a) or free(b):
                continue
            if hopeful and (later(a) or later(b)):
                continue
            return False
        return True

    def can_place(y: int) -> bool:
        if not rules_hold(y, -1):
            return False
        # placing y must leave every unplaced neighbour able to meet the rules later
        return all(j < 0 or placed[j] or rules_hold(j, y) for j in nbr[y])

    heap: list[tuple[float, int]] = [(float(prio[entry]), entry)]
    queued[entry] = True
    waiting: set[int] = set()
    count = 0
    steps = 0
    while heap:
        steps += 1
        if deadline is not None and steps % 4096 == 0 and time.perf_counter() > deadline:
            break
        _, y = heapq.heappop(heap)
        queued[y] = False
        if placed[y]:
            continue
        if not can_place(y):
            waiting.add(y)
            continue
        placed[y] = True
        rank[y] = count
        count += 1
        waiting.discard(y)
        # sites whose rules or safety may have changed: within two steps of y
        for d in range(4):
            j = nbr[y][d]
            if j < 0:
                continue
            if walk[y][d] and not placed[j] and not queued[j]:
                heapq.heappush(heap, (float(prio[j]), j))
                queued[j] = True
                waiting.discard(j)
            for k in nbr[j]:
                if k >= 0 and k in waiting and not queued[k]:
                    waiting.discard(k)
                    heapq.heappush(heap, (float(prio[k]), k))
                    queued[k] = True
            if j in waiting and not queued[j]:
                waiting.discard(j)
                heapq.heappush(heap, (float(prio[j]), j))
                queued[j] = True
    return GreedyOutcome(np.asarray(rank, dtype=np.int64), count, tuple(sorted(waiting)))
