"""Removal paths for temporary blocks: the compiler's own check of R0-R3, and a search.

With full heights ``f = p + t`` along a removal path (``p`` permanent, ``t`` temporary), robots
that take the top block of the step they have just come down (when it is temporary) remove
every temporary block safely, for any number of robots, when the path is simple and
4-connected over sites and holds the temporary blocks (R0), ``f`` is walkable along it and it
starts and ends at height <= 1 beside the ground (R1), ``p`` is walkable along it (R2), and
where ``t_i > 0``, ``p(i+1) <= p(i)``, the ground beyond the end counting as 0 (R3). The
verifier checks the same rules with code of its own (:mod:`termesc.verify.removal`).

The search tries first the paper's form: the build path up to the site where it leaves the
staircase, a step across, and the rest of the build path from where it comes back (the
staircase's two lanes, the structure left out); then a depth-first search over the temporary
sites of each staircase and the sites next to them.

>>> from termesc.structure import Structure
>>> s = Structure(heights=[[1, 1, 3, 1, 1]], temporary=[[0, 1, 0, 1, 0]])
>>> first_problem(s, [(0, 0), (1, 0), (2, 0), (3, 0), (4, 0)])[:58]
'removal path steps (1,0) -> (2,0) from permanent height 1 '
"""

from __future__ import annotations

import time
from collections import deque
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass

import numpy as np

from termesc.search.rules import fmt
from termesc.structure import OFFSETS, Site, Structure, site_groups

#: Partial paths the depth-first search may try per staircase before it gives up.
ROUTE_SEARCH_NODES = 200_000


@dataclass(frozen=True)
class Route:
    """A removal path and the build-path site it leaves from (None: it does not)."""

    sites: tuple[Site, ...]
    leaves_from: Site | None = None


@dataclass(frozen=True)
class RouteSearch:
    """Removal paths covering every temporary block, or why there are none."""

    routes: tuple[Route, ...] | None
    reason: str = ""
    #: the site the reason is about (a temporary block that cannot be removed), if one is
    where: Site | None = None
    #: the search ran out of nodes or time: the reason is no proof
    gave_up: bool = False


def _p(structure: Structure, s: Site) -> int:
    return int(structure.heights[s[1], s[0]])


def _t(structure: Structure, s: Site) -> int:
    temp = structure.temporary
    return 0 if temp is None else int(temp[s[1], s[0]])


def first_problem(structure: Structure, route: Sequence[Site]) -> str | None:
    """The first rule of R0-R3 that ``route`` breaks on ``structure`` (None: it keeps them).

    Only this route's own rules; that the routes together hold every temporary block is the
    caller's check.
    """
    depth, width = structure.depth, structure.width
    inside = [0 <= x < width and 0 <= y < depth for x, y in route]
    # the heights along the route, read once (the planners ask this of long routes thousands
    # of times); a cell beyond the grid reads 0, which is no site
    xs = np.asarray([x if ok else 0 for (x, _), ok in zip(route, inside, strict=True)], dtype=int)
    ys = np.asarray([y if ok else 0 for (_, y), ok in zip(route, inside, strict=True)], dtype=int)
    full = [f if ok else 0 for f, ok in zip(structure.target[ys, xs].tolist(), inside,
                                           strict=True)]
    perm = structure.heights[ys, xs].tolist()
    seen: set[Site] = set()
    for i, s in enumerate(route):
        if full[i] <= 0:
            return f"removal path step {i} {fmt(s)} is not a site (R0)"
        if s in seen:
            return f"removal path visits {fmt(s)} twice (R0)"
        seen.add(s)
        if i and abs(s[0] - route[i - 1][0]) + abs(s[1] - route[i - 1][1]) != 1:
            return f"removal path jumps from {fmt(route[i - 1])} to {fmt(s)} (R0)"
    out = structure.outside
    for i in (0, len(route) - 1):
        end = route[i]
        x, y = end
        beside = bool(out[y, x + 1] or out[y + 2, x + 1] or out[y + 1, x] or out[y + 1, x + 2])
        if full[i] > 1 or not beside:
            return (f"removal path cannot start or end at {fmt(end)}: height "
                    f"{full[i]}, {'on' if beside else 'off'} the outer perimeter (R1)")
    x, y = route[-1]
    if not (x in (0, structure.width - 1) or y in (0, structure.depth - 1)):
        # a remover steps off the end holding its block: onto ground with a way out in no
        # trench (the verifier's E623)
        out = structure.open_outside
        if not (out[y, x + 1] or out[y + 2, x + 1] or out[y + 1, x] or out[y + 1, x + 2]):
            return (f"removal path cannot end at {fmt(route[-1])}: the ground beside it leads "
                    "out only through a trench, and a remover steps off there holding its "
                    "block (E623)")
    for i in range(1, len(route)):
        a, b = route[i - 1], route[i]
        if abs(full[i - 1] - full[i]) > 1:
            return (f"removal path steps {fmt(a)} -> {fmt(b)} from height {full[i - 1]} "
                    f"to {full[i]} (R1)")
        if abs(perm[i - 1] - perm[i]) > 1:
            return (f"removal path steps {fmt(a)} -> {fmt(b)} from permanent height "
                    f"{perm[i - 1]} to {perm[i]} (R2: taking the temporary blocks "
                    "there opens a drop of 2 or more)")
    for i, s in enumerate(route):
        if full[i] > perm[i]:
            after = perm[i + 1] if i + 1 < len(route) else 0
            if after > perm[i]:
                return (f"the lowest temporary block of {fmt(s)} can never be taken: the "
                        f"removal path goes on to permanent height {after} above its "
                        f"{perm[i]} (R3)")
    return None


