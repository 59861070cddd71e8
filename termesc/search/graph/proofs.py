"""Proofs that no graph structpath exists, from the walkable graph alone.

Each proof names the rule and the sites: no entry candidate, a trench, sites that no step of at
most one block reaches, a dead end (a site with a single walkable neighbour that cannot be an
exit), a part of the structure that no entry-to-exit path can pass through (behind a cut site,
with no exit of its own), or edges the no-sandwich rule forces (a neighbour across a cliff that is
outside a site's walkable part at the level of the rule makes the opposite neighbour a successor)
that contradict each other or leave a site without any possible predecessor or successor.

>>> from termesc.structure import Structure
>>> from termesc.search.grid_rules import SiteGrid
>>> proof = quick_proof(SiteGrid.from_structure(Structure.from_rows([[1, 3, 1]])), None)
>>> proof.rule
'unreachable'
"""

from __future__ import annotations

import importlib
import os
from collections.abc import Iterator
from dataclasses import dataclass
from functools import lru_cache
from typing import Any

import numpy as np
import numpy.typing as npt

from termesc.search.grid_rules import AXES, SiteGrid, trench_sites
from termesc.structure import Site

IntArray = npt.NDArray[np.int64]


@dataclass(frozen=True)
class Proof:
    """Why no graph structpath exists: the rule and the sites that break it."""

    rule: str
    sites: tuple[Site, ...]
    message: str


@lru_cache(maxsize=1)
def _compiled_loop() -> Any:
    """The simulator's compiled loops (their breadth-first distances), or None where they were
    not built (the level-by-level walk below gives the same distances)."""
    if os.environ.get("TERMESC_PURE_PYTHON"):
        return None
    try:
        return importlib.import_module("termesc.simulate._buildloop")
    except ImportError:
        return None


def bfs_distance(grid: SiteGrid, start: int) -> IntArray:
    """Steps from ``start`` over walkable edges (-1 where unreachable), level by level.

    Computed once per grid and start (the proofs and the wavefront ask for the same one); the
    array is read-only.
    """
    cached = grid.distances.get(start)
    if cached is not None:
        return cached
    n = grid.size
    loop = _compiled_loop()
    if loop is not None:
        offsets, targets = grid.walk_table
        walked = np.full(n, -1, dtype=np.int64)
        walked[start] = 0
        loop.distances(offsets, targets, walked)
        walked.flags.writeable = False
        grid.distances[start] = walked
        return walked
    # the walkable neighbours, with n (a site already seen) where there is none
    step = np.where(grid.walkable, grid.nbr, n)
    dist = np.full(n + 1, -1, dtype=np.int64)
    dist[n] = 0
    dist[start] = 0
    claim = np.zeros(n + 1, dtype=np.int64)
    frontier = np.array([start], dtype=np.int64)
    level = 0
    while frontier.size:
        level += 1
        nxt = step[:, frontier].ravel()
        nxt = nxt[dist[nxt] < 0]
        if nxt.size == 0:
            break
        # keep one copy of each site (the last writer of claim wins): no sort needed
        slot = np.arange(nxt.size, dtype=np.int64)
        claim[nxt] = slot
        frontier = nxt[claim[nxt] == slot]
        dist[frontier] = level
    found = dist[:n]
    found.flags.writeable = False
    grid.distances[start] = found
    return found


def _fmt(sites: tuple[Site, ...], limit: int = 6) -> str:
    text = ", ".join(f"({x},{y})" for x, y in sites[:limit])
    return text + (f" and {len(sites) - limit} more" if len(sites) > limit else "")


def free_exits(grid: SiteGrid) -> IntArray:
    """The height-1 outer-perimeter sites without sites on two opposite sides: the only sites
    that can be exits (an exit reaches nothing, so a flanked one breaks the no-sandwich rule
    at level 1)."""
    flanked = np.zeros(grid.size, dtype=bool)
    for a, b in AXES:
        flanked |= (grid.nbr[a] >= 0) & (grid.nbr[b] >= 0)
    found: IntArray = np.flatnonzero(grid.is_candidate & ~flanked)
    return found


