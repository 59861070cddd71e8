"""Pads one block high that give the second level of a plateau its ways down.

At level ``k`` a robot puts a block on a site X as it steps from X to a neighbour at X's height
(docs/robot-model.md, the attachment rule), so when X is raised some neighbour must still be at
``k - 1``: a site of the level not raised yet, or a site outside it at ``k - 1``. And no block
goes between two neighbours on opposite sides that are already raised (the no-sandwich rule).
On a plateau whose outline is a staircase (a diamond, a disc, the footprint of most meshes) no
order of its second level keeps both: the last site raised in a row that is wider than the
rows beyond it has its two row neighbours raised, or no neighbour left at ``k - 1`` (an
exhaustive search finds no order for the diamond of 13 sites with one way down anywhere round
it, and CP-SAT none for the diamonds of 25, 41 and 61 sites with one way down at a tip or
beside one). A pad, one temporary block on the ground beside the plateau, is a
neighbour at height 1 through the second level: robots step onto it and off it to the ground.
A few pads suffice (CP-SAT finds 2 the fewest for the diamonds of 13 and 25 sites, 3 for 41
and 61, 4 for 85). Here they are chosen for a boustrophedon, which never makes a sandwich (of a
site's row neighbours the one behind it is raised, the one ahead not; of its column neighbours
the same): where the last site of a row has no neighbour left at ``k - 1``, a pad goes on the
ground beside it. Of the eight sweeps (by rows or columns, from either side, the first line
either way) the one needing the fewest pads is kept; none are placed where one needs none.

This is a necessary condition the level planner (:mod:`termesc.search.stages.layer` and
:mod:`termesc.search.stages.runs`) still has to meet with routes; the plan is verified as
always.
"""

from __future__ import annotations

from collections.abc import Collection, Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from termesc.search.stages.walkway import axes, neighbours
from termesc.structure import OFFSETS, Site, Structure

IntArray = npt.NDArray[np.int64]

#: Levels of more sites than this are left as they are (eight sweeps of the level each).
MAX_SITES = 20_000


@dataclass(frozen=True)
class Sweep:
    """A boustrophedon of a level in the run planner's terms
    (:class:`~termesc.search.stages.runs.RunPlanner`): the flow, the first line (its row or
    column) and whether that line runs towards larger x or y."""

    flow: str
    first_line: int
    forwards: bool

    def parity(self, shift: int) -> int:
        """The run planner's parity for this sweep on a grid whose lines are numbered
        ``shift`` less (line ``n`` runs forwards when ``(n + parity)`` is even)."""
        return (self.first_line - shift + (0 if self.forwards else 1)) % 2


def level_two_pads(full: IntArray, blocked: set[Site]) -> tuple[list[Site], Sweep | None]:
    """Ground cells (outside ``blocked``, reachable from the grid's edge over the ground) on
    which a block one high lets the second level of ``full`` (target heights, temporary
    blocks included) be raised in a boustrophedon: the fewest over the sweeps of
    :func:`_sweeps`; ``[]`` where one needs none, where the level is larger than
    :data:`MAX_SITES`, or where no sweep can be given its ways down."""
    layer = sorted((int(x), int(y)) for y, x in np.argwhere(full >= 2).tolist())
    if not layer or len(layer) > MAX_SITES:
        return [], None
    # empty cells joined to the grid's edge: where a pad can be taken away from the outside
    outside = Structure(heights=full).outside[1:-1, 1:-1]
    outer = {(int(x), int(y)) for y, x in np.argwhere(outside).tolist()}
    best: tuple[list[Site], Sweep] | None = None
    for sweep, order in _sweeps(layer):
        pads = _pads_for(full, order, outer - blocked)
        if pads is not None and (best is None or len(pads) < len(best[0])):
            best = pads, sweep
            if not pads:
                return [], None
    return best if best is not None else ([], None)


