"""A proof by propagation: edges the rules force, one after another, until one rule cannot hold.

If any graph structpath exists, one exists in which every walkable pair is an edge (see
``graph.cpsat``), so a walkable neighbour that is not a successor is a predecessor. Starting from
nothing (or from the fixed entry, whose edges all point out), the rules below are applied until
nothing changes; each step forces one edge for a local reason that can be checked by hand:

* *only successor* / *only predecessor*: a site that is not a height-1 outer-perimeter site needs
  a successor (it cannot be an exit) and a predecessor (it cannot be the entry); if only one
  walkable neighbour is left that can serve, it must;
* *sandwich*: for site X and opposite sites A, B at level ``m = min(t[X], t[A], t[B])``, A or B
  must be reachable from X through sites of target at least ``m``. A is out of reach when no
  path leads to it along edges not already forced the other way, through sites of target at
  least ``m``, avoiding the sites already forced to come before X (a DAG never returns to them).
  If A is out of reach and B is a walkable neighbour, X -> B is forced.

A contradiction (an edge forced both ways, a cycle, a site left without any possible successor
or predecessor, a no-sandwich pair with both sides out of reach) proves that no graph structpath
exists; the steps that led to it are kept so the proof can be followed.

>>> from termesc.structure import Structure
>>> from termesc.search.grid_rules import SiteGrid
>>> propagation_proof(SiteGrid.from_structure(Structure.from_rows([[1, 1, 1]])), None) is None
True
"""

from __future__ import annotations

import time
from collections import deque
from dataclasses import dataclass

from termesc.search.graph.proofs import Proof
from termesc.search.grid_rules import AXES, SiteGrid
from termesc.structure import Site

#: Above this many sites the propagation is not tried (each round searches once per condition).
MAX_SITES = 3000


@dataclass(frozen=True)
class Step:
    """One forced edge ``tail -> head`` and why: the rule, the site judged, and for the
    no-sandwich rule the neighbour out of reach and the level."""

    tail: Site
    head: Site
    rule: str
    out_of_reach: Site | None = None
    level: int = 0

    def text(self) -> str:
        t, h = self.tail, self.head
        edge = f"({t[0]},{t[1]})->({h[0]},{h[1]})"
        if self.rule == "sandwich" and self.out_of_reach is not None:
            o = self.out_of_reach
            return f"{edge} (({o[0]},{o[1]}) out of reach at level {self.level})"
        return f"{edge} ({self.rule})"


class _Contradiction(Exception):
    def __init__(self, sites: tuple[Site, ...], message: str) -> None:
        super().__init__(message)
        self.sites = sites
        self.message = message


def propagation_proof(grid: SiteGrid, entry: int | None, *,
                      deadline: float | None = None) -> Proof | None:
    """A proof that no graph structpath exists, found by forcing edges; None if none is found
    (within the deadline, or because the structure is larger than :data:`MAX_SITES`)."""
    if grid.size <= 1 or grid.size > MAX_SITES:
        return None
    prop = _Propagation(grid, entry)
    try:
        prop.run(deadline)
    except _Contradiction as stop:
        return Proof("propagation", _proof_sites(stop, prop.steps),
                     stop.message + "." + _chain_text(stop, prop.steps))
    return None


def _proof_sites(stop: _Contradiction, steps: list[Step]) -> tuple[Site, ...]:
    extra = [s.tail for s in steps if s.tail not in stop.sites]
    return stop.sites + tuple(dict.fromkeys(extra))


def _chain_text(stop: _Contradiction, steps: list[Step]) -> str:
    """The first forced edges (where the chain starts) and those at the sites named."""
    if not steps:
        return ""
    named = set(stop.sites)
    near = [s for s in steps if s.tail in named or s.head in named]
    first = "; ".join(s.text() for s in steps[:3])
    text = (f" It follows from {len(steps)} edges the rules force in turn (rules in "
            f"docs/graph-mode.md), beginning with {first}")
    if near:
        text += "; at the sites named: " + "; ".join(s.text() for s in near[-6:])
    return text + "."