def quick_proof(grid: SiteGrid, entry: int | None) -> Proof | None:
    """The cheap (linear, vectorised) proofs; None when none applies."""
    n = grid.size
    if not grid.is_candidate.any():
        return Proof("no-entry", (), "no site of height 1 on the outer perimeter beside "
                     "ground robots reach through no trench (E624): no entry and no exit can "
                     "exist")
    trench = trench_sites(grid)
    if trench.size:
        sites = grid.sites(trench)
        return Proof("trench", sites, f"trench: {_fmt(sites)} flanked on opposite sides by sites "
                     "more than 2 higher")
    start = entry if entry is not None else int(np.flatnonzero(grid.is_candidate)[0])
    dist = bfs_distance(grid, start)
    if (dist < 0).any():
        sites = grid.sites(np.flatnonzero(dist < 0))
        return Proof("unreachable", sites,
                     f"{len(sites)} site(s) cannot be reached from the entry by steps of at most "
                     f"one block: {_fmt(sites)}")
    if n == 1:
        return None
    others = int(grid.is_candidate.sum()) - (1 if entry is not None else 0)
    if others < 1 or (entry is None and others < 2):
        return Proof("no-exit", grid.sites(np.flatnonzero(grid.is_candidate)),
                     "only one height-1 outer-perimeter site: the entry, so no exit can exist")
    free = free_exits(grid)
    if entry is not None:
        free = free[free != entry]
    if free.size == 0:
        return Proof("no-free-exit", grid.sites(np.flatnonzero(grid.is_candidate)),
                     "no site can be an exit: every height-1 outer-perimeter site"
                     + (" but the entry" if entry is not None else "")
                     + " has sites on two opposite sides, and nothing is reachable from an "
                     "exit, so its block could be pushed in between theirs (the no-sandwich "
                     "rule); a structpath needs at least one exit")
    degree = grid.walkable.sum(axis=0)
    leaves = np.flatnonzero((degree <= 1) & ~grid.is_candidate)
    if leaves.size:
        sites = grid.sites(leaves)
        return Proof("dead-end", sites,
                     f"dead end: {_fmt(sites)} has a single neighbour within one block, so it "
                     "would need to be the entry or an exit, but it is not a height-1 "
                     "outer-perimeter site")
    return None


def cut_proof(grid: SiteGrid, entry: int | None) -> Proof | None:
    """Sites that lie on no simple path from the entry to an exit candidate.

    In a DAG whose only source is the entry and whose sinks are exits, every site lies on a
    simple entry-to-exit path. With a super-sink joined to every exit candidate, the sites on such
    paths are those of the biconnected blocks along the entry-to-sink route of the block-cut tree.
    Without a fixed entry, some candidate must work as the entry.
    """
    n = grid.size
    if n <= 1:
        return None
    entries = [entry] if entry is not None else np.flatnonzero(grid.is_candidate).tolist()
    blocks, vertex_blocks = _biconnected_blocks(grid)
    sink = n
    best: tuple[int, ...] | None = None
    for e in entries:
        covered = _covered_by_route(blocks, vertex_blocks, e, sink, n)
        if covered is None:
            continue
        missing = tuple(np.flatnonzero(~covered[:n]).tolist())
        if not missing:
            return None
        if best is None or len(missing) < len(best):
            best = missing
    if best is None:
        return None
    sites = grid.sites(np.array(best, dtype=np.int64))
    return Proof("no-exit-part", sites,
                 f"{len(sites)} site(s) lie on no path from the entry to an exit (a part behind a "
                 f"cut site with no exit of its own): {_fmt(sites)}")


def _adjacency(grid: SiteGrid) -> list[list[int]]:
    """Walkable adjacency plus a super-sink (index n) joined to every exit candidate."""
    n = grid.size
    nbr = grid.nbr.T.tolist()
    walk = grid.walkable.T.tolist()
    adj = [[nb[d] for d in range(4) if wk[d]] for nb, wk in zip(nbr, walk, strict=True)]
    cands = np.flatnonzero(grid.is_candidate).tolist()
    for c in cands:
        adj[c].append(n)
    adj.append(cands)
    return adj


