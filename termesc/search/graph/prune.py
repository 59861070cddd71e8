"""Thinning a graph structpath: drop edges the rules do not need, so robots split less often.

Robots choose uniformly at random where a structpath splits, so in a graph where every site
splits (the wavefront orientation of a flat rectangle, for instance) a site far along one side
is reached only by an unlikely run of choices, and construction slows down. Every edge that is
dropped here is dropped only if the exact checker still accepts the graph, so the result keeps
every rule. On grids the no-sandwich rule forces most edges of a full orientation (a site with
both neighbours on an axis needs a successor on that axis), so little is dropped there.

This is quadratic (one exact check per edge tried), meant for structures of a few thousand sites.

>>> from termesc.structure import Structure
>>> from termesc.search.grid_rules import SiteGrid, orient_by_potential
>>> import numpy as np
>>> grid = SiteGrid.from_structure(Structure.from_rows([[1, 1, 1], [1, 1, 1], [1, 1, 1]]))
>>> out = orient_by_potential(grid, grid.xs + grid.ys)
>>> int(out.sum()), int(prune(grid, out, 0).sum())
(12, 11)
"""

from __future__ import annotations

import heapq
import math
import time

import numpy as np

from termesc.search.grid_rules import (
    BoolArray,
    IntArray,
    SiteGrid,
    check_orientation,
    orient_by_potential,
    successor_lists,
    topological_layers,
)
from termesc.search.grid_thinning import EdgeRemoval


def prune(grid: SiteGrid, out: BoolArray, entry: int, *, max_splits: int | None = None,
          deadline: float | None = None) -> BoolArray:
    """A copy of ``out`` with edges removed while every rule still holds.

    Sites are visited in order of their number of successors, most first; at each, successor
    edges are tried for removal in the order N, E, S, W. With ``max_splits``, thinning stops once
    at most that many sites still have more than one successor.
    """
    if check_orientation(grid, out, entry, max_violations=1):
        return out.copy()
    removal = EdgeRemoval(grid, out, entry)
    degree = out.sum(axis=0)
    candidates = np.flatnonzero(degree >= 2)
    order = candidates[np.argsort(-degree[candidates], kind="stable")]
    splits = int(candidates.size)
    for i in order.tolist():
        for d in range(4):
            if max_splits is not None and splits <= max_splits:
                return removal.out
            if deadline is not None and time.perf_counter() > deadline:
                return removal.out
            if not removal.has_edge(d, i) or removal.successor_count(i) < 2:
                continue
            if removal.remove(d, i) and removal.successor_count(i) == 1:
                splits -= 1
    return removal.out


def serpentine_order(grid: SiteGrid, entry: int, axis: int) -> IntArray:
    """A rank per site: the entry, then two serpentines running away from each other.

    ``axis`` 0 splits by columns (the line x = entry's x): the columns from the entry's column
    outwards to the west, each walked in alternate directions (starting away from the entry's
    row), then the same to the east; ``axis`` 1 does the same with rows.
    """
    major = grid.xs if axis == 0 else grid.ys
    minor = grid.ys if axis == 0 else grid.xs
    e_major, e_minor = int(major[entry]), int(minor[entry])
    low = major <= e_major
    # distance of the column from the split line, per side; alternate the walking direction
    band = np.where(low, e_major - major, major - e_major - 1)
    flip = band % 2 == 1
    lo_minor, hi_minor = int(minor.min()), int(minor.max())
    towards_far = minor if e_minor - lo_minor <= hi_minor - e_minor else -minor
    within = np.where(flip, -towards_far, towards_far)
    side = np.where(low, 0, 1)
    keys = np.lexsort((within, band, side))
    rank = np.empty(grid.size, dtype=np.int64)
    rank[keys] = np.arange(grid.size, dtype=np.int64) + 1
    rank[entry] = 0
    return rank