class _Propagation:
    def __init__(self, grid: SiteGrid, entry: int | None) -> None:
        self.grid = grid
        self.entry = entry
        n = grid.size
        self.height: list[int] = grid.height.tolist()
        nbr = grid.nbr.T.tolist()
        walk = grid.walkable.T.tolist()
        self.nbr: list[list[int]] = nbr
        self.walk: list[list[bool]] = walk
        self.adj = [[nbr[i][d] for d in range(4) if walk[i][d]] for i in range(n)]
        cand = grid.is_candidate.tolist()
        # a site that is not a candidate can be neither the entry nor an exit; with a fixed
        # entry, no other site can be the entry
        self.needs_pred = [not cand[i] or (entry is not None and i != entry) for i in range(n)]
        self.needs_succ = [not c for c in cand]
        self.tail: dict[tuple[int, int], int] = {}
        self.steps: list[Step] = []
        self.conditions: list[tuple[int, int, bool, int, bool, int]] = []
        for i in range(n):
            for a, b in AXES:
                ia, ib = nbr[i][a], nbr[i][b]
                if ia < 0 or ib < 0:
                    continue
                level = min(self.height[i], self.height[ia], self.height[ib])
                self.conditions.append((i, ia, walk[i][a], ib, walk[i][b], level))

    def site(self, i: int) -> Site:
        return self.grid.site(i)

    def forward(self, i: int, j: int) -> bool | None:
        """True if the edge i -> j is forced, False if j -> i is, None if open."""
        t = self.tail.get((i, j) if i < j else (j, i))
        return None if t is None else t == i

    def force(self, i: int, j: int, rule: str, other: int = -1, level: int = 0) -> bool:
        key = (i, j) if i < j else (j, i)
        t = self.tail.get(key)
        if t == i:
            return False
        if t is not None:
            a, b = self.site(i), self.site(j)
            raise _Contradiction((a, b), f"the edge between ({a[0]},{a[1]}) and ({b[0]},{b[1]}) "
                                 "is forced both ways")
        self.tail[key] = i
        self.steps.append(Step(self.site(i), self.site(j), rule,
                               self.site(other) if other >= 0 else None, level))
        return True

    def run(self, deadline: float | None) -> None:
        if self.entry is not None:
            for j in self.adj[self.entry]:
                self.force(self.entry, j, "the entry has no predecessor")
        changed = True
        while changed:
            if deadline is not None and time.perf_counter() > deadline:
                return
            changed = self._local()
            changed = self._sandwich() or changed

    def _local(self) -> bool:
        changed = False
        for i, nbs in enumerate(self.adj):
            succ = [j for j in nbs if self.forward(i, j) is not False]
            pred = [j for j in nbs if self.forward(j, i) is not False]
            x, y = self.site(i)
            if self.needs_succ[i]:
                if not succ:
                    raise _Contradiction((self.site(i),), f"site ({x},{y}) (target "
                                         f"{self.height[i]}) is left without a successor but "
                                         "is not a height-1 outer-perimeter site")
                if len(succ) == 1:
                    changed = self.force(i, succ[0], "only successor") or changed
            if self.needs_pred[i]:
                if not pred:
                    raise _Contradiction((self.site(i),), f"site ({x},{y}) (target "
                                         f"{self.height[i]}) is left without a predecessor but "
                                         "cannot be the entry")
                if len(pred) == 1:
                    changed = self.force(pred[0], i, "only predecessor") or changed
        return changed

    def _sandwich(self) -> bool:
        n = self.grid.size
        preds: list[list[int]] = [[] for _ in range(n)]
        for (a, b), t in self.tail.items():
            preds[b if t == a else a].append(t)
        changed = False
        for x, ia, wa, ib, wb, level in self.conditions:
            if (wa and self.forward(x, ia)) or (wb and self.forward(x, ib)):
                continue  # a direct successor serves
            if wa and wb:
                # two walkable neighbours: each is a successor or a predecessor, no search needed
                back_a, back_b = self.forward(x, ia) is False, self.forward(x, ib) is False
                if back_a and back_b:
                    self._both_out_of_reach(x, ia, ib, level)
                if back_a:
                    changed = self.force(x, ib, "sandwich", ia, level) or changed
                elif back_b:
                    changed = self.force(x, ia, "sandwich", ib, level) or changed
                continue
            before = self._ancestors(x, preds)
            seen = self._reach(x, level, before, (ia, ib))
            ok_a = ia in seen and not (wa and self.forward(x, ia) is False)
            ok_b = ib in seen and not (wb and self.forward(x, ib) is False)
            if not ok_a and not ok_b:
                self._both_out_of_reach(x, ia, ib, level)
            if not ok_a and wb:
                changed = self.force(x, ib, "sandwich", ia, level) or changed
            elif not ok_b and wa:
                changed = self.force(x, ia, "sandwich", ib, level) or changed
        return changed

    def _both_out_of_reach(self, x: int, ia: int, ib: int, level: int) -> None:
        sx, sa, sb = self.site(x), self.site(ia), self.site(ib)
        raise _Contradiction((sx, sa, sb), (
            f"no-sandwich rule: site ({sx[0]},{sx[1]}) (target {self.height[x]}) lies "
            f"between ({sa[0]},{sa[1]}) and ({sb[0]},{sb[1]}), and neither can be "
            f"reached from it through sites of target at least {level} (a neighbour "
            "forced to come before it, or out of reach)"))

    def _ancestors(self, x: int, preds: list[list[int]]) -> set[int]:
        before: set[int] = set()
        stack = [x]
        while stack:
            for p in preds[stack.pop()]:
                if p not in before:
                    before.add(p)
                    stack.append(p)
        if x in before:
            sx = self.site(x)
            raise _Contradiction((sx,), f"the forced edges form a cycle through "
                                 f"({sx[0]},{sx[1]})")
        return before

    def _reach(self, x: int, level: int, before: set[int],
               goals: tuple[int, int]) -> set[int]:
        """Sites a path from ``x`` may reach: through sites of target >= ``level``, along
        edges not forced the other way, never through a site forced to come before ``x``.

        Breadth first, and only until both ``goals`` are seen: the answer for them is the same
        as from the whole set, and the neighbours of ``x`` are usually found near it.
        """
        seen = {x}
        queue = deque([x])
        height, tail, adj = self.height, self.tail, self.adj
        missing = sum(1 for g in set(goals) if g != x)
        while queue and missing:
            cur = queue.popleft()
            for j in adj[cur]:
                if j in seen or j in before or height[j] < level:
                    continue
                forced = tail.get((cur, j) if cur < j else (j, cur))
                if forced is not None and forced != cur:  # forced the other way
                    continue
                seen.add(j)
                queue.append(j)
                if j in goals:
                    missing -= 1
        return seen