def _biconnected_blocks(grid: SiteGrid) -> tuple[list[list[int]], list[list[int]]]:
    """Biconnected components (as vertex lists) by an iterative Hopcroft-Tarjan search."""
    adj = _adjacency(grid)
    total = len(adj)
    disc = [-1] * total
    low = [0] * total
    blocks: list[list[int]] = []
    edge_stack: list[tuple[int, int]] = []
    clock = 0
    for root in range(total):
        if disc[root] >= 0:
            continue
        disc[root] = low[root] = clock
        clock += 1
        stack: list[tuple[int, int, int]] = [(root, -1, 0)]
        while stack:
            v, parent, k = stack[-1]
            if k < len(adj[v]):
                stack[-1] = (v, parent, k + 1)
                w = adj[v][k]
                if disc[w] < 0:
                    disc[w] = low[w] = clock
                    clock += 1
                    edge_stack.append((v, w))
                    stack.append((w, v, 0))
                elif w != parent and disc[w] < disc[v]:
                    edge_stack.append((v, w))
                    low[v] = min(low[v], disc[w])
                continue
            stack.pop()
            if parent >= 0:
                low[parent] = min(low[parent], low[v])
                if low[v] >= disc[parent]:
                    members: set[int] = set()
                    while edge_stack:
                        a, b = edge_stack.pop()
                        members.add(a)
                        members.add(b)
                        if (a, b) == (parent, v):
                            break
                    blocks.append(sorted(members))
    vertex_blocks: list[list[int]] = [[] for _ in range(total)]
    for bi, block in enumerate(blocks):
        for v in block:
            vertex_blocks[v].append(bi)
    return blocks, vertex_blocks


def _covered_by_route(blocks: list[list[int]], vertex_blocks: list[list[int]], source: int,
                      sink: int, n: int) -> npt.NDArray[np.bool_] | None:
    """Vertices of the blocks on the block-cut-tree route from ``source`` to ``sink``."""
    # breadth-first search over the bipartite block-cut graph: vertex nodes v, block nodes n+1+b
    offset = n + 1
    parent: dict[int, int] = {source: -1}
    queue = [source]
    head = 0
    while head < len(queue):
        node = queue[head]
        head += 1
        if node == sink:
            break
        if node < offset:
            nexts = [offset + b for b in vertex_blocks[node]]
        else:
            nexts = blocks[node - offset]
        for m in nexts:
            if m not in parent:
                parent[m] = node
                queue.append(m)
    if sink not in parent:
        return None
    covered = np.zeros(n + 1, dtype=bool)
    node = sink
    while node != -1:
        if node >= offset:
            covered[np.array(blocks[node - offset], dtype=np.int64)] = True
        node = parent[node]
    return covered


def level_components(grid: SiteGrid, level: int) -> IntArray:
    """Label of the walkable component of each site within the sites of target >= ``level``
    (-1 for lower sites)."""
    label = np.full(grid.size, -1, dtype=np.int64)
    high = (grid.height >= level).tolist()
    nbr = grid.nbr.T.tolist()
    walk = grid.walkable.T.tolist()
    lab = label.tolist()
    for start in range(grid.size):
        if not high[start] or lab[start] >= 0:
            continue
        lab[start] = start
        stack = [start]
        while stack:
            cur = stack.pop()
            for d in range(4):
                j = nbr[cur][d]
                if j >= 0 and walk[cur][d] and high[j] and lab[j] < 0:
                    lab[j] = start
                    stack.append(j)
    return np.asarray(lab, dtype=np.int64)


def reachable_beyond_cliffs(grid: SiteGrid) -> npt.NDArray[np.bool_]:
    """``maybe[d, i]``: the neighbour of ``i`` in direction ``d`` is across a cliff yet could be
    reached from ``i`` at the level of its no-sandwich pair (same walkable component)."""
    maybe = np.zeros((4, grid.size), dtype=bool)
    for i, pair, _level, comp in _cliff_pairs(grid):
        for j, d in pair:
            maybe[d, i] = not bool(grid.walkable[d, i]) and comp[j] == comp[i]
    return maybe