def temporary_sites(structure: Structure) -> list[Site]:
    """Sites holding temporary blocks, row-major."""
    if structure.temporary is None:
        return []
    ys, xs = np.nonzero(structure.temporary)
    return [(int(x), int(y)) for x, y in zip(xs.tolist(), ys.tolist(), strict=True)]


def along_build_path(structure: Structure, path: Sequence[Site]) -> Route | None:
    """The paper's form: ``path[:i+1] + path[j:]`` with ``path[i]`` and ``path[j]`` neighbours
    and no temporary block in between, the shortest such route that keeps R0-R3."""
    temps = set(temporary_sites(structure))
    if not temps:
        return None
    position = {s: k for k, s in enumerate(path)}
    has_temp = [s in temps for s in path]
    # temps_before[k]: temporary sites among path[:k]
    temps_before = np.concatenate([[0], np.cumsum(has_temp)]).tolist()
    best: Route | None = None
    for i, a in enumerate(path):
        for dx, dy in OFFSETS:
            j = position.get((a[0] + dx, a[1] + dy), -1)
            if j <= i + 1 or temps_before[j] - temps_before[i + 1] > 0:
                continue
            route = tuple(path[:i + 1]) + tuple(path[j:])
            if (best is None or len(route) < len(best.sites)) and first_problem(
                    structure, route) is None:
                best = Route(route, a)
    if best is None and first_problem(structure, path) is None:
        best = Route(tuple(path), None)
    return best


def search_routes(structure: Structure, build_path: Sequence[Site] | None = None,
                  time_limit_s: float = 10.0) -> RouteSearch:
    """Removal paths that hold every temporary block of ``structure`` and keep R0-R3.

    With a single ``build_path``, the paper's form is tried first. Otherwise each staircase (a
    4-connected group of temporary sites) gets its own path, found by a depth-first search over
    its sites and the sites beside them.
    """
    temps = temporary_sites(structure)
    if not temps:
        return RouteSearch(())
    if build_path is not None:
        route = along_build_path(structure, build_path)
        if route is not None:
            return RouteSearch((route,))
    routes: list[Route] = []
    deadline = time.perf_counter() + time_limit_s
    for group in _staircases(structure, temps):
        found = _route_for(structure, group, deadline)
        if isinstance(found, RouteSearch):
            return found
        leaves = None
        if build_path is not None and found[0] == build_path[0]:
            k = 0
            while k + 1 < len(found) and k + 1 < len(build_path) and \
                    found[k + 1] == build_path[k + 1]:
                k += 1
            leaves = found[k] if k + 1 < len(found) else None
        routes.append(Route(found, leaves))
    return RouteSearch(tuple(routes))


def _staircases(structure: Structure, temps: list[Site]) -> list[list[Site]]:
    """The 4-connected groups of temporary sites, largest first."""
    return sorted(site_groups(temps), key=len, reverse=True)


