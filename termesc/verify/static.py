"""Static verification: the robot model's rules for a structpath, checked on the graph.

Everything is computed on flat cell indices ``y * width + x`` with numpy where it can be; the
few whole-graph passes (topological order, per-level depth-first labels for the no-sandwich
rule) are linear loops, so a million-site structpath is checked in seconds.

The no-sandwich rule: for every site X and each pair of opposite neighbours A, B that are both
sites, with ``m = min(t[X], t[A], t[B])``, A or B must be reachable from X along edges through
sites whose targets are at least ``m``. Queries are answered, cheapest first, by a direct edge;
for a single chain by segment numbers along it (vectorised); otherwise by depth-first labels of
the subgraph of sites with targets >= m (a tree descendant is reachable; a later post-order
number or one below the lowest post-order number reachable from X is not), and the few
queries left undecided by a depth-first search pruned by those same labels.

For a well-formed DAG with steps of at most 1, this rule holds exactly when no order of
attachments sandwiches a block (docs/verify.md proves it from the persistence of the rule);
the explorers check the same independently.
"""

from __future__ import annotations

from collections import deque

import numpy as np
import numpy.typing as npt

from termesc.structure import Site
from termesc.verify.document import ParsedStructpath
from termesc.verify.removal import way_out
from termesc.verify.report import RULES, Violation
from termesc.wording import site_text, sites_text

#: At most this many violations of one code are listed; the rest are counted in ``omitted``.
MAX_PER_CODE = 20

IntArray = npt.NDArray[np.int64]
BoolArray = npt.NDArray[np.bool_]


class Collector:
    """Violations in the order found, a few per code, with counts of the ones left out."""

    def __init__(self) -> None:
        self.violations: list[Violation] = []
        self.omitted: dict[str, int] = {}
        self._counts: dict[str, int] = {}

    def add(self, code: str, message: str, sites: list[Site],
            witness: list[Site] | None = None) -> None:
        count = self._counts.get(code, 0)
        self._counts[code] = count + 1
        if count < MAX_PER_CODE:
            self.violations.append(Violation(code, RULES[code], message, sites, witness))
        else:
            self.omitted[code] = self.omitted.get(code, 0) + 1


class _Graph:
    """The valid edges of a structpath as CSR arrays over flat cell indices."""

    def __init__(self, cells: int, src: IntArray, dst: IntArray) -> None:
        self.cells = cells
        self.src = src
        self.dst = dst
        order = np.argsort(src, kind="stable")
        counts = np.bincount(src, minlength=cells)
        self.ptr = np.zeros(cells + 1, dtype=np.int64)
        np.cumsum(counts, out=self.ptr[1:])
        self.succ = dst[order]
        self.outdeg = counts
        self.indeg = np.bincount(dst, minlength=cells)
        self._lists: tuple[list[int], list[int]] | None = None
        self._steps: BoolArray | None = None

    def lists(self) -> tuple[list[int], list[int]]:
        """Successors and row pointers as Python lists (for the loops), built once."""
        if self._lists is None:
            self._lists = (self.succ.tolist(), self.ptr.tolist())
        return self._lists

    def has_step(self, a: IntArray, direction: IntArray | int, width: int) -> BoolArray:
        """Whether an edge leaves ``a[i]`` in ``direction`` (N, E, S, W = 0..3): a table of the
        four directions out of every cell (every edge here joins 4-adjacent sites)."""
        if self._steps is None:
            self._steps = np.zeros((self.cells, 4), dtype=bool)
            self._steps[self.src, _direction(self.dst - self.src, width)] = True
        found: BoolArray = self._steps[a, direction]
        return found


def _direction(step: IntArray, width: int) -> IntArray:
    """N, E, S, W (0..3) of the 4-neighbour ``step`` cells away (N and S first: on a grid one
    cell wide a step of 1 is a row)."""
    found: IntArray = np.where(step == -width, 0, np.where(
        step == width, 2, np.where(step == 1, 1, 3)))
    return found