def _cliff_pairs(grid: SiteGrid) -> Iterator[tuple[int, tuple[tuple[int, int], tuple[int, int]],
                                                   int, IntArray]]:
    """Sites whose opposite site neighbours are not both walkable from them.

    Yields ``(X, ((A, dA), (B, dB)), m, comp)``: ``m`` is the pair's level and ``comp`` the
    walkable components of the sites at or above ``m`` (computed once per level).
    """
    cache: dict[int, IntArray] = {}
    for a, b in ((0, 2), (1, 3)):
        na, nb = grid.nbr[a], grid.nbr[b]
        both = (na >= 0) & (nb >= 0)
        cliff = both & ~(grid.walkable[a] & grid.walkable[b])
        for i in np.flatnonzero(cliff).tolist():
            ia, ib = int(na[i]), int(nb[i])
            level = int(min(grid.height[i], grid.height[ia], grid.height[ib]))
            if level not in cache:
                cache[level] = level_components(grid, level)
            yield i, ((ia, a), (ib, b)), level, cache[level]


def forced_edges(grid: SiteGrid) -> tuple[list[tuple[int, int]], Proof | None]:
    """Edges every graph structpath must have, and a proof if the sandwich rule cannot hold.

    For site X and opposite sites A, B at level m, a neighbour across a cliff that lies outside
    X's walkable component at or above m can never be reached from X. If both are such, the rule
    fails whatever the structpath; if only B is, A must be a direct successor of X (a walkable
    neighbour that is not a successor is a predecessor, which a DAG cannot reach).
    """
    forced, proof = _forced_with_reasons(grid)
    return [(i, j) for i, j, _, _ in forced], proof


def _forced_with_reasons(grid: SiteGrid
                         ) -> tuple[list[tuple[int, int, int, int]], Proof | None]:
    """Forced edges ``(X, A, B, m)``: X -> A because B can never be reached at level m."""
    forced: list[tuple[int, int, int, int]] = []
    for i, pair, level, comp in _cliff_pairs(grid):
        (ia, a), (ib, b) = pair
        never = [not bool(grid.walkable[d, i]) and comp[j] != comp[i] for j, d in pair]
        if never[0] and never[1]:
            x, y = grid.site(i)
            return forced, Proof(
                "sandwich", (grid.site(i), grid.site(ia), grid.site(ib)),
                f"no-sandwich rule: site ({x},{y}) lies between {grid.site(ia)} and "
                f"{grid.site(ib)}, and neither can ever be reached from it through sites of "
                f"target at least {level}")
        if never[1] and grid.walkable[a, i]:
            forced.append((i, ia, ib, level))
        elif never[0] and grid.walkable[b, i]:
            forced.append((i, ib, ia, level))
    return forced, None


def _site_text(grid: SiteGrid, i: int) -> str:
    x, y = grid.site(i)
    return f"({x},{y})"