def _pads_for(full: IntArray, order: list[Site], free: set[Site]) -> list[Site] | None:
    """The pads that give every site of ``order`` a way down when raised in turn (a neighbour
    of the level not raised yet, or one high outside it): each, where a site has none, on an
    empty neighbour of it in ``free``; None where a site has no such neighbour either, or
    the order puts a block between two raised ones."""
    depth, width = full.shape
    left = set(order)
    raised: set[Site] = set()
    pads: list[Site] = []
    padded: set[Site] = set()

    def one_high(c: Site) -> bool:
        return c in padded or (0 <= c[0] < width and 0 <= c[1] < depth
                               and int(full[c[1], c[0]]) == 1)

    for c in order:
        x, y = c
        left.discard(c)
        if ((x - 1, y) in raised and (x + 1, y) in raised) or (
                (x, y - 1) in raised and (x, y + 1) in raised):
            return None
        around = [(x + dx, y + dy) for dx, dy in OFFSETS]
        if not any(n in left or one_high(n) for n in around):
            spot = next((n for n in around if n in free and n not in padded), None)
            if spot is None:
                return None
            pads.append(spot)
            padded.add(spot)
        raised.add(c)
    return pads


def _sweeps(layer: list[Site]) -> list[tuple[Sweep, list[Site]]]:
    """The level raised line by line, each line the other way from the one before: by rows or
    by columns, from either side, the first line either way (eight orders)."""
    orders = []
    for axis, flows in ((0, ("south", "north")), (1, ("east", "west"))):
        lines: dict[int, list[Site]] = {}
        for c in layer:
            lines.setdefault(c[1 - axis], []).append(c)
        keys = list(range(min(lines), max(lines) + 1))
        for keys_in, flow in ((keys, flows[0]), (keys[::-1], flows[1])):
            for first in (0, 1):
                order: list[Site] = []
                for k, key in enumerate(keys_in):
                    line = sorted(lines.get(key, []), key=lambda c: c[axis])
                    order += line if (k + first) % 2 == 0 else line[::-1]
                orders.append((Sweep(flow, keys_in[0], first == 0), order))
    return orders


#: At most this many outlet staircases per level (a level needing more is left to fail).
UPPER_MAX_PER_LEVEL = 12
#: Stuck sites whose outlet staircase is tried (each a peel of the level) per pick.
UPPER_TRIED = 24


@dataclass(frozen=True)
class Outlet:
    """Two lanes on the ground side by side whose tops stand at ``level - 1`` beside a site of
    that level: a way down for the level (robots step off the site onto a top, down its lane
    to the ground). ``blocks``: temporary blocks per cell; ``route``: up one lane and down the
    other (their removal path)."""

    level: int
    site: Site
    blocks: tuple[tuple[Site, int], ...]
    route: tuple[Site, ...]
    #: the ground cells beyond the lanes' feet, kept empty: robots step on and off there
    clear: tuple[Site, ...] = ()


def upper_outlets(full: IntArray, blocked: set[Site]) -> tuple[IntArray, list[Outlet]] | str:
    """Outlet staircases for the levels above the second of ``full`` (target heights with the
    temporary blocks), where the peel of a level (:func:`~termesc.search.stages.peel.peel`)
    from its ways down leaves sites: the heights with them, and the outlets; or why a level
    has no order even with :data:`UPPER_MAX_PER_LEVEL` of them. Their lanes stand on the
    ground reached from the grid's edge, outside ``blocked`` and every temporary block.

    At level ``k`` a site's ways down are its neighbours at ``k - 1`` once the levels below
    stand: finished sites of height ``k - 1`` and staircase cells. Levels only add ways down
    to the levels above them, so the levels are taken bottom up."""
    heights = full.copy()
    free = _free(full, blocked)
    added: list[Outlet] = []
    for k in range(3, int(full.max()) + 1):
        layer = {(int(x), int(y)) for y, x in np.argwhere(heights >= k).tolist()}
        found = _cover(layer, _ways_down(heights, layer, layer, k), k, free)
        if isinstance(found, str):
            return found
        for outlet in found:
            for (x, y), h in outlet.blocks:
                heights[y, x] = h
        added += found
    return heights, added


def stuck_outlets(full: IntArray, blocked: set[Site], level: int, left: Collection[Site],
                  first: Sequence[Site] = ()) -> list[Outlet] | str:
    """Outlet staircases for sites of ``level`` that the level planner found no order for
    (``left``: what its peel, taking only sites whose stage has a route, could not take): the
    rest of the level counts as taken, and outlets go where the peel of ``left`` from there
    and from its ways down gets stuck, or, where it gets stuck nowhere (the routes were in the
    way), one beside them (beside a site of ``first`` where one fits: sites robots reach that
    a way down of their own would let them raise); or why none do."""
    layer = {(int(x), int(y)) for y, x in np.argwhere(full >= level).tolist()}
    rest = set(left)
    free = _free(full, blocked)
    found = _cover(rest, (layer - rest) | _ways_down(full, rest, layer, level), level, free)
    if found == []:
        # an order exists but no route serves it: robots there have no way to the ground
        # that the way in does not cross; one outlet beside the sites gives them one
        for site in [*first, *_stuck_corners(rest, layer)]:
            for outlet in _outlets_at(site, level, free):
                return [outlet]
        return f"level {level}: no staircase on the ground beside its {len(rest)} sites"
    return found


