"""Removing edges from a valid graph structpath one at a time, each removal checked exactly.

Thinning (dropping edges while every rule still holds) asks the same question hundreds of times
on graphs that differ by one edge, and a whole check each time costs a pass over the structure.
But removing an edge from a valid graph can only break a few things: its tail may be left
without a successor, its head without a predecessor, and a no-sandwich condition may lose the
route that met it. So :class:`EdgeRemoval` keeps, for every no-sandwich condition, one route
that meets it (a direct successor where there is one), indexed by the edges it uses. A removal
re-routes only the conditions whose route used the removed edge; everything else is unchanged.
A graph that loses edges stays acyclic, so the topological order given at the start stays valid
and bounds every search.

>>> from termesc.structure import Structure
>>> from termesc.search.grid_rules import SiteGrid, orient_by_potential
>>> grid = SiteGrid.from_structure(Structure.from_rows([[1, 1, 1], [1, 1, 1], [1, 1, 1]]))
>>> removal = EdgeRemoval(grid, orient_by_potential(grid, grid.xs + grid.ys), 0)
>>> removal.remove(1, grid.index_of((0, 1)))   # (1,1) keeps (1,0) before it
True
>>> removal.remove(1, grid.index_of((1, 1)))   # then (1,1) could no longer reach (2,1)
False
"""

from __future__ import annotations

from collections import deque

import numpy as np

from termesc.search.grid_rules import (
    AXES,
    BoolArray,
    IntArray,
    SiteGrid,
    check_orientation,
    topological_layers,
)


class EdgeRemoval:
    """A valid graph structpath ``out`` (edge masks as in :mod:`termesc.search.grid_rules`)
    and the exact answer to "is it still valid without this edge?".

    Raises ValueError when ``out`` is not valid to begin with.
    """

    def __init__(self, grid: SiteGrid, out: BoolArray, entry: int, *,
                 order: IntArray | None = None) -> None:
        broken = check_orientation(grid, out, entry, order=order, max_violations=1)
        if broken:
            raise ValueError(f"not a valid graph structpath: {broken[0].message}")
        rank = order if order is not None else topological_layers(grid, out)
        assert rank is not None  # a valid graph is acyclic
        self.grid = grid
        self.entry = entry
        self._nbr: list[list[int]] = grid.nbr.tolist()
        self._out: list[list[bool]] = out.tolist()
        self._height: list[int] = grid.height.tolist()
        self._order: list[int] = rank.tolist()
        self._can_exit: list[bool] = grid.is_candidate.tolist()
        n = grid.size
        #: successors of every site, in the order N, E, S, W
        self.succ: list[list[int]] = [[] for _ in range(n)]
        #: the same as edge ids ``4 * site + direction``, and the head of every edge id
        self._leaving: list[list[int]] = [[] for _ in range(n)]
        self._head: list[int] = grid.nbr.T.ravel().tolist()
        self._pred_count = [0] * n
        for d in range(4):
            heads, mask = self._nbr[d], self._out[d]
            for i in range(n):
                if mask[i]:
                    self.succ[i].append(heads[i])
                    self._leaving[i].append(4 * i + d)
                    self._pred_count[heads[i]] += 1
        # condition q = 2 * site + axis: its level, its two neighbours, the route meeting it
        self._conditions: dict[int, tuple[int, int, int]] = {}
        self._route: dict[int, list[int]] = {}
        self._users: dict[int, set[int]] = {}
        for axis, (a, b) in enumerate(AXES):
            for i in np.flatnonzero((grid.nbr[a] >= 0) & (grid.nbr[b] >= 0)).tolist():
                ia, ib = self._nbr[a][i], self._nbr[b][i]
                level = min(self._height[i], self._height[ia], self._height[ib])
                q = 2 * i + axis
                self._conditions[q] = (level, ia, ib)
                found = self._find_route(q)
                assert found is not None  # the whole check accepted the graph
                self._use(q, found)

    @property
    def out(self) -> BoolArray:
        """The current edge masks (a new array)."""
        return np.array(self._out, dtype=bool).reshape(4, self.grid.size)

    def has_edge(self, d: int, i: int) -> bool:
        return self._out[d][i]

    def successor_count(self, i: int) -> int:
        return len(self.succ[i])

    def predecessor_count(self, i: int) -> int:
        return self._pred_count[i]

    def remove(self, d: int, i: int) -> bool:
        """Drop the edge from ``i`` in direction ``d`` if the graph stays valid; whether it did."""
        if not self._out[d][i]:
            return False
        j = self._nbr[d][i]
        if len(self.succ[i]) == 1 and (i == self.entry or not self._can_exit[i]):
            return False  # a sink that cannot be an exit, or an entry without a successor
        if self._pred_count[j] == 1:
            return False  # j would be a second source
        self._out[d][i] = False
        self._update(i)
        rerouted: list[tuple[int, list[int]]] = []
        for q in sorted(self._users.get(4 * i + d, ())):
            found = self._find_route(q)
            if found is None:
                self._out[d][i] = True
                self._update(i)
                return False
            rerouted.append((q, found))
        for q, found in rerouted:
            self._drop(q)
            self._use(q, found)
        self._pred_count[j] -= 1
        return True

    def restore(self, d: int, i: int) -> None:
        """Put back an edge that :meth:`remove` dropped (more edges never break a route)."""
        if self._out[d][i]:
            return
        self._out[d][i] = True
        self._update(i)
        self._pred_count[self._nbr[d][i]] += 1

    def _update(self, i: int) -> None:
        """Rebuild the successor lists of ``i`` from the masks."""
        self._leaving[i] = [4 * i + d for d in range(4) if self._out[d][i]]
        self.succ[i] = [self._head[e] for e in self._leaving[i]]

    def _find_route(self, q: int) -> list[int] | None:
        """The edges (``4 * tail + direction``) of a shortest route meeting condition ``q``:
        from the site to one of its two opposite neighbours through sites >= the level."""
        i, axis = divmod(q, 2)
        level, ia, ib = self._conditions[q]
        a, b = AXES[axis]
        out, height, order = self._out, self._height, self._order
        leaving, head = self._leaving, self._head
        if out[a][i]:
            return [4 * i + a]
        if out[b][i]:
            return [4 * i + b]
        # only a site later in the topological order can be reached
        goals = [t for t in (ia, ib) if order[t] > order[i]]
        if not goals:
            return None
        bound = max(order[t] for t in goals)
        came_by = {i: -1}  # site -> the edge that reached it
        queue = deque([i])
        while queue:
            v = queue.popleft()
            for edge in leaving[v]:
                w = head[edge]
                if w in goals:
                    edges = [edge]
                    while v != i:
                        edge = came_by[v]
                        edges.append(edge)
                        v = edge >> 2
                    edges.reverse()
                    return edges
                if w in came_by or height[w] < level or order[w] >= bound:
                    continue
                came_by[w] = edge
                queue.append(w)
        return None

    def _use(self, q: int, edges: list[int]) -> None:
        self._route[q] = edges
        for e in edges:
            self._users.setdefault(e, set()).add(q)

    def _drop(self, q: int) -> None:
        for e in self._route.pop(q, ()):
            users = self._users.get(e)
            if users is not None:
                users.discard(q)
