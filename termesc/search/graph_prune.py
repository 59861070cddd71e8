"""Thinning a graph structpath: drop edges the rules do not need, so robots split less often.

Robots choose uniformly at random where a structpath splits, so in a graph where every site
splits (the wavefront orientation of a flat rectangle, for instance) a site far along one side
is reached only by an unlikely run of choices, and construction slows down. Every edge that is
dropped here is dropped only if the exact checker still accepts the graph, so the result keeps
every rule. On grids the no-sandwich rule forces most edges of a full orientation (a site with
both neighbours on an axis needs a successor on that axis), so little is dropped there.

This is quadratic (one exact check per edge tried), meant for structures of a few thousand sites.

>>> from termesc.structure import Structure
>>> from termesc.search.graph_rules import SiteGrid, orient_by_potential
>>> import numpy as np
>>> grid = SiteGrid.from_structure(Structure.from_rows([[1, 1, 1], [1, 1, 1], [1, 1, 1]]))
>>> out = orient_by_potential(grid, grid.xs + grid.ys)
>>> int(out.sum()), int(prune(grid, out, 0).sum())
(12, 11)
"""

from __future__ import annotations

import time

import numpy as np

from termesc.search.graph_rules import OPPOSITE, BoolArray, SiteGrid, check_orientation


def prune(grid: SiteGrid, out: BoolArray, entry: int, *, max_splits: int | None = None,
          deadline: float | None = None) -> BoolArray:
    """A copy of ``out`` with edges removed while every rule still holds.

    Sites are visited in order of their number of successors, most first; at each, successor
    edges are tried for removal in the order N, E, S, W. With ``max_splits``, thinning stops once
    at most that many sites still have more than one successor.
    """
    thinned = out.copy()
    if check_orientation(grid, thinned, entry, max_violations=1):
        return thinned
    degree = thinned.sum(axis=0)
    candidates = np.flatnonzero(degree >= 2)
    order = candidates[np.argsort(-degree[candidates], kind="stable")]
    for i in order.tolist():
        for d in range(4):
            if max_splits is not None and int((thinned.sum(axis=0) >= 2).sum()) <= max_splits:
                return thinned
            if deadline is not None and time.perf_counter() > deadline:
                return thinned
            if not thinned[d, i] or int(thinned[:, i].sum()) < 2:
                continue
            j = int(grid.nbr[d, i])
            # the head must keep a predecessor
            preds = sum(1 for e in range(4) if grid.nbr[e, j] >= 0
                        and thinned[OPPOSITE[e], int(grid.nbr[e, j])])
            if preds < 2:
                continue
            thinned[d, i] = False
            if check_orientation(grid, thinned, entry, max_violations=1):
                thinned[d, i] = True
    return thinned