def thin_by_order(grid: SiteGrid, out: BoolArray, entry: int, rank: IntArray, *,
                  branch_heads: tuple[int, ...] = (),
                  one_by_one_max_sites: int = 400,
                  deadline: float | None = None) -> BoolArray | None:
    """Keep the edges between sites consecutive in ``rank``, the entry's edges to
    ``branch_heads``, and those the rules need.

    All other edges are dropped at once if the exact checker allows; otherwise, for small
    structures, one at a time. None when the result is not valid.
    """
    ordered = np.argsort(rank, kind="stable")
    successor = np.full(grid.size, -1, dtype=np.int64)
    successor[ordered[:-1]] = ordered[1:]
    keep = np.zeros_like(out)
    for d in range(4):
        keep[d] = out[d] & (grid.nbr[d] == successor)
    # both branches leave from the entry
    for d in range(4):
        if int(grid.nbr[d, entry]) in branch_heads:
            keep[d, entry] = out[d, entry]
    if not check_orientation(grid, keep, entry, order=rank, max_violations=1):
        return keep
    if grid.size > one_by_one_max_sites:
        return None
    # ``rank`` orders ``out`` (it was oriented by it), and stays an order as edges go
    removal = EdgeRemoval(grid, out, entry, order=rank)
    for d in range(4):
        for i in np.flatnonzero(out[d] & ~keep[d]).tolist():
            if deadline is not None and time.perf_counter() > deadline:
                return removal.out
            removal.remove(d, i)
    return removal.out


def balanced_design(grid: SiteGrid, entry: int, fixed_entry: bool, *,
                    max_sites: int = 20_000,
                    deadline: float | None = None) -> tuple[BoolArray, int, str] | None:
    """The best valid two-serpentine design: (edges, entry, description), or None.

    Tries the given entry and, when the entry is free, the height-1 perimeter sites nearest the
    middles of the bounding box's sides; both split axes each. Prefers a design with splits, then
    the smaller larger branch (the time to finish is bounded by the longer branch), then fewer
    splits.
    """
    if grid.size > max_sites or grid.size < 4:
        return None
    entries = [entry]
    if not fixed_entry:
        cands = np.flatnonzero(grid.is_candidate)
        x0, x1 = int(grid.xs.min()), int(grid.xs.max())
        y0, y1 = int(grid.ys.min()), int(grid.ys.max())
        for mx, my in (((x0 + x1) / 2, y0), ((x0 + x1) / 2, y1), (x0, (y0 + y1) / 2),
                       (x1, (y0 + y1) / 2)):
            dist = np.abs(grid.xs[cands] - mx) + np.abs(grid.ys[cands] - my)
            pick = int(cands[int(np.argmin(dist))])
            if pick not in entries:
                entries.append(pick)
    # candidates by balance first: the first valid single-split design is then the best one
    options: list[tuple[int, int, int]] = []
    for e in entries:
        for axis in (0, 1):
            major = grid.xs if axis == 0 else grid.ys
            low = int((major <= major[e]).sum())
            options.append((max(low, grid.size - low), e, axis))
    options.sort()
    best: tuple[tuple[int, int, int], BoolArray, int, str] | None = None
    for larger, e, axis in options:
        if deadline is not None and time.perf_counter() > deadline:
            break
        if best is not None and best[0][0] == 0 and larger > best[0][1]:
            break  # options come by balance: none left can beat a design with splits
        rank = serpentine_order(grid, e, axis)
        full = orient_by_potential(grid, rank)
        if check_orientation(grid, full, e, order=rank, max_violations=1):
            continue
        major = grid.xs if axis == 0 else grid.ys
        far = np.flatnonzero(major > major[e])
        heads = (int(far[int(np.argmin(rank[far]))]),) if far.size else ()
        # thin_by_order returns only graphs the exact checker accepted
        thinned = thin_by_order(grid, full, e, rank, branch_heads=heads, deadline=deadline)
        if thinned is None:
            continue
        splits = int((thinned.sum(axis=0) >= 2).sum())
        score = (0 if splits else 1, larger, splits)
        if best is None or score < best[0]:
            best = (score, thinned, e, f"serpentines split on {'xy'[axis]}")
        if splits == 1:
            break
    return None if best is None else (best[1], best[2], best[3])


def reach_probabilities(grid: SiteGrid, out: BoolArray, entry: int) -> list[float]:
    """The chance that a robot walking from ``entry``, choosing uniformly at every split,
    passes each site (robots attach at the first site they may, so this bounds how often a
    site is offered a block).

    >>> from termesc.structure import Structure
    >>> from termesc.search.grid_rules import SiteGrid, orient_by_potential
    >>> grid = SiteGrid.from_structure(Structure.from_rows([[1, 1], [1, 1]]))
    >>> reach_probabilities(grid, orient_by_potential(grid, grid.xs + grid.ys), 0)
    [1.0, 0.5, 0.5, 1.0]
    """
    layer = topological_layers(grid, out)
    if layer is None:
        raise ValueError("reach probabilities need an acyclic graph")
    return _ReachOdds(grid, successor_lists(grid, out), entry, layer).prob