def _free(full: IntArray, blocked: set[Site]) -> set[Site]:
    """Ground cells joined to the grid's edge, outside ``blocked``: where lanes may stand."""
    outside = Structure(heights=full).outside[1:-1, 1:-1]
    return {(int(x), int(y)) for y, x in np.argwhere(outside).tolist()} - blocked


def _cover(layer: set[Site], ways: set[Site], k: int, free: set[Site]) -> list[Outlet] | str:
    """Outlets (taken from ``free``) until the peel of ``layer`` from ``ways`` and their tops
    takes all of it: each time the one at a stuck site that leaves the fewest sites."""
    from termesc.search.stages.peel import peel

    added: list[Outlet] = []
    seeds = set(ways)
    for _ in range(UPPER_MAX_PER_LEVEL + 1):
        _, left = peel(layer, seeds)
        if not left:
            return added
        if len(added) >= UPPER_MAX_PER_LEVEL:
            return f"level {k}: more than {UPPER_MAX_PER_LEVEL} ways down needed"
        best: tuple[int, Outlet] | None = None
        for site in _stuck_corners(left, layer)[:UPPER_TRIED]:
            for outlet in _outlets_at(site, k, free):
                tops = {c for c, h in outlet.blocks if h == k - 1}
                _, rest = peel(layer, seeds | tops)
                if best is None or len(rest) < best[0]:
                    best = (len(rest), outlet)
            if best is not None and best[0] == 0:
                break
        if best is None or best[0] >= len(left):
            c = min(left, key=lambda s: (s[1], s[0]))
            return (f"level {k}: {len(left)} sites (from ({c[0]},{c[1]})) have no order of "
                    f"raising, and no staircase on the ground gives them a way down")
        outlet = best[1]
        free.difference_update(outlet.clear)
        for c, h in outlet.blocks:
            free.discard(c)
            if h == k - 1:
                seeds.add(c)
        added.append(outlet)
    return added


def _ways_down(heights: IntArray, cells: set[Site], layer: set[Site], k: int) -> set[Site]:
    """The cells off ``layer`` beside ``cells`` standing at ``k - 1``: ways down at level k."""
    depth, width = heights.shape
    return {n for c in cells for n in neighbours(c) if n not in layer
            and 0 <= n[0] < width and 0 <= n[1] < depth and int(heights[n[1], n[0]]) == k - 1}


def _stuck_corners(left: set[Site], layer: set[Site]) -> list[Site]:
    """Sites left by a peel that a way down of their own would let it take: on neither axis
    between two sites still left, with a neighbour off the level; row-major order."""
    out = []
    for c in sorted(left, key=lambda s: (s[1], s[0])):
        if any(a in left and b in left for a, b in axes(c)):
            continue
        if any(n not in layer for n in neighbours(c)):
            out.append(c)
    return out


def _outlets_at(site: Site, k: int, free: set[Site]) -> list[Outlet]:
    """Two lanes of ``k - 1`` cells on free ground, falling by one a cell away from ``site``,
    the first lane's top beside it and the second beside the first, with free ground beyond
    both feet: one pair per direction and side."""
    found = []
    x, y = site
    for d in OFFSETS:
        top = (x + d[0], y + d[1])
        for side in ((d[1], d[0]), (-d[1], -d[0])):
            lane_a = [(top[0] + i * d[0], top[1] + i * d[1]) for i in range(k - 1)]
            lane_b = [(c[0] + side[0], c[1] + side[1]) for c in lane_a]
            clear = tuple((c[0] + d[0], c[1] + d[1]) for c in (lane_a[-1], lane_b[-1]))
            if not all(c in free for c in (*lane_a, *lane_b, *clear)):
                continue
            blocks = tuple((c, k - 1 - i) for lane in (lane_a, lane_b)
                           for i, c in enumerate(lane))
            route = (*reversed(lane_b), *lane_a)
            found.append(Outlet(k, site, blocks, route, clear))
    return found