def _all_forced_proof(grid: SiteGrid, entry: int | None,
                      forced: list[tuple[int, int, int, int]]) -> Proof | None:
    """A site whose every walkable neighbour is a forced successor (a second source), or a
    forced predecessor (a sink that cannot be an exit)."""
    degree = grid.walkable.sum(axis=0).tolist()
    outs: dict[int, list[tuple[int, int, int, int]]] = {}
    ins: dict[int, list[tuple[int, int, int, int]]] = {}
    for f in forced:
        outs.setdefault(f[0], []).append(f)
        ins.setdefault(f[1], []).append(f)
    cand = grid.is_candidate.tolist()
    for i in sorted(outs):
        may_be_entry = cand[i] and (entry is None or entry == i)
        heads = {f[1] for f in outs[i]}
        if may_be_entry or degree[i] == 0 or len(heads) < degree[i]:
            continue
        why = "; ".join(f"{_site_text(grid, j)} must be a successor since "
                        f"{_site_text(grid, k)} can never be reached at level {m}"
                        for _, j, k, m in sorted(outs[i]))
        rule = "cannot be the entry" if cand[i] else "is not a height-1 outer-perimeter site"
        return Proof("sandwich", (grid.site(i), *grid.sites(np.array(sorted(heads)))),
                     f"no-sandwich rule: site {_site_text(grid, i)} (target "
                     f"{int(grid.height[i])}) has no possible predecessor: {why} (the sites "
                     f"across the cliffs lie outside its walkable part at or above that "
                     f"level); only the entry lacks a predecessor, and this site {rule}")
    for j in sorted(ins):
        tails = {f[0] for f in ins[j]}
        if cand[j] or degree[j] == 0 or len(tails) < degree[j]:
            continue
        why = "; ".join(f"it must be a successor of {_site_text(grid, i)} since "
                        f"{_site_text(grid, k)} can never be reached from there at level {m}"
                        for i, _, k, m in sorted(ins[j]))
        return Proof("sandwich", (grid.site(j), *grid.sites(np.array(sorted(tails)))),
                     f"no-sandwich rule: site {_site_text(grid, j)} (target "
                     f"{int(grid.height[j])}) has no possible successor: {why}; a site without "
                     "a successor is an exit, and this one is not a height-1 outer-perimeter "
                     "site")
    return None


def forced_proof(grid: SiteGrid, entry: int | None) -> Proof | None:
    """Contradictions among the forced edges: both directions, a cycle, into the entry, or a
    site whose walkable neighbours are all forced successors (a second source) or all forced
    predecessors (a sink that is not a height-1 outer-perimeter site).

    >>> from termesc.structure import Structure
    >>> ridge = Structure.from_rows([[4, 4, 4, 4, 4, 4, 3, 2, 1], [4, 4, 4, 4, 4, 4, 0, 0, 0],
    ...     [1, 2, 2, 4, 4, 4, 0, 0, 0], [1, 1, 2, 4, 4, 4, 0, 0, 0],
    ...     [1, 1, 1, 3, 2, 1, 0, 0, 0], [1, 1, 1, 1, 1, 1, 0, 0, 0]])
    >>> proof = forced_proof(SiteGrid.from_structure(ridge), None)
    >>> proof.sites
    ((2, 2), (1, 2), (2, 3))
    """
    reasons, proof = _forced_with_reasons(grid)
    if proof is not None:
        return proof
    proof = _all_forced_proof(grid, entry, reasons)
    if proof is not None:
        return proof
    forced = [(i, j) for i, j, _, _ in reasons]
    pairs = set(forced)
    for i, j in forced:
        if (j, i) in pairs:
            return Proof("sandwich", (grid.site(i), grid.site(j)),
                         f"no-sandwich rule: ({grid.site(i)[0]},{grid.site(i)[1]}) and "
                         f"({grid.site(j)[0]},{grid.site(j)[1]}) must each be a successor of the "
                         "other (each has a neighbour beyond a cliff it can never reach)")
    if entry is not None:
        into = [i for i, j in forced if j == entry]
        if into:
            return Proof("entry", (grid.site(entry), grid.site(into[0])),
                         f"the entry {grid.site(entry)} must be a successor of "
                         f"{grid.site(into[0])} (no-sandwich rule), but the entry has no "
                         "predecessor")
    # a cycle among forced edges: peel sources of the forced subgraph
    succ: dict[int, list[int]] = {}
    indeg: dict[int, int] = {}
    for i, j in pairs:
        succ.setdefault(i, []).append(j)
        indeg[j] = indeg.get(j, 0) + 1
        indeg.setdefault(i, 0)
    ready = [v for v, k in indeg.items() if k == 0]
    seen = 0
    while ready:
        v = ready.pop()
        seen += 1
        for w in succ.get(v, []):
            indeg[w] -= 1
            if indeg[w] == 0:
                ready.append(w)
    if seen < len(indeg):
        cyc = sorted(v for v, k in indeg.items() if k > 0)
        sites = grid.sites(np.array(cyc, dtype=np.int64))
        return Proof("sandwich", sites, f"no-sandwich rule: the successors it forces form a "
                     f"cycle through {_fmt(sites)}")
    return None