def _route_for(structure: Structure, group: list[Site], deadline: float
               ) -> tuple[Site, ...] | RouteSearch:
    """A route through every site of ``group`` (plus neighbours), or why none exists."""
    blocked = _hopeless_site(structure, group)
    if blocked is not None:
        return blocked
    members = set(group)
    cells = set(group)
    for x, y in group:
        for dx, dy in OFFSETS:
            n = (x + dx, y + dy)
            if structure.is_site(n) and _t(structure, n) == 0:
                cells.add(n)
    ends = [s for s in sorted(cells, key=lambda s: (s[1], s[0]))
            if structure.height(s) <= 1 and s in structure.outer_perimeter]
    if not ends:  # a scaffold inside the structure: removers walk to it over permanent sites
        cells |= _corridor(structure, group)
        ends = [s for s in sorted(cells, key=lambda s: (s[1], s[0]))
                if structure.height(s) <= 1 and s in structure.outer_perimeter]
    if not ends:
        s = group[0]
        return RouteSearch(None, f"the staircase at {fmt(s)} has no site at height 1 or less "
                           "on the outer perimeter where removers could climb on or step off "
                           "(R1)", s)

    # the steps a remover may take between the cells (R1, R2 and R3's drain), worked out once:
    # the search below asks for them at every one of its up to ROUTE_SEARCH_NODES nodes
    level = {c: (structure.height(c), _p(structure, c), _t(structure, c)) for c in cells}

    def step_ok(a: Site, b: Site) -> bool:
        (fa, pa, ta), (fb, pb, _) = level[a], level[b]
        return abs(fa - fb) <= 1 and abs(pa - pb) <= 1 and not (ta > 0 and pb > pa)

    steps = {c: _next_cells(c, cells, set(), step_ok) for c in cells}

    def onward(c: Site, on_path: set[Site]) -> Iterator[Site]:
        return iter([n for n in steps[c] if n not in on_path])

    nodes = 0
    for start in ends:
        path = [start]
        on_path = {start}
        covered = int(start in members)
        stack = [onward(start, on_path)]
        while stack:
            nodes += 1
            if nodes > ROUTE_SEARCH_NODES or (nodes % 4096 == 0
                                              and time.perf_counter() > deadline):
                s = group[0]
                return RouteSearch(None, f"no removal path found for the staircase at {fmt(s)} "
                                   f"within {ROUTE_SEARCH_NODES:,} partial paths", s, True)
            last = path[-1]
            if covered == len(members) and last in ends and len(path) > 1 \
                    and first_problem(structure, path) is None:
                return tuple(path)
            nxt = next(stack[-1], None)
            if nxt is None:
                stack.pop()
                gone = path.pop()
                on_path.discard(gone)
                covered -= int(gone in members)
                continue
            path.append(nxt)
            on_path.add(nxt)
            covered += int(nxt in members)
            stack.append(onward(nxt, on_path))
    s = group[0]
    return RouteSearch(None, f"no simple path holds every temporary block of the staircase at "
                       f"{fmt(s)} ({len(group)} sites) and keeps R1-R3: every path from a "
                       f"site at height 1 beside the ground was tried ({nodes:,} partial paths)",
                       s)


def _corridor(structure: Structure, group: list[Site]) -> set[Site]:
    """Sites without temporary blocks that removers can walk from the outer perimeter (at
    height 1 or less) to ``group`` on: those found by a breadth-first search from the group
    over steps of at most one block, up to one ring past the nearest such perimeter site."""
    members = set(group)
    dist = {s: 0 for s in group}
    queue = deque(group)
    stop: int | None = None
    while queue:
        s = queue.popleft()
        if stop is not None and dist[s] >= stop:
            break
        for dx, dy in OFFSETS:
            n = (s[0] + dx, s[1] + dy)
            if (n in dist or not structure.is_site(n) or _t(structure, n) > 0
                    or abs(structure.height(n) - structure.height(s)) > 1):
                continue
            dist[n] = dist[s] + 1
            queue.append(n)
            if stop is None and structure.height(n) <= 1 and n in structure.outer_perimeter:
                stop = dist[n] + 1
    return {s for s in dist if s not in members}


def _next_cells(cell: Site, cells: set[Site], on_path: set[Site],
                step_ok: Callable[[Site, Site], bool]) -> list[Site]:
    x, y = cell
    out = []
    for dx, dy in OFFSETS:
        n = (x + dx, y + dy)
        if n in cells and n not in on_path and step_ok(cell, n):
            out.append(n)
    return out


def _hopeless_site(structure: Structure, group: list[Site]) -> RouteSearch | None:
    """A temporary site that no removal path can take its blocks from, with the rule why.

    A site in the middle of a removal path needs two neighbours it can step to and from (steps
    of at most 1 at full and at permanent heights, R1 and R2), one of them no higher in
    permanent height (the way on after its last block, R3); an end needs one.
    """
    for s in group:
        f, p = structure.height(s), _p(structure, s)
        can_end = f <= 1 and s in structure.outer_perimeter
        usable: list[Site] = []
        refused: list[str] = []
        for dx, dy in OFFSETS:
            n = (s[0] + dx, s[1] + dy)
            if not structure.is_site(n):
                continue
            df = abs(structure.height(n) - f)
            dp = abs(_p(structure, n) - p)
            if df > 1:
                refused.append(f"{fmt(n)} is {df} away at full height (R1)")
            elif dp > 1:
                refused.append(f"{fmt(n)} is {dp} away at permanent height (R2)")
            else:
                usable.append(n)
        onward = [n for n in usable if _p(structure, n) <= p]
        need = 1 if can_end else 2
        why = "; ".join(refused) if refused else "it has no other site beside it"
        if len(usable) < need:
            return RouteSearch(None, f"the temporary blocks at {fmt(s)} (height {f}, permanent "
                               f"{p}) cannot be on any removal path: a path through it needs "
                               f"{need} neighbour(s) within one step at full and at permanent "
                               f"height, and it has {len(usable)}: {why}", s)
        if not onward and not can_end:
            return RouteSearch(None, f"the lowest temporary block at {fmt(s)} (on permanent "
                               f"height {p}) can never be taken: a remover must step down from "
                               "it to a neighbour of permanent height at most "
                               f"{p} and within 1 of it, and there is none (R3, R2)", s)
    return None