def check_static(parsed: ParsedStructpath) -> tuple[list[Violation], dict[str, int]]:
    """Every static rule; returns the violations found (a few per code) and omitted counts."""
    out = Collector()
    structure = parsed.structure
    width, depth = structure.width, structure.depth
    cells = width * depth
    target = np.ascontiguousarray(structure.target, dtype=np.int64).ravel()
    is_site = target > 0
    site_count = int(is_site.sum())

    def at(i: int) -> Site:
        return (int(i) % width, int(i) // width)

    def named(i: int) -> str:
        return site_text(at(i))

    entry_text = site_text(parsed.entry)

    # E601: edges between 4-adjacent sites only
    src, dst = parsed.edge_ids[:, 0], parsed.edge_ids[:, 1]
    manhattan = np.abs(src % width - dst % width) + np.abs(src // width - dst // width)
    good = (manhattan == 1) & is_site[src] & is_site[dst]
    for a, b in parsed.edge_ids[~good].tolist():
        if not (is_site[a] and is_site[b]):
            what = "a cell without a block"
        else:
            what = "sites that are not 4-adjacent"
        out.add("E601", f"edge {named(a)} -> {named(b)} joins {what}", [at(a), at(b)])
    graph = _Graph(cells, src[good], dst[good])
    src, dst = graph.src, graph.dst

    # E602: every site covered
    isolated = is_site & (graph.indeg == 0) & (graph.outdeg == 0)
    if site_count == 1:
        isolated[:] = False
    for i in np.flatnonzero(isolated).tolist():
        out.add("E602", f"site {named(i)} is on no edge of the structpath", [at(i)])

    # E604: a single entry, height 1, on the outer perimeter
    entry = parsed.entry[1] * width + parsed.entry[0]
    perimeter = structure.outer_perimeter
    if not is_site[entry]:
        out.add("E604", f"entry {entry_text} is not a site", [parsed.entry])
    else:
        if target[entry] != 1:
            out.add("E604", f"entry {entry_text} has target height {target[entry]}, not 1",
                    [parsed.entry])
        if parsed.entry not in perimeter:
            out.add("E604", f"entry {entry_text} is not on the outer perimeter",
                    [parsed.entry])
        elif not way_out(structure.target, parsed.entry):
            out.add("E624", f"entry {entry_text} is reached only through a trench: every "
                    "ground cell beside it lies between two cells 3 or more high, or leads "
                    "off the grid only through one, and robots carry their blocks to it",
                    [parsed.entry])
        if graph.indeg[entry]:
            preds = [at(int(a)) for a in src[dst == entry].tolist()]
            out.add("E604", f"entry {entry_text} has a predecessor", [parsed.entry, *preds])
    fixed = structure.entry
    if fixed is not None and fixed != parsed.entry:
        out.add("E604", f"entry {entry_text} is not the structure's fixed entry {site_text(fixed)}",
                [parsed.entry, fixed])
    sources = np.flatnonzero(is_site & (graph.indeg == 0) & ~isolated)
    for i in sources.tolist():
        if i != entry:
            out.add("E604", f"site {named(i)} has no predecessor but is not the entry "
                            f"{entry_text}", [at(i)])

    # E605: exits are the sites without successors, height 1, on the outer perimeter
    sinks = set(np.flatnonzero(is_site & (graph.outdeg == 0) & ~isolated).tolist())
    declared = {y * width + x for x, y in parsed.exits}
    for i in sorted(sinks - declared):
        out.add("E605", f"site {named(i)} has no successor but is not a declared exit", [at(i)])
    for i in sorted(declared - sinks):
        why = "is not a site" if not is_site[i] else "has a successor"
        if is_site[i] and isolated[i]:
            continue
        out.add("E605", f"declared exit {named(i)} {why}", [at(i)])
    for i in sorted(sinks):
        if target[i] != 1:
            out.add("E605", f"exit {named(i)} has target height {target[i]}, not 1", [at(i)])
        if at(i) not in perimeter:
            out.add("E605", f"exit {named(i)} is not on the outer perimeter", [at(i)])

    # E607: height steps of at most 1 along edges
    steps = np.abs(target[src] - target[dst])
    for k in np.flatnonzero(steps >= 2).tolist():
        a, b = int(src[k]), int(dst[k])
        out.add("E607", f"edge {named(a)} -> {named(b)} has a step of {steps[k]} "
                        f"({target[a]} to {target[b]})", [at(a), at(b)])

    # E608: no trench
    _check_trenches(target.reshape(depth, width), out)

    # E612 (kind path), E603 (acyclic), E606 (reachable)
    chain_order = _check_path_kind(parsed, graph, is_site, out) if parsed.kind == "path" else None
    topo = chain_order if chain_order is not None else _topological_order(graph, is_site)
    if topo is None:
        cycle = _find_cycle(graph, is_site)
        out.add("E603", "cycle " + " -> ".join(named(i) for i in [*cycle, cycle[0]]),
                [at(i) for i in cycle])
    else:
        only_entry = is_site[entry] and len(sources) == 1 and int(sources[0]) == entry
        if not only_entry:
            reached = _reachable_from(graph, entry) if is_site[entry] else np.zeros(cells, bool)
            for i in np.flatnonzero(is_site & ~reached & ~isolated).tolist():
                out.add("E606", f"site {named(i)} cannot be reached from the entry", [at(i)])
        # E609: no sandwich, at every level
        # one chain through every site (isolated sites would sit at its start in ``topo``)
        is_chain = chain_order is not None or (
            len(sources) == 1 and not isolated.any()
            and int(graph.indeg.max(initial=0)) <= 1
            and int(graph.outdeg.max(initial=0)) <= 1)
        _check_sandwiches(target, width, depth, graph, np.asarray(topo, dtype=np.int64),
                          is_chain, out)
    return out.violations, out.omitted


def trenches(grid: IntArray) -> list[tuple[Site, Site, Site]]:
    """Every site in a trench (flanked on opposite sides by sites more than 2 higher), with
    the two flanking sites, row-major per axis."""
    depth, width = grid.shape
    padded = np.pad(grid, 1)
    found: list[tuple[Site, Site, Site]] = []
    for (ax, ay), (bx, by) in (((0, -1), (0, 1)), ((-1, 0), (1, 0))):
        ta = padded[1 + ay:1 + ay + depth, 1 + ax:1 + ax + width]
        tb = padded[1 + by:1 + by + depth, 1 + bx:1 + bx + width]
        trench = (grid > 0) & (ta - grid > 2) & (tb - grid > 2)
        found.extend(((x, y), (x + ax, y + ay), (x + bx, y + by))
                     for y, x in np.argwhere(trench).tolist())
    return found


def _check_trenches(grid: IntArray, out: Collector) -> None:
    for (x, y), a, b in trenches(grid):
        out.add("E608", f"site {site_text((x, y))} (target {grid[y, x]}) lies in a trench "
                        f"between {site_text(a)} (target {grid[a[1], a[0]]}) and "
                        f"{site_text(b)} (target {grid[b[1], b[0]]})",
                [(x, y), a, b])


def _check_path_kind(parsed: ParsedStructpath, graph: _Graph, is_site: BoolArray,
                     out: Collector) -> list[int] | None:
    """E612/E602 for kind "path"; the path as a topological order when it is a valid chain."""
    width, cells = parsed.structure.width, graph.cells
    assert parsed.path_ids is not None
    ids = parsed.path_ids
    ok = True

    def at(i: int) -> Site:
        return (int(i) % width, int(i) // width)

    def named(i: int) -> str:
        return site_text(at(i))

    entry_text = site_text(parsed.entry)

    off = ids[~is_site[ids]]
    for i in off.tolist():
        out.add("E612", f"path visits {named(i)}, which is not a site", [at(i)])
        ok = False
    visits = np.bincount(ids, minlength=cells)
    for i in np.flatnonzero(visits > 1).tolist():
        out.add("E612", f"path visits {named(i)} more than once", [at(i)])
        ok = False
    for i in np.flatnonzero(is_site & (visits == 0)).tolist():
        out.add("E602", f"site {named(i)} is not on the path", [at(i)])
        ok = False
    path_keys = np.sort(ids[:-1] * cells + ids[1:])
    edge_keys = np.sort(parsed.edge_ids[:, 0] * cells + parsed.edge_ids[:, 1])
    if not np.array_equal(path_keys, edge_keys):
        for k in path_keys[~_sorted_member(path_keys, edge_keys)].tolist():
            out.add("E612", f"path steps {named(k // cells)} -> {named(k % cells)} but the edges "
                            f"lack it", [at(k // cells), at(k % cells)])
            ok = False
        for k in edge_keys[~_sorted_member(edge_keys, path_keys)].tolist():
            out.add("E612", f"edge {named(k // cells)} -> {named(k % cells)} is not a step of the "
                            f"path", [at(k // cells), at(k % cells)])
            ok = False
    first, last = at(int(ids[0])), at(int(ids[-1]))
    if first != parsed.entry:
        out.add("E612", f"path starts at {site_text(first)}, not at the entry {entry_text}",
                [first, parsed.entry])
        ok = False
    if list(parsed.exits) != [last]:
        out.add("E612", f"path ends at {site_text(last)}, but the exits are "
                            f"{sites_text(parsed.exits)}",
                [last, *parsed.exits])
        ok = False
    if not ok or len(graph.src) != len(ids) - 1:
        return None
    order: list[int] = ids.tolist()
    return order


def _sorted_member(values: IntArray, sorted_pool: IntArray) -> BoolArray:
    """Which of ``values`` occur in the sorted array ``sorted_pool``."""
    if len(sorted_pool) == 0:
        return np.zeros(len(values), dtype=bool)
    found = np.minimum(np.searchsorted(sorted_pool, values), len(sorted_pool) - 1)
    result: BoolArray = sorted_pool[found] == values
    return result


#: Kahn's algorithm takes a level of sources at least this wide with numpy (a wavefront over a
#: million sites has levels of hundreds), a narrower one in a Python loop.
PEEL_MIN_WIDTH = 64


def _topological_order(graph: _Graph, is_site: BoolArray) -> IntArray | None:
    """Kahn's algorithm over the sites, level by level; None when there is a cycle.

    A wide level is peeled with numpy, a narrow one in a Python loop over lists (a chain of a
    million sites would otherwise cost a million numpy calls); the in-degrees are kept in both
    forms, each brought up to date with the entries the other changed.
    """
    indeg = graph.indeg.copy()
    claim = np.zeros(graph.cells, dtype=np.int64)
    left: list[int] | None = None  # the Python copy, made at the first narrow level
    changed: list[int] = []  # sites whose Python in-degree moved since numpy last looked
    succ_list: list[int] = []
    ptr_list: list[int] = []
    frontier: list[int] | IntArray = np.flatnonzero(is_site & (indeg == 0))
    levels: list[list[int] | IntArray] = []
    # narrow levels also go to numpy until they have cost about what making the lists costs
    narrow_budget = graph.cells // 512
    while len(frontier):
        levels.append(frontier)
        wide = len(frontier) >= PEEL_MIN_WIDTH
        if not wide and left is None and narrow_budget > 0:
            narrow_budget -= 1
            wide = True
        if wide:
            if changed:
                assert left is not None
                touched = np.unique(np.asarray(changed, dtype=np.int64))
                indeg[touched] = [left[w] for w in touched.tolist()]
                changed = []
            sites = np.asarray(frontier, dtype=np.int64)
            counts = graph.outdeg[sites]
            total = int(counts.sum())
            # the successors of every frontier site: their CSR ranges laid end to end
            first = np.repeat(graph.ptr[sites] - np.cumsum(counts) + counts, counts)
            heads = graph.succ[first + np.arange(total, dtype=np.int64)]
            np.subtract.at(indeg, heads, 1)
            # one copy of each head (the last writer of claim wins): no sort needed
            slot = np.arange(heads.size, dtype=np.int64)
            claim[heads] = slot
            heads = heads[claim[heads] == slot]
            if left is not None:
                for w, value in zip(heads.tolist(), indeg[heads].tolist(), strict=True):
                    left[w] = value
            frontier = heads[indeg[heads] == 0]
            continue
        if left is None:
            left = indeg.tolist()
            succ_list, ptr_list = graph.lists()
        following: list[int] = []
        for v in (frontier.tolist() if isinstance(frontier, np.ndarray) else frontier):
            for j in range(ptr_list[v], ptr_list[v + 1]):
                w = succ_list[j]
                left[w] -= 1
                changed.append(w)
                if left[w] == 0:
                    following.append(w)
        frontier = following
    if sum(map(len, levels)) != int(is_site.sum()):
        return None
    order: IntArray = np.concatenate([np.asarray(level, dtype=np.int64) for level in levels]) \
        if levels else np.zeros(0, dtype=np.int64)
    return order


def _find_cycle(graph: _Graph, is_site: BoolArray) -> list[int]:
    """One cycle among the sites Kahn's algorithm could not order (each has a predecessor left)."""
    indeg = graph.indeg.copy()
    queue = deque(np.flatnonzero(is_site & (indeg == 0)).tolist())
    succ, ptr = graph.succ, graph.ptr
    while queue:
        v = queue.popleft()
        for w in succ[ptr[v]:ptr[v + 1]].tolist():
            indeg[w] -= 1
            if indeg[w] == 0:
                queue.append(w)
    left = set(np.flatnonzero(indeg > 0).tolist())
    preds: dict[int, int] = {}
    for a, b in zip(graph.src.tolist(), graph.dst.tolist(), strict=True):
        if a in left and b in left:
            preds.setdefault(b, a)
    v = min(left)
    seen: dict[int, int] = {}
    walk: list[int] = []
    while v not in seen:
        seen[v] = len(walk)
        walk.append(v)
        v = preds[v]
    cycle = walk[seen[v]:]
    cycle.reverse()
    return cycle


def _reachable_from(graph: _Graph, start: int) -> BoolArray:
    reached = np.zeros(graph.cells, dtype=bool)
    reached[start] = True
    queue = [start]
    succ, ptr = graph.succ.tolist(), graph.ptr.tolist()
    for v in queue:
        for k in range(ptr[v], ptr[v + 1]):
            w = succ[k]
            if not reached[w]:
                reached[w] = True
                queue.append(w)
    return reached


# -- the no-sandwich rule ---------------------------------------------------------------------

def _sandwich_queries(target: IntArray, width: int, depth: int
                      ) -> tuple[IntArray, IntArray, IntArray, IntArray, IntArray, IntArray]:
    """Every (X, A, B, m): opposite site neighbours A, B of site X and m = min of the targets;
    and the directions of A and B from X."""
    grid = target.reshape(depth, width)
    padded = np.pad(grid, 1)
    xs, as_, bs, ms, das, dbs = [], [], [], [], [], []
    for ((ax, ay), (bx, by)), (da, db) in zip((((0, -1), (0, 1)), ((-1, 0), (1, 0))),
                                              ((0, 2), (3, 1)), strict=True):
        ta = padded[1 + ay:1 + ay + depth, 1 + ax:1 + ax + width]
        tb = padded[1 + by:1 + by + depth, 1 + bx:1 + bx + width]
        mask = (grid > 0) & (ta > 0) & (tb > 0)
        x = np.flatnonzero(mask)
        xs.append(x)
        as_.append(x + ay * width + ax)
        bs.append(x + by * width + bx)
        ms.append(np.minimum(np.minimum(grid, ta), tb)[mask])
        das.append(np.full(x.size, da, dtype=np.int64))
        dbs.append(np.full(x.size, db, dtype=np.int64))
    return (np.concatenate(xs), np.concatenate(as_), np.concatenate(bs), np.concatenate(ms),
            np.concatenate(das), np.concatenate(dbs))


def _check_sandwiches(target: IntArray, width: int, depth: int, graph: _Graph, topo: IntArray,
                      is_chain: bool, out: Collector) -> None:
    qx, qa, qb, qm, qda, qdb = _sandwich_queries(target, width, depth)
    open_ = ~(graph.has_step(qx, qda, width) | graph.has_step(qx, qdb, width))
    qx, qa, qb, qm = qx[open_], qa[open_], qb[open_], qm[open_]
    broken: list[tuple[int, int, int, int]] = []
    tl: list[int] | None = None
    for level in np.unique(qm).tolist():
        sel = qm == level
        x, a, b = qx[sel], qa[sel], qb[sel]
        if is_chain:
            reach_a, reach_b = _chain_reach(target, topo, graph.cells, level, x, a, b)
            bad = ~(reach_a | reach_b)
        else:
            if tl is None:
                tl = target.tolist()
            bad = np.ones(len(x), dtype=bool)
            if len(x) <= LOCAL_SEARCH_MAX_QUERIES:
                # a few queries: a short search settles almost all of them
                for k, (xi, ai, bi) in enumerate(zip(x.tolist(), a.tolist(), b.tolist(),
                                                     strict=True)):
                    if _near_reach(graph, tl, level, xi, ai, bi):
                        bad[k] = False
            if bad.any():
                labels = _Labels(tl, graph, topo, level, starts=x[bad])
                undecided = np.flatnonzero(bad)
                xs, as_, bs = x[undecided], a[undecided], b[undecided]
                bad[undecided] = ~(labels.reaches(xs, as_) | labels.reaches(xs, bs))
        broken.extend(zip(x[bad].tolist(), a[bad].tolist(), b[bad].tolist(),
                          [level] * int(bad.sum()), strict=True))
    broken.sort()
    for x_id, a_id, b_id, level in broken:
        xs_, as_s, bs_ = ((i % width, i // width) for i in (x_id, a_id, b_id))
        out.add("E609", f"site {site_text(xs_)} can get its level-{level} block after both "
                        f"{site_text(as_s)} and {site_text(bs_)} have theirs: neither is "
                        f"reachable from it through sites of target >= {level}", [xs_, as_s, bs_])


#: Levels with at most this many open queries try a short search from each first.
LOCAL_SEARCH_MAX_QUERIES = 4096
#: How many sites the short search may visit before it leaves the query to the labels.
LOCAL_SEARCH_SITES = 64


def _near_reach(graph: _Graph, tl: list[int], level: int, start: int, a: int, b: int) -> bool:
    """True when A or B is found within a few sites of X (False means: not found nearby)."""
    succ, ptr = graph.lists()
    seen = {start}
    queue = [start]
    for v in queue:
        for k in range(ptr[v], ptr[v + 1]):
            w = succ[k]
            if w in (a, b):
                return True
            if w not in seen and tl[w] >= level:
                seen.add(w)
                queue.append(w)
        if len(queue) > LOCAL_SEARCH_SITES:
            return False
    return False


def _chain_reach(target: IntArray, order: IntArray, cells: int, level: int, x: IntArray,
                 a: IntArray, b: IntArray) -> tuple[BoolArray, BoolArray]:
    """On a single chain: Y is reachable from X iff it comes later with no low site between."""
    position = np.full(cells, -1, dtype=np.int64)
    position[order] = np.arange(len(order))
    segment = np.cumsum(target[order] < level)
    px = position[x]

    def reach(y: IntArray) -> BoolArray:
        py = position[y]
        result: BoolArray = (py > px) & (segment[py] == segment[px])
        return result

    return reach(a), reach(b)


class _Labels:
    """Depth-first labels of the subgraph of sites with target >= level (exact reachability)."""

    def __init__(self, tl: list[int], graph: _Graph, topo: IntArray, level: int,
                 starts: IntArray) -> None:
        """Label what is reachable from ``starts`` (taken in topological order).

        Everything reachable from a start is labelled, which is all a query from it needs; an
        unlabelled site (post-order -1) is not reachable from any start.
        """
        self.level = level
        cells = graph.cells
        self.tl = tl
        self.succ, self.ptr = succ, ptr = graph.lists()
        pre = [-1] * cells
        post = [-1] * cells
        low = [-1] * cells
        clock_pre = clock_post = 0
        wanted = np.zeros(cells, dtype=bool)
        wanted[starts] = True
        for root in topo[wanted[topo]].tolist():
            if pre[root] >= 0:
                continue
            pre[root] = clock_pre
            clock_pre += 1
            stack = [(root, ptr[root])]
            while stack:
                v, k = stack[-1]
                end = ptr[v + 1]
                child = -1
                while k < end:
                    w = succ[k]
                    k += 1
                    if tl[w] >= level and pre[w] < 0:
                        child = w
                        break
                if child < 0:
                    stack.pop()
                    lowest = clock_post
                    for j in range(ptr[v], end):
                        w = succ[j]
                        if tl[w] >= level and low[w] < lowest:
                            lowest = low[w]
                    post[v] = clock_post
                    low[v] = lowest
                    clock_post += 1
                else:
                    stack[-1] = (v, k)
                    pre[child] = clock_pre
                    clock_pre += 1
                    stack.append((child, ptr[child]))
        self.pre = np.asarray(pre, dtype=np.int64)
        self.post = np.asarray(post, dtype=np.int64)
        self.low = np.asarray(low, dtype=np.int64)
        self._post_list, self._low_list = post, low

    def reaches(self, x: IntArray, y: IntArray) -> BoolArray:
        """Whether each ``y[i]`` is reachable from ``x[i]`` in the subgraph."""
        px, py = self.post[x], self.post[y]
        descendant = (self.pre[y] > self.pre[x]) & (py < px)
        excluded = (py > px) | (py < self.low[x])
        result = descendant.copy()
        for i in np.flatnonzero(~descendant & ~excluded).tolist():
            result[i] = self._search(int(x[i]), int(y[i]))
        return result

    def _search(self, start: int, goal: int) -> bool:
        post, low, tl, level = self._post_list, self._low_list, self.tl, self.level
        goal_post = post[goal]
        seen = {start}
        stack = [start]
        while stack:
            v = stack.pop()
            for k in range(self.ptr[v], self.ptr[v + 1]):
                w = self.succ[k]
                if w == goal:
                    return True
                if w in seen or tl[w] < level or not (low[w] <= goal_post <= post[w]):
                    continue
                seen.add(w)
                stack.append(w)
        return False