class _ReachOdds:
    """Reach probabilities of a DAG that loses and regains edges, kept up to date.

    Each site's chance is the sum over its predecessors, taken in the order N, E, S, W, of
    their chance shared among their successors; a change is carried forward in topological
    order only as far as chances actually change. The same graph thus always gives the same
    numbers, however it was reached.
    """

    def __init__(self, grid: SiteGrid, succ: list[list[int]], entry: int,
                 order: IntArray) -> None:
        self.succ = succ
        self.entry = entry
        self._nbr: list[list[int]] = grid.nbr.tolist()
        self._order: list[int] = order.tolist()
        n = grid.size
        self.prob = [0.0] * n
        for v in np.lexsort((np.arange(n), order)).tolist():
            self.prob[v] = self._pull(v)

    def _pull(self, v: int) -> float:
        if v == self.entry:
            return 1.0
        total = 0.0
        succ = self.succ
        for d in range(4):
            u = self._nbr[d][v]
            if u >= 0 and v in succ[u]:
                total += self.prob[u] / len(succ[u])
        return total

    def changed(self, sites: list[int]) -> None:
        """Bring the chances up to date from ``sites`` on (the sites whose predecessors'
        shares changed: every old and new successor of a site that gained or lost one)."""
        order = self._order
        heap = [(order[v], v) for v in set(sites)]
        heapq.heapify(heap)
        queued = {v for _, v in heap}
        while heap:
            _, v = heapq.heappop(heap)
            queued.discard(v)
            value = self._pull(v)
            if value == self.prob[v]:
                continue
            self.prob[v] = value
            for w in self.succ[v]:
                if w not in queued:
                    queued.add(w)
                    heapq.heappush(heap, (order[w], w))

    def edge_changed(self, tail: int, head: int) -> None:
        """The edge ``tail -> head`` was dropped or put back."""
        self.changed([*self.succ[tail], head])

    def cost(self) -> float:
        # about the trips needed to offer every site a block once: rare sites dominate;
        # fsum is exact, so the cost does not depend on the order of the sites
        return math.fsum(1.0 / p for p in self.prob if p > 0)


#: Work budget of :func:`thin_for_reach`: removals tried times sites. A count, not a time, so
#: the same input gives the same graph on any machine.
REACH_WORK = 300_000


def thin_for_reach(grid: SiteGrid, out: BoolArray, entry: int, *,
                   max_sites: int = 1000, work: int = REACH_WORK,
                   deadline: float | None = None) -> BoolArray:
    """A copy of ``out`` with split edges dropped where that makes rarely reached sites more
    likely, each drop kept only if the exact checker still accepts the graph.

    Where every site splits, a site far along one side is reached by an unlikely run of random
    choices and holds up every site before it (a site takes a block only once its successors
    are level with it). So each successor edge of a split is tried for removal, splits most
    often reached first, and a removal is kept when the graph stays valid and the sum of 1/p
    over the sites (about the trips needed to offer each site a block) goes down; passes
    repeat while something improves and ``work // sites`` removals have not all been tried
    (``deadline``, the user's time limit, also stops it). Above ``max_sites`` sites: unchanged.
    """
    if grid.size > max_sites or check_orientation(grid, out, entry, max_violations=1):
        return out.copy()
    order = topological_layers(grid, out)
    assert order is not None  # the check accepted it
    removal = EdgeRemoval(grid, out, entry, order=order)
    odds = _ReachOdds(grid, removal.succ, entry, order)
    cost = odds.cost()
    tries_left = work // grid.size
    improved = True
    while improved:
        improved = False
        prob = list(odds.prob)
        splits = sorted((u for u in range(grid.size) if removal.successor_count(u) >= 2),
                        key=lambda u: (-prob[u], u))
        for u in splits:
            for d in range(4):
                if deadline is not None and time.perf_counter() > deadline:
                    return removal.out
                if not removal.has_edge(d, u) or removal.successor_count(u) < 2:
                    continue
                if tries_left <= 0:
                    return removal.out
                tries_left -= 1
                head = int(grid.nbr[d, u])
                if not removal.remove(d, u):
                    continue
                odds.edge_changed(u, head)
                new = odds.cost()
                if new < cost:
                    cost = new
                    improved = True
                    continue
                removal.restore(d, u)
                odds.edge_changed(u, head)
    return removal.out
