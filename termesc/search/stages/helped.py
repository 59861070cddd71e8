"""Plans for designs no plain structpath builds: staircases, levels in stages, removal stages.

Where :func:`termesc.search.compile_structure` finds no structpath, this plans with help, in
one document (a staged structpath, format 1.3):

1. staircases where parts are out of reach (:mod:`termesc.search.stages.reach`), on a grid
   grown to hold them;
2. the full target (design plus staircases) built level by level in stages
   (:mod:`termesc.search.stages.runs`, for the sensed hand-over; the layer planner for the
   barrier);
3. one removal stage per staircase, the last placed first (a staircase on a base comes down
   while the base's own staircase still stands for the removers to leave by), each path keeping
   R0-R3 against the heights the stage leaves;
4. the switches between the stages (:mod:`termesc.search.stages.switches`).

The result's stats say what the help costs: temporary blocks against the lower bound of
:func:`lower_bound`, stages and sweeps.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import replace
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

from termesc.plans.staged import Handover, Stage, StagedStructpath
from termesc.search.scaffold.removal import first_problem, search_routes
from termesc.search.stages.layer import Stuck
from termesc.search.stages.outlets import Outlet, Sweep
from termesc.search.stages.reach import ReachPlan, Stair, behind_trenches, plan_reach
from termesc.search.stages.surface import marker_part
from termesc.search.stages.switches import carried_in_trench
from termesc.structure import OFFSETS, Site, Structure

if TYPE_CHECKING:
    from termesc.search.options import CompileOptions, CompileResult

IntArray = npt.NDArray[np.int64]


def _crop(plan: ReachPlan) -> tuple[IntArray, IntArray, tuple[int, int], tuple[int, int]]:
    """The permanent and temporary heights cut to the cells anything stands on (plus a ring
    of ground), the offset of the design's grid in the result, and the cut's corner."""
    full = plan.permanent + plan.temporary
    ys, xs = np.nonzero(full)
    # never inside the design's own grid (an empty border of the design stays, so that the
    # design's (0,0) has an offset of at least 0 in the result)
    x0 = min(max(int(xs.min()) - 1, 0), plan.margin)
    y0 = min(max(int(ys.min()) - 1, 0), plan.margin)
    x1, y1 = min(int(xs.max()) + 2, full.shape[1]), min(int(ys.max()) + 2, full.shape[0])
    perm = plan.permanent[y0:y1, x0:x1]
    temp = plan.temporary[y0:y1, x0:x1]
    return perm.copy(), temp.copy(), (plan.margin - x0, plan.margin - y0), (x0, y0)


def _found_in_turn(perm: IntArray, standing: IntArray, mine: IntArray,
                   routes: tuple[tuple[Site, ...], ...], marker: Site | None
                   ) -> list[Removal] | None:
    """The removal of ``mine`` by ``routes`` (paths that share no cell) as stages robots can
    find: as it is where one path (or no marker), else one path a stage, each while its start
    is joined to the marker over what stands (robots find a start by walking round the
    marker's part, and another path of the same stage, taken first, could cut it off), the
    farthest start first; None where a start is cut off (in the greedy order: another order
    could still work). A path's own rules
    hold alone as they held together: its cells and their heights are its own, and the cells
    beside it stand no higher than before."""
    on_routes = np.zeros_like(mine, dtype=bool)
    for x, y in (c for r in routes for c in r):
        on_routes[y, x] = True
    if marker is None:
        return [(mine, routes)]
    if len(routes) < 2 or (mine[~on_routes] > 0).any():
        far = marker_part(perm + standing, marker)
        return [(mine, routes)] if all(r[0] in far for r in routes) else None
    left = standing.copy()
    todo = list(routes)
    out: list[Removal] = []
    while todo:
        far = marker_part(perm + left, marker)
        ready = [r for r in todo if r[0] in far]
        if not ready:
            return None
        route = max(ready, key=lambda r: far[r[0]])
        piece = np.zeros_like(mine)
        for x, y in route:
            piece[y, x] = mine[y, x]
        out.append((piece, (route,)))
        left = left - piece
        todo.remove(route)
    return out


def _bridge_stages(perm: IntArray, standing: IntArray, bridged: list[list[Site]],
                   rows: list[list[Site]], outside: npt.NDArray[np.bool_],
                   marker: Site | None) -> tuple[list[Stage], IntArray] | str:
    """One removal stage per bridge (``bridged``, in the plan's grid; ``rows``, the same in
    the design's coordinates), each along itself, in an order in which every path starts on
    the marker's part of what stands as its stage begins: robots find a start by walking
    round that part, and a bridge taken first can cut another's start off from it. The
    farthest start from the marker goes first. The stages and the temporary blocks left, or
    why not."""
    standing = standing.copy()
    left = list(range(len(bridged)))
    stages: list[Stage] = []
    while left:
        full = perm + standing
        far = marker_part(full, marker) if marker is not None else {}
        found: list[tuple[int, int, tuple[Site, ...], IntArray]] = []
        why = ""
        for k in left:
            row, given = bridged[k], rows[k]
            mine = np.zeros_like(standing)
            for x, y in row:
                mine[y, x] = standing[y, x]
            after = full - mine
            # named in the design's coordinates
            named = f"the bridge from {given[0]} to {given[-1]} cannot be taken away"
            route = removal_route(Structure(heights=after, temporary=mine), row)
            # a bridge that cannot go yet may go once another has (its reason kept)
            if route is None:
                why = why or f"{named} (R0-R3)"
            elif not (beside_outside(outside, route[0])
                      and beside_outside(outside, route[-1])):
                why = why or (f"{named}: its removal path does not end beside the ground "
                              "round the structure")
            elif carried_in_trench(route, after, full):
                why = why or (f"{named}: its removers would walk a trench between the parts "
                              "(E608)")
            elif marker is None or route[0] in far:
                found.append((far.get(route[0], 0), k, route, mine))
            else:
                why = why or (f"{named}: its removal path's start is cut off from the "
                              "marker's part, and robots find a start by walking round that "
                              "part")
        if not found:
            return why
        _, k, route, mine = max(found, key=lambda item: (item[0], -item[1]))
        after = perm + standing - mine
        changed = tuple(((x, y), int(after[y, x])) for y, x in np.argwhere(mine > 0).tolist())
        part = f" {len(stages) + 1} of {len(bridged)}" if len(bridged) > 1 else ""
        stages.append(Stage("removal", changed, routes=(route,),
                            label=f"removal of the bridges between the parts{part}"))
        standing = standing - mine
        left.remove(k)
    return stages, standing


def removal_stages(perm: IntArray, temp: IntArray, stairs: list[Stair],
                   corner: tuple[int, int], margin: int = 0,
                   rows: list[list[Site]] | None = None, marker: Site | None = None
                   ) -> list[Stage] | str:
    """One removal stage per staircase, the last placed first: its blocks down to the heights
    it leaves, along paths keeping R0-R3 against those heights (walking, where its feet stand
    on a base, over the base and down the staircases still standing); then the bridges
    ``rows`` (design coordinates, on a grid padded by ``margin``), each along itself; or why
    not."""
    x0, y0 = corner
    standing = temp.copy()
    stages: list[Stage] = []
    outside = ground_outside(perm + temp)
    order = list(reversed(list(enumerate(stairs, start=1))))
    last = None
    if marker is not None:
        # the marker stays until the last stage: the staircase it stands on comes down last
        mx, my = marker[0] + x0, marker[1] + y0
        order.sort(key=lambda item: any(c == (mx, my) for c, _ in item[1].blocks))
        last = next((n for n, st in order if any(c == (mx, my) for c, _ in st.blocks)), None)
    # with bridges, the marker's staircase comes down after them, in the very last stage
    held = next(((n, st) for n, st in order if n == last), None) if rows else None
    found = _removal_order(perm, standing, [item for item in order if item[0] != last]
                           if held else order, (x0, y0), None if held else last, marker,
                           outside)
    if isinstance(found, str):
        return found

    def append(found: list[tuple[int, list[Removal]]]) -> str:
        nonlocal standing
        for number, whole in found:
            taken: list[Removal] = []
            left = standing
            for mine, routes in whole:
                pieces = _found_in_turn(perm, left, mine, routes, marker)
                if pieces is None:
                    return (f"staircase {number}'s removal paths start off the marker's part, "
                            "or cut one another's starts off from it, in the order tried")
                taken += pieces
                left = left - mine
            for k, (mine, routes) in enumerate(taken):
                standing = standing - mine
                after = perm + standing
                changed = tuple(((x, y), int(after[y, x]))
                                for y, x in np.argwhere(mine > 0).tolist())
                part = f", part {k + 1} of {len(taken)}" if len(taken) > 1 else ""
                stages.append(Stage("removal", changed, routes=routes,
                                    label=f"removal of staircase {number}{part}"))
        return ""

    why = append(found)
    if why:
        return why
    if rows:
        bridged = [[(x + margin - x0, y + margin - y0) for x, y in row] for row in rows]
        taken_bridges = _bridge_stages(perm, standing, bridged, rows, outside, marker)
        if isinstance(taken_bridges, str):
            return taken_bridges
        stages += taken_bridges[0]
        standing = taken_bridges[1]
    if held is not None:
        number, stair = held
        taken = take_down(perm, standing, [(x - x0, y - y0) for (x, y), _ in stair.blocks],
                          [(x - x0, y - y0) for x, y in stair.route], keep=marker,
                          outside=outside)
        if isinstance(taken, str):
            return f"staircase {number} (the marker's, after the bridges): {taken}"
        why = append([(number, taken)])
        if why:
            return why
    return stages


Removal = tuple[IntArray, tuple[tuple[Site, ...], ...]]
#: Staircases taken down (each a try at an order) before the search for an order gives up.
REMOVAL_TRIES = 60


def _removal_order(perm: IntArray, standing: IntArray, order: list[tuple[int, Stair]],
                   corner: tuple[int, int], last: int | None = None,
                   marker: Site | None = None, outside: npt.NDArray[np.bool_] | None = None
                   ) -> list[tuple[int, list[Removal]]] | str:
    """An order in which every staircase comes down while the ones after it still stand:
    ``order`` first where it works, else the search tries the others (a way out across from
    the marker may be needed by the removers of another staircase); staircase ``last`` (the
    one ``marker`` stands on) always last, its block under the marker in its last stage; or
    why not."""
    x0, y0 = corner
    tries = [0]
    first_failure = [""]
    cache: dict[tuple[int, ...], list[Removal] | str] = {}

    def down(number: int, stair: Stair, left: IntArray, gone: tuple[int, ...]
             ) -> list[Removal] | str:
        key = (number, *sorted(gone))
        if key not in cache:
            tries[0] += 1
            cells = [(x - x0, y - y0) for (x, y), _ in stair.blocks]
            lanes = [(x - x0, y - y0) for x, y in stair.route]
            cache[key] = take_down(perm, left, cells, lanes,
                                   keep=marker if number == last else None, outside=outside)
        return cache[key]

    def search(left: IntArray, rest: list[tuple[int, Stair]], gone: tuple[int, ...]
               ) -> list[tuple[int, list[Removal]]] | None:
        if not rest:
            return []
        for pick, (number, stair) in enumerate(rest):
            if tries[0] >= REMOVAL_TRIES:
                return None
            if number == last and len(rest) > 1:
                continue
            taken = down(number, stair, left, gone)
            if isinstance(taken, str):
                first_failure[0] = first_failure[0] or f"staircase {number}: {taken}"
                continue
            after = left.copy()
            for mine, _ in taken:
                after = after - mine
            tail = search(after, rest[:pick] + rest[pick + 1:], (*gone, number))
            if tail is not None:
                return [(number, taken), *tail]
        return None

    found = search(standing, order, ())
    if found is None:
        return first_failure[0] or "no order of the staircases comes down within the tries"
    return found


def take_down(perm: IntArray, standing: IntArray, cells: list[Site], lanes: list[Site],
              keep: Site | None = None, outside: npt.NDArray[np.bool_] | None = None
              ) -> list[Removal] | str:
    """The temporary blocks of one staircase (``cells``, walked by ``lanes``) taken away, in
    one removal stage or two: each as (blocks taken per cell, removal paths). In one where a
    path keeps R0-R3 over them all; else the lanes cut in two, the far part first while the
    near part still stands (a lane that climbs from the ground onto a base breaks R3 when
    walked up, the rising permanent heights under its blocks), or why not. ``keep``: the
    marker's cell, whose block goes only in the last stage (the marker stays in sight until
    then); layer by layer it does, the last layer taking every block left. ``outside``: the
    ground beside the plan's whole footprint, where robots walk round it (docs/simulation.md):
    every removal path starts and ends beside it."""

    def doors(route: tuple[Site, ...]) -> bool:
        return outside is None or (beside_outside(outside, route[0])
                                   and beside_outside(outside, route[-1]))

    def all_of(part: list[Site], left: IntArray) -> IntArray:
        mine = np.zeros_like(left)
        for x, y in part:
            mine[y, x] = left[y, x]
        return mine

    def stage(mine: IntArray, left: IntArray, route_cells: list[Site]) -> Removal | None:
        """Blocks ``mine`` taken with ``left`` standing, along ``route_cells`` if given."""
        low, high = perm + left - mine, perm + left
        structure = Structure(heights=low, temporary=mine)
        route = removal_route(structure, route_cells) if route_cells else None
        # removers never walk a site that lies in a trench meanwhile (E608)
        if route is not None and doors(route) and not carried_in_trench(route, low, high):
            return mine, (route,)
        found = search_routes(structure, None)
        if found.routes is None or any(carried_in_trench(r.sites, low, high) or not doors(r.sites)
                                       for r in found.routes):
            return None
        routes = tuple(r.sites for r in found.routes)
        # one path per group of blocks, each found on its own: the paths of one stage share
        # no site (R0 across a stage's paths, the verifier's E614)
        if len({c for r in routes for c in r}) != sum(len(r) for r in routes):
            return None
        return mine, routes

    whole = stage(all_of(cells, standing), standing, lanes)
    if whole is not None:
        return [whole]
    on_lanes = set(lanes)
    if set(cells) <= on_lanes:
        for order in (lanes, lanes[::-1]):
            for k in range(1, len(order)):
                far, near = order[k:], order[:k]
                if keep in far:
                    continue
                first = stage(all_of(far, standing), standing, far)
                if first is None:
                    continue
                second = stage(all_of(near, standing - first[0]), standing - first[0], near)
                if second is not None:
                    return [first, second]
    layered = _by_layers(perm, standing, cells, lanes, stage)
    if layered is not None:
        return layered
    return (f"no removal path over its {len(cells)} sites keeps R0-R3 and out of trenches, "
            "in one stage, two, or layer by layer from the top")


def ground_outside(full: IntArray) -> npt.NDArray[np.bool_]:
    """The empty cells of ``full`` (the plan's whole footprint: every block that ever stands)
    joined to the grid's edge through empty cells: the ground robots walk round the structure
    on."""
    return Structure(heights=full).outside[1:-1, 1:-1]


def beside_outside(outside: npt.NDArray[np.bool_], site: Site) -> bool:
    depth, width = outside.shape
    x, y = site
    return any(not (0 <= x + dx < width and 0 <= y + dy < depth) or bool(outside[y + dy, x + dx])
               for dx, dy in OFFSETS)


def _by_layers(perm: IntArray, standing: IntArray, cells: list[Site], lanes: list[Site],
               stage: Callable[[IntArray, IntArray, list[Site]], Removal | None]
               ) -> list[Removal] | None:
    """The staircase taken down from the top in as few stages as the rules allow: each stage
    takes every temporary block above a height ``T`` (the lowest ``T`` for which a path keeps
    R0-R3 against the heights it leaves), so that lanes standing on rising ground (a spire's
    lanes down a pyramid's sides) come down a layer at a time, later layers walked from the
    permanent side; or None."""
    left = standing.copy()
    out: list[Removal] = []
    mask = np.zeros(perm.shape, dtype=bool)
    for x, y in cells:
        mask[y, x] = True
    while (left[mask] > 0).any():
        full = perm + left
        top = int(full[mask & (left > 0)].max())
        taken = None
        for level in range(0, top):
            capped = np.where(mask, np.maximum(perm, np.minimum(full, level)), full)
            part_left = capped - perm
            drop = left - part_left
            part = [(x, y) for x, y in cells if drop[y, x] > 0]
            if not part:
                continue
            order = [c for c in lanes if c in set(part)]
            pos = [lanes.index(c) for c in order]
            contiguous = len(order) == len(part) and pos == list(range(pos[0], pos[-1] + 1))
            found = stage(drop, left, order if contiguous else [])
            if found is not None:
                taken = found
                break
        if taken is None:
            return None
        out.append(taken)
        left = left - taken[0]
    return out


def removal_route(structure: Structure, lanes: list[Site]) -> tuple[Site, ...] | None:
    """Up one lane and down the other, walked to from the ground and back over sites without
    temporary blocks (a base, and the staircases that still stand), keeping R0-R3; or None.

    The ways to and from the lanes are shortest paths that do not cross each other, found one
    after the other in both orders, and the lanes are tried either way round.
    """
    from collections import deque

    from termesc.search.scaffold.removal import _p

    ends = {s for s in structure.outer_perimeter if structure.height(s) <= 1}

    def ok(a: Site, b: Site) -> bool:
        return (abs(structure.height(a) - structure.height(b)) <= 1
                and abs(_p(structure, a) - _p(structure, b)) <= 1)

    def walk(starts: list[Site], goals: set[Site], banned: set[Site], towards: bool
             ) -> list[Site] | None:
        """A shortest way from ``starts`` to ``goals`` over sites with no temporary block;
        ``towards``: walked from the goal to the start (the way in)."""
        came: dict[Site, Site] = {s: s for s in starts if s not in banned}
        queue = deque(came)
        while queue:
            c = queue.popleft()
            if c in goals:
                path = [c]
                while came[path[-1]] != path[-1]:
                    path.append(came[path[-1]])
                return path if towards else path[::-1]
            for n in structure.neighbours(c):
                if (n not in came and n not in banned and structure.temporary is not None
                        and structure.temporary[n[1], n[0]] == 0
                        and (ok(n, c) if towards else ok(c, n))):
                    came[n] = c
                    queue.append(n)
        return None

    for order in (lanes, lanes[::-1]):
        if first_problem(structure, order) is None:
            return tuple(order)
        head, tail = order[0], order[-1]
        lane_set = set(order)
        into = [n for n in structure.neighbours(head) if n not in lane_set and ok(n, head)]
        out = [n for n in structure.neighbours(tail) if n not in lane_set and ok(tail, n)]
        for in_first in (True, False):
            # a lane that ends beside the ground needs no way to or from it
            way_in: list[Site] | None = [] if head in ends else None
            way_out: list[Site] | None = [] if tail in ends else None
            if in_first:
                if way_in is None:
                    way_in = walk(into, ends, lane_set, True)
                if way_out is None and way_in is not None:
                    way_out = walk(out, ends, lane_set | set(way_in), False)
            else:
                if way_out is None:
                    way_out = walk(out, ends, lane_set, False)
                if way_in is None and way_out is not None:
                    way_in = walk(into, ends, lane_set | set(way_out), True)
            if way_in is None or way_out is None:
                continue
            route = [*way_in, *order, *way_out]
            if len(set(route)) == len(route) and first_problem(structure, route) is None:
                return tuple(route)
    return None


def lower_bound(structure: Structure) -> tuple[int, list[int]]:
    """A lower bound on the temporary blocks any plan needs for reach, and each part's bound.

    A part out of reach (:func:`~termesc.search.scaffold.placement.reach`) whose lowest edge
    site stands at ``H`` is entered and left by one route: at the moment its last top block goes
    on, two ways that share no cell climb to two of its neighbours at ``H - 1``, each falling by
    at most one block per cell away from it. The ``i``-th cell of a way is within ``i`` steps
    of the part, so it stands on permanent blocks no higher than ``M_i``, the highest permanent
    height within ``i`` steps (outside the part): it carries at least ``H - i - M_i`` temporary
    blocks. So the part needs ``2 * sum_i max(0, H - i - M_i)`` (``H(H - 1)`` on bare ground,
    the bound of docs/staircases.md). Two parts' bounds add up when their blocks cannot be the
    same: their reaches (``H - M_1 - 1`` cells) are farther apart than their sum, or the heights
    their counted blocks stand at (``M_1 + 1`` to ``H - 1``) do not overlap. Parts are taken
    tallest bound first (docs/helped.md).
    """
    from termesc.search.scaffold.placement import reach

    p = np.asarray(structure.heights, dtype=np.int64)
    found = reach(Structure(heights=p))
    depth, width = p.shape
    each: list[int] = []
    shapes: list[tuple[tuple[Site, ...], int, int]] = []  # sites, M_1, H
    for part in found.parts:
        h = part.height
        members = set(part.sites)
        dist = {s: 0 for s in part.sites}
        frontier = list(part.sites)
        highest = 0
        bound = 0
        top = 0
        for i in range(1, h):
            ring = []
            for x, y in frontier:
                for dx, dy in ((1, 0), (-1, 0), (0, 1), (0, -1)):
                    n = (x + dx, y + dy)
                    if n not in dist:
                        dist[n] = i
                        ring.append(n)
            frontier = ring
            for x, y in ring:
                if (x, y) not in members and 0 <= x < width and 0 <= y < depth:
                    highest = max(highest, int(p[y, x]))
            if i == 1:
                top = highest
            bound += 2 * max(0, h - i - highest)
        each.append(bound)
        shapes.append((part.sites, top, h))
    taken: list[int] = []
    total = 0
    for k in sorted(range(len(each)), key=lambda k: -each[k]):
        if each[k] == 0:
            continue
        sites, top, h = shapes[k]
        if all(_gap(sites, shapes[j][0]) > (h - top - 1) + (shapes[j][2] - shapes[j][1] - 1)
               or top + 1 > shapes[j][2] - 1 or shapes[j][1] + 1 > h - 1 for j in taken):
            taken.append(k)
            total += each[k]
    return total, each


def _gap(a: tuple[Site, ...], b: tuple[Site, ...]) -> int:
    """The fewest steps between a site of ``a`` and a site of ``b``."""
    xa = np.asarray(a)
    xb = np.asarray(b)
    d = np.abs(xa[:, None, :] - xb[None, :, :]).sum(axis=2)
    return int(d.min())


def _with_pads(plan: ReachPlan) -> tuple[ReachPlan, Sweep | None]:
    """``plan`` with pads one high where its second level has no order without them
    (:mod:`termesc.search.stages.outlets`), each a staircase of one block, and the sweep they
    were placed for; else ``plan`` as it is and None."""
    from termesc.search.stages.outlets import level_two_pads, upper_outlets

    full = plan.permanent + plan.temporary
    # no pad behind a trench, where its remover could not leave (as for staircases)
    behind = behind_trenches(full)
    pads, sweep = level_two_pads(full, behind)
    temp = plan.temporary.copy()
    stairs = list(plan.stairs)
    for x, y in pads:
        full[y, x] = temp[y, x] = 1
        beside = next((x + dx, y + dy) for dx, dy in OFFSETS
                      if 0 <= y + dy < full.shape[0] and 0 <= x + dx < full.shape[1]
                      and full[y + dy, x + dx] >= 2)
        stairs.append(Stair((((x, y), 1),), (beside,), ((x, y),), is_pad=True))
    padded = replace(plan, temporary=temp, stairs=tuple(stairs))
    # the levels above the second: outlet staircases where a level has no order without them
    upper = upper_outlets(full, behind | _doors(padded))
    if not isinstance(upper, str):
        padded = _with_stairs(padded, upper[1])
    if len(padded.stairs) == len(plan.stairs):
        return plan, None
    return padded, sweep


def _with_stairs(plan: ReachPlan, outlets: list[Outlet]) -> ReachPlan:
    """``plan`` with ``outlets`` standing too, each a staircase (a way down, not in)."""
    temp = plan.temporary.copy()
    for outlet in outlets:
        for (x, y), h in outlet.blocks:
            temp[y, x] = h
    return replace(plan, temporary=temp, stairs=(*plan.stairs, *(
        Stair(o.blocks, (o.site,), o.route, is_pad=True) for o in outlets)))


def _doors(plan: ReachPlan) -> set[Site]:
    """The cells beside where the staircases' removal paths may start and end (R1: at height
    1 or less, on a staircase or a permanent site beside one): robots step on and off there
    from the ground, so no outlet staircase may stand on them (the simulator's ground is the
    ring round the whole plan, at every stage: docs/simulation.md)."""
    full = plan.permanent + plan.temporary
    depth, width = full.shape
    cells = {c for st in plan.stairs for c, _ in st.blocks}
    near = cells | {(x + dx, y + dy) for x, y in cells for dx, dy in OFFSETS}
    ends = {(x, y) for x, y in near
            if 0 <= x < width and 0 <= y < depth and int(full[y, x]) == 1
            and ((x, y) in cells or int(plan.permanent[y, x]) >= 1)}
    return {(x + dx, y + dy) for x, y in ends for dx, dy in OFFSETS}


#: How a helped attempt that found no staircases for reach begins its reason.
NO_STAIRCASES = "no staircases found"
#: Rounds of outlet staircases added where the level planner found sites no order serves.
OUTLET_ROUNDS = 3


def _with_outlets(plan: ReachPlan, stuck: Stuck, corner: tuple[int, int]) -> ReachPlan | None:
    """``plan`` with outlet staircases that give the stuck sites (plan coordinates, the
    cropped grid's ``corner`` in the padded one) their ways down
    (:func:`~termesc.search.stages.outlets.stuck_outlets`), or None where none do."""
    from termesc.search.stages.outlets import stuck_outlets

    def padded(c: Site) -> Site:
        return (c[0] + corner[0], c[1] + corner[1])

    full = plan.permanent + plan.temporary
    found = stuck_outlets(full, behind_trenches(full) | _doors(plan), stuck.level,
                          {padded(c) for c in stuck.sites}, [padded(c) for c in stuck.first])
    if isinstance(found, str) or not found:
        return None
    return _with_stairs(plan, found)


#: How many times the time the helped planner took to a plan with outlets the plan without
#: them may take (it fails slowly where it fails: every marker and flow, then entries
#: elsewhere): parts with gaps needs about twice, cliff face's outlet plan takes half a second.
CHEAPER_SHARE = 3.0
#: The tries with lanes that turn get as long as the plan found before them took (at least
#: FLOOR_S): on the random designs three times as long made compiling 37 s slower in all (one
#: of them 8.3 -> 25.9 s), for the same plans.
TURNED_SHARE = 1.0


def _better(new: tuple[Any, ...], old: tuple[Any, ...] | None) -> bool:
    """Whether plan ``new`` beats ``old``: sensed over the barrier, then fewer temporary
    blocks."""
    return old is None or (old[6] and not new[6]) or (
        bool(old[6]) == bool(new[6]) and new[2].sum() < old[2].sum())


def _plan_with(structure: Structure, extra: IntArray, rows: list[list[Site]],
               options: CompileOptions, deadline: float, far_exit: bool,
               outlets: bool = True, turns: bool = False, cheapest: bool = False,
               fewer_than: int | None = None) -> tuple[Any, ...] | str:
    """Staircases, build stages and removal stages, or why not; the last item of a plan found
    says whether it has outlets. ``outlets``: whether they may be added where a level is
    stuck. ``turns``, ``cheapest``: lanes may turn, and each part's staircases are tried
    fewest blocks first (:func:`~termesc.search.stages.reach.plan_reach`). ``fewer_than``:
    only staircases of fewer blocks than that are built on (:func:`_staircase_blocks`)."""
    from termesc.search.stages import build_stages

    plan = plan_reach(structure, extra=extra, far_exit=far_exit, turns=turns,
                      cheapest=cheapest)
    if isinstance(plan, str):
        return f"{NO_STAIRCASES}: {plan}"
    if fewer_than is not None and _staircase_blocks(plan) >= fewer_than:
        return f"{NO_STAIRCASES}: none with fewer than {fewer_than} temporary blocks"
    plan, sweep = _with_pads(plan)

    def attempt(plan: ReachPlan, stuck: list[Stuck] | None
                ) -> tuple[ReachPlan, IntArray, IntArray, tuple[int, int], tuple[int, int],
                           tuple[list[Stage], Site, str] | str]:
        perm, temp, offset, corner = _crop(plan)
        full = Structure(heights=perm, temporary=temp if temp.any() else None,
                         name=structure.name, source=structure.source)
        left = max(deadline - time.perf_counter(), 1.0)
        # the level planner tries the sweep the pads were placed for first
        prefer = None if sweep is None else (sweep.flow, sweep.parity(
            corner[1] if sweep.flow in ("north", "south") else corner[0]))
        pads = {(x - corner[0], y - corner[1]) for st in plan.stairs if st.is_pad
                for (x, y), _ in st.blocks}
        return plan, perm, temp, offset, corner, build_stages(
            full, replace(options, time_limit_s=left), prefer=prefer, not_markers=pads,
            stuck=stuck)

    def finish(outcome: tuple[Any, ...]) -> tuple[Any, ...] | str:
        plan, perm, temp, offset, corner, built = outcome
        if isinstance(built, str):
            return (f"no staged build of the design with its {int(temp.sum())} temporary "
                    f"blocks: {built}")
        stages, marker, note = built
        removals = removal_stages(perm, temp, list(plan.stairs), corner, plan.margin, rows,
                                  marker)
        if isinstance(removals, str):
            return f"the staircases cannot be taken down in stages: {removals}"
        return plan, perm, temp, offset, stages, marker, note, removals, plan is not first

    first = plan
    if not outlets:
        return finish(attempt(plan, None))
    # where the sensed planner finds a level with sites no order serves, outlet staircases
    # beside them, and again; kept only where they give a plan for the sensed hand-over (or
    # the plan without them has none at all)
    now = plan
    outcome = None
    for _ in range(OUTLET_ROUNDS):
        stuck: list[Stuck] = []
        tried = attempt(now, stuck)
        if not stuck:
            outcome = tried
            break
        more = _with_outlets(now, stuck[0], tried[4])
        if more is None or time.perf_counter() > deadline:
            break
        now = more
    if outcome is None and now is not plan and time.perf_counter() < deadline:
        outcome = attempt(now, None)
    if outcome is None:
        done: tuple[Any, ...] | str = "no staged build of the design: time limit"
    else:
        done = finish(outcome)
        if now is plan:
            return done
    if (isinstance(done, str) or done[6]) and time.perf_counter() < deadline:
        # no sensed plan with the outlets: the plan without them (every marker, then the
        # barrier), kept where it has one, or where the outlets gave none at all
        fallback = finish(attempt(plan, None))
        if not isinstance(fallback, str) or isinstance(done, str):
            return fallback
    return done


def _second_hopeless(first: tuple[Any, ...] | str, far_exit: bool, fill_follows: bool
                     ) -> bool:
    """Whether the second attempt of :func:`compile_helped` is not worth its time after the
    first one failed with ``first``:

    - the first without the way out across from the marker, and no order found staircases:
      the second runs the same staircase search before it adds the way out, and fails the
      same (exact);
    - the first with the way out, failed in its stages or their removal (or ran out of its
      half of the time there), and fill and carve follows (``fill_follows``): the second
      comes from the same staircase search with one way out fewer where the first order
      served had one. A choice: on the designs of
      docs/helped-benchmark.md and docs/random-designs.md it never found a plan there within
      the default limit, and its time (up to half) lets fill and carve finish
      (cylinder.stl; docs/helped.md, Limits, "Time")."""
    if not isinstance(first, str):
        return False
    if far_exit:
        return fill_follows and not first.startswith(NO_STAIRCASES)
    return first.startswith(NO_STAIRCASES)


#: The least time an optional search (a second attempt after a plan was found, the plan
#: without outlets) gets, however quick the search before it was: a cap of a multiple of a
#: fraction of a second cut them short on a loaded machine.
FLOOR_S = 3.0
#: The least time left for the optional second attempt (a cheaper plan than one found): its
#: staged build gets at least a second and its removal search its own limit.
OPTIONAL_MIN_S = 3.0


def _staircase_blocks(plan: ReachPlan) -> int:
    """The blocks of a plan's staircases for reach, without its pads and outlets."""
    return sum(st.count for st in plan.stairs if not st.is_pad)


def _turned_if_cheaper(structure: Structure, extra: IntArray, rows: list[list[Site]],
                       options: CompileOptions, start: float, deadline: float,
                       found: tuple[Any, ...], far_exit: bool) -> tuple[Any, ...]:
    """The plan with lanes that turn to keep to higher ground (a spire's up a stepped
    pyramid), where it has fewer temporary blocks than ``found``, else ``found``. Tried after
    the plan with straight lanes, not first: cheaper lanes take ground that other parts'
    staircases need (a sample cottage then finds no staged build and goes to fill and carve),
    and only where their staircases alone are cheaper than ``found``. Each part's
    staircases in the usual order, then fewest blocks first (a tower between two others gets
    the cheap lanes that turn off its gap only so); without outlets first (they are what the
    cheaper lanes save on), then with them; all in at most TURNED_SHARE times the time spent
    so far, and at most half the time left (a try may overrun its time a little, and the
    plan in hand must not be lost to the cut at the end of the helped planner's share). A
    plan found so replaces ``found`` only once the verifier accepts it: a lane that zig-zags
    over a base can give two removal paths of one stage the same cell beside it (a random
    tower, which compiled with straight lanes, was refused)."""
    now_s = time.perf_counter()
    until = min(now_s + (deadline - now_s) / 2,
                now_s + max(TURNED_SHARE * (now_s - start), FLOOR_S))
    for cheapest in (False, True):
        for outlets in (False, True):
            if time.perf_counter() >= until:
                return found
            turned = _plan_with(structure, extra, rows, options, until, far_exit,
                                outlets=outlets, turns=True, cheapest=cheapest,
                                fewer_than=_staircase_blocks(found[0]))
            if not isinstance(turned, str):
                if (_better(turned, found) and time.perf_counter() < until
                        and _verified(structure, options, turned, start)):
                    found = turned
                break
            if turned.startswith(NO_STAIRCASES):
                break
    return found


def _verified(structure: Structure, options: CompileOptions, found: tuple[Any, ...],
              start: float) -> bool:
    """Whether the verifier accepts the staged plan ``found`` (as compile writes it)."""
    from termesc.errors import TermescError
    from termesc.search import verify_staged_result

    _, perm, temp, offset, stages, marker, note, removals, _ = found
    trial = staged_result(structure, options, {"lower_bound": 0}, perm, temp, offset, stages,
                          removals, marker, note, start, "staircases and stages")
    try:
        verify_staged_result(trial.staged, options)
    except TermescError:
        return False
    return True


def compile_helped(structure: Structure, options: CompileOptions, *,
                   fill_follows: bool = False) -> CompileResult:
    """A staged plan with staircases for reach (see the module docstring), or why none.
    ``fill_follows``: fill and carve is tried where this finds nothing."""
    from termesc.search.options import CompileResult

    start = time.perf_counter()
    deadline = start + options.time_limit_s
    bound, each = lower_bound(structure)
    stats: dict[str, Any] = {"help": "staircases and stages", "lower_bound": bound,
                             "part_bounds": each}
    from termesc.search.stages.join import bridges

    extra, rows = bridges(structure)
    # without a way out across from the marker first (it costs blocks), then with one where
    # that failed or needed the barrier
    found: tuple[Any, ...] | None = None
    found_far = False
    why = ""
    # a design with no height-1 site of its own is entered over a pad, and a plateau entered
    # there needs a way out far from it: the way out first then
    order = (True, False) if not structure.entry_candidates else (False, True)
    for k, far_exit in enumerate(order):
        # the first attempt gets half the time, the second what is left; a second attempt
        # after a plan without the barrier only looks for a cheaper one (a tower on bare
        # ground needs no way out of its own), in at most twice the first one's time
        begun = time.perf_counter()
        part = deadline if k else start + (deadline - start) / 2
        if k and found is not None and not found[6]:
            if far_exit or deadline - begun < OPTIONAL_MIN_S:
                break
            part = min(deadline, begun + max(2 * (begun - start), FLOOR_S))
        attempt = _plan_with(structure, extra, rows, options, part, far_exit)
        if isinstance(attempt, str):
            # the reason of the attempt that got further: a staged build that failed over
            # no staircases at all
            if not why or (why.startswith(NO_STAIRCASES)
                           and not attempt.startswith(NO_STAIRCASES)):
                why = attempt
        elif _better(attempt, found):
            found, found_far = attempt, far_exit
        if time.perf_counter() > deadline or (
                found is None and _second_hopeless(attempt, far_exit, fill_follows)):
            break
    now_s = time.perf_counter()
    if found is not None and found[8] and not found[6] and now_s < deadline:
        # a sensed plan with outlets: the plan without them may be sensed too (every marker
        # and flow, entries elsewhere, the barrier's layer stages rewritten: none of which a
        # stuck level waits for) and cheaper; looked for in at most CHEAPER_SHARE times the
        # time spent so far
        cheaper = _plan_with(structure, extra, rows, options,
                             min(deadline, now_s + max(CHEAPER_SHARE * (now_s - start),
                                                       FLOOR_S)),
                             found_far, outlets=False)
        if not isinstance(cheaper, str) and not cheaper[6] and _better(cheaper, found):
            found = cheaper
    if found is not None:
        found = _turned_if_cheaper(structure, extra, rows, options, start, deadline, found,
                                   found_far)
    if found is None:
        return CompileResult("gave_up", None, why, "helped", ["staircases", "stages"],
                             time.perf_counter() - start, stats)
    plan, perm, temp, offset, stages, marker, note, removals, _ = found
    stats["staircases"] = len(plan.stairs)
    return staged_result(structure, options, stats, perm, temp, offset, stages, removals,
                         marker, note, start, "staircases and stages")


def staged_result(structure: Structure, options: CompileOptions, stats: dict[str, Any],
                  perm: IntArray, temp: IntArray, offset: tuple[int, int], stages: list[Stage],
                  removals: list[Stage], marker: Site, note: str, start: float, help_name: str
                  ) -> CompileResult:
    """The found result of a plan with temporary blocks: its switches (sensed where the
    robots can run it so, else the barrier, ``note`` saying why), document and statistics
    (``stats`` holds the lower bound already)."""
    from termesc.plans.structpath import CompilerInfo
    from termesc.search.options import CompileResult
    from termesc.search.stages.switches import choose_switches, entries_found, marker_only

    every = [*stages, *removals]
    first = marker_only(perm, marker)
    handover = Handover()
    if options.handover == "sensed":
        chosen = choose_switches(first, every)
        lost = entries_found(first, every)
        if chosen.switches is not None and not note and not lost:
            handover = Handover("sensed", chosen.switches)
        else:
            note = note or lost or chosen.reason
    design = Structure(heights=perm, name=structure.name, description=structure.description,
                       source=structure.source)
    seconds = time.perf_counter() - start
    info = CompilerInfo("helped", seconds, options.seed,
                        {"help": help_name, "handover": handover.rule})
    staged = StagedStructpath(design, tuple(every), info, handover, offset=offset)
    placed = int(temp.sum())
    bound = int(stats["lower_bound"])
    stats.update({"help": help_name, "temporary_blocks": placed, "gap": placed - bound,
                  "ratio": round(placed / bound, 3) if bound else None,
                  "stages": len(every), "build_stages": sum(s.is_build for s in every),
                  "removal_stages": sum(not s.is_build for s in every),
                  "handover": handover.rule, "sweeps": handover.switches.count("sweep"),
                  "entries_away": sum(1 for s in every if s.is_build and s.entry != marker),
                  "grid": [design.width, design.depth], "offset": list(offset),
                  "marker": list(marker)})
    if note:
        stats["handover_note"] = note
    result = CompileResult("found", None, "", "helped", ["staircases", "stages"], seconds,
                           stats)
    result.staged = staged
    return result
