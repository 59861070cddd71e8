"""Staircases for reach, for plans built in stages.

A site robots cannot walk to over the permanent structure (a tower, a plateau with cliffs all
round, a tower on such a plateau) needs temporary blocks: a staircase whose two lane tops stand
beside it one block below it (:mod:`termesc.search.scaffold.placement`). A single build path
over the structure and its staircases, as ``--staircase auto`` asks, often does not exist
(several towers, a tower on a base); built level by level in stages, it does not have to. Here
the parts out of reach get their staircases one after another, each on ground or on permanent
blocks robots can already walk to, lower parts first (a base first, so that a tower's lanes can
stand on it) and then, for the order that does not work, taller first (one staircase may bring
several parts within reach), and last the part with the fewest staircases left to it first (a
part in a notch, whose only lanes another part's staircase would take). A part of a single site
gets two lanes that meet it from two sides, joined at their tops by a corner cell, so that their
removal path can cross from one to the other.

Their removal is planned afterwards, staircase by staircase
(:func:`termesc.search.stages.helped.removal_stages`).
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from termesc.search.scaffold.placement import (
    Grid,
    Part,
    Staircase,
    candidates,
    reach,
    walkable_links,
    walkable_reach,
)
from termesc.structure import OFFSETS, Site, Structure, site_groups

IntArray = npt.NDArray[np.int64]
#: Candidates tried for one part before the next order of parts is tried.
TRIED_PER_PART = 60
#: The order in which parts get their staircases when the lowest-first and tallest-first
#: orders fail: the part with the fewest staircases left to it first.
FEWEST_WAYS = "fewest ways first"
#: The last order: parts as the build meets them, level by level (:func:`level_parts`).
BY_LEVEL = "level by level"
ORDERS = ("lowest first", "tallest first", FEWEST_WAYS, BY_LEVEL)


@dataclass(frozen=True)
class Stair:
    """Temporary blocks standing for reach: height above the permanent one per cell (padded
    grid), and the parts of the design (sites in the padded grid) they bring within reach."""

    blocks: tuple[tuple[Site, int], ...]
    serves: tuple[Site, ...]
    #: up one lane and down the other: the removal path when it keeps R0-R3
    route: tuple[Site, ...] = ()
    #: a pad for a level's ways down (:mod:`termesc.search.stages.outlets`), not a way in
    is_pad: bool = False

    @property
    def count(self) -> int:
        return sum(h for _, h in self.blocks)


@dataclass(frozen=True)
class ReachPlan:
    """Staircases that make every site reachable, on the grid padded by ``margin``."""

    permanent: IntArray
    temporary: IntArray
    stairs: tuple[Stair, ...]
    margin: int

    @property
    def count(self) -> int:
        return int(self.temporary.sum())


def _parts(full: IntArray, permanent: IntArray) -> list[list[Site]]:
    """The permanent sites robots cannot walk to over ``full``, in walkable groups."""
    reached = walkable_reach(permanent, full - permanent)
    left = {(int(x), int(y)) for y, x in np.argwhere((permanent > 0) & ~reached).tolist()}
    return site_groups(left, lambda a, b: abs(int(full[a[1], a[0]]) - int(full[b[1], b[0]])) <= 1)


def _edge_height(full: IntArray, group: Sequence[Site]) -> int:
    members = set(group)
    edge = [c for c in group if any((c[0] + dx, c[1] + dy) not in members for dx, dy in OFFSETS)]
    return min(int(full[y, x]) for x, y in (edge or group))


def _corner_stairs(grid: Grid, site: Site, used: set[Site]) -> Iterator[Staircase]:
    """Two lanes meeting a single site from two sides at right angles, their tops joined by
    the corner cell between them (all three one below the site). The lanes run straight away
    from the site; where no corner has room for that, they may turn along the site's sides,
    away from the corner cell: on a base too small for lanes pointing out from the site (a
    single site in the middle of a base two cells from its edge), lanes along the base fit."""
    x, y = site
    height = int(grid.p[y, x])
    corners = (((-1, 0), (0, -1)), ((0, -1), (1, 0)), ((1, 0), (0, 1)), ((0, 1), (-1, 0)))
    # per corner (a, b): the lanes' directions, straight out first over every corner, then
    # turned (along -b from the top beside a, along -a from the top beside b)
    layouts = [((a, b), (a, b)) for a, b in corners] + [
        ((a, b), turn) for a, b in corners
        for turn in (((-b[0], -b[1]), b), (a, (-a[0], -a[1])), ((-b[0], -b[1]), (-a[0], -a[1])))]
    for ((ax, ay), (bx, by)), (da, db) in layouts:
        top_a, top_b = (x + ax, y + ay), (x + bx, y + by)
        corner = (x + ax + bx, y + ay + by)
        base = grid.base_of(top_a)
        if base is None or grid.base_of(top_b) != base or grid.base_of(corner) != base:
            continue
        length = height - 1 - base
        if length < 1:
            continue
        lane_a = [(top_a[0] + k * da[0], top_a[1] + k * da[1]) for k in range(length)]
        lane_b = [(top_b[0] + k * db[0], top_b[1] + k * db[1]) for k in range(length)]
        cells = [*lane_a, corner, *lane_b]
        if any(grid.base_of(c) != base or c in used for c in cells):
            continue
        yield Staircase((*reversed(lane_a), corner), tuple(lane_b), base, (site, site))


Blocks = list[tuple[Site, int]]


def _lane(grid: Grid, top: Site, step: Site, total: int, used: set[Site],
          on: Callable[[Site], bool], lands: Callable[[Site], bool]) -> Blocks | None:
    """A straight lane from ``top`` along ``step``: its cells' full heights fall by one a cell
    from ``total``, each standing on its permanent height (``on`` says where a lane block may
    stand), until a cell whose permanent height is the next total and where robots may step
    (``lands``), or the ground. The lane's temporary blocks per cell, or None."""
    blocks: Blocks = []
    c, t = top, total
    while t >= 0:
        if not grid.inside(c) or c in used:
            return None
        x, y = c
        h = int(grid.p[y, x])
        if _lands_on(grid, c, h, t, lands):
            return blocks or None
        if h >= t or not on(c):
            return None
        blocks.append((c, t - h))
        c, t = (x + step[0], y + step[1]), t - 1
    return None


#: Turns a lane over mixed ground may take (:func:`_turning_lanes`), the cheapest of them kept
#: per lane top, and the cells its search may look at per lane top.
LANE_TURNS = 4
TURNED_KEPT = 4
TURNED_NODES = 4000


def _turning_lanes(grid: Grid, top: Site, step: Site, total: int, used: set[Site],
                   on: Callable[[Site], bool], lands: Callable[[Site], bool],
                   part: set[Site], cheaper_than: int | None, highest: int
                   ) -> list[tuple[Blocks, Site]]:
    """Lanes from ``top``, first along ``step``, that turn up to :data:`LANE_TURNS` times, as
    :func:`_lane` builds them otherwise (full heights falling by one a cell from ``total``,
    each above its cell's permanent height, landing where it may): on a stepped base (a spire
    on a pyramid) a lane that keeps to the higher ground needs fewer blocks than a straight
    one. Only lanes cheaper than ``cheaper_than`` (the straight lane's blocks, None where
    there is none), fewest blocks first, at most :data:`TURNED_KEPT` that step off their
    foot straight on and as many that step off it sideways (onto a cell the other lane of a
    pair may stand on: those are often the cheapest, and would leave no room for the
    others), each with the cell it lands on. A lane never touches itself but where it goes
    on, nor the part but at its top (a lane cell beside the part between its top and its
    foot would stand on the far side of the part from the other lane's top, and the part
    could not be raised between them), and never comes nearer to the part than the cell
    before (a lane wound round the part closes in the cells between). ``highest``: the
    highest permanent site lanes may stand on (the search's bound on what is left)."""
    kept: dict[bool, list[tuple[int, list[tuple[Site, int]], Site]]] = {True: [], False: []}
    lane: list[tuple[Site, int]] = []

    def away(c: Site) -> int:
        return min(abs(c[0] - a) + abs(c[1] - b) for a, b in part)

    cells: set[Site] = set()
    budget = [TURNED_NODES]

    def worst() -> int | None:
        if any(len(some) < TURNED_KEPT for some in kept.values()):
            return cheaper_than
        return max(some[-1][0] for some in kept.values())

    # the least the rest of a lane could cost from a total of t: its cells stand on at most
    # the highest permanent site lanes may stand on (on flat ground, every lane from a top
    # costs the same, and none that turns is cheaper than the straight one)
    def rest(t: int) -> int:
        k = max(0, t - highest)
        return k * (k + 1) // 2

    def go(c: Site, d: Site, t: int, turns: int, cost: int, before: Site) -> None:
        # before: the way the lane came onto the cell before c
        limit = worst()
        if (limit is not None and cost + rest(t) >= limit) or budget[0] <= 0:
            return
        budget[0] -= 1
        if not grid.inside(c) or c in used or c in cells or t < 0:
            return
        x, y = c
        h = int(grid.p[y, x])
        if _lands_on(grid, c, h, t, lands):
            # its foot beside the ground round the plan, where removal paths start and end
            if lane and turns and grid.beside_ground[y, x] | grid.ground[y, x]:
                some = kept[d == before]
                some.append((cost, list(lane), c))
                some.sort(key=lambda item: (item[0], item[1]))
                del some[TURNED_KEPT:]
            return
        if h >= t or not on(c) or c in part:
            return
        if lane and away(c) < away(lane[-1][0]):
            return
        for dx, dy in OFFSETS:
            n = (x + dx, y + dy)
            if (n in cells and n != lane[-1][0]) or (lane and n in part):
                return
        lane.append((c, t - h))
        cells.add(c)
        for nd in (d, *_turned(d)):
            more = turns + (nd != d)
            if more <= LANE_TURNS:
                go((x + nd[0], y + nd[1]), nd, t - 1, more, cost + t - h, d)
        lane.pop()
        cells.discard(c)

    go(top, step, total, 0, 0, step)
    return [(blocks, landing) for _, blocks, landing in sorted(kept[True] + kept[False])]


def _lands_on(grid: Grid, c: Site, h: int, t: int, lands: Callable[[Site], bool]) -> bool:
    """Whether a lane at full height ``t`` ends on cell ``c`` (permanent height ``h``): robots
    step off it there, onto a cell of that height where they may (or the ground)."""
    return h == t and (lands(c) or (t == 0 and bool(grid.ground[c[1], c[0]])))


def _turned(d: Site) -> tuple[Site, Site]:
    return (d[1], d[0]), (-d[1], -d[0])


def general_stairs(grid: Grid, group: Sequence[Site], full: IntArray, used: set[Site],
                   turns: bool = False) -> list[tuple[Blocks, tuple[Site, ...]]]:
    """Pairs of straight lanes to a part over whatever stands around it, fewest blocks first:
    up from lower cells robots reach (ground, a base, or both in one lane) to one below an
    edge site of the part, or down from a higher site robots reach onto the part (a courtyard
    inside a wall). Two lanes side by side beside two neighbouring sites, or two at right
    angles round one site with the corner cell between their tops; each as (temporary blocks
    per cell, the route up one lane and down the other). ``turns``: lanes over ground and
    reached sites may also turn where that saves blocks (:func:`_turning_lanes`)."""
    members = set(group)
    reachable = grid.reachable

    def ground_or_reached(c: Site) -> bool:
        return bool(grid.ground[c[1], c[0]]) or c in reachable

    found: dict[frozenset[Site], tuple[Blocks, tuple[Site, ...]]] = {}

    def add(lane_a: tuple[Blocks, Site], lane_b: tuple[Blocks, Site],
            corner: tuple[Site, int] | None) -> None:
        (a, foot_a), (b, foot_b) = lane_a, lane_b
        cells = [c for c, _ in a] + [c for c, _ in b] + ([corner[0]] if corner else [])
        # the way up and the way down share no cell, where the lanes land either
        if len(set(cells)) != len(cells) or foot_a == foot_b or {foot_a, foot_b} & set(cells):
            return
        blocks = [*a, *([corner] if corner else []), *b]
        route = (*[c for c, _ in reversed(a)], *([corner[0]] if corner else []),
                 *[c for c, _ in b])
        found.setdefault(frozenset(cells), (blocks, route))

    # anchors: (site the lane tops stand beside, total at the tops, where lane blocks may stand,
    # where the lanes land)
    anchors: list[tuple[Site, int, Callable[[Site], bool], Callable[[Site], bool]]] = []
    for s in group:
        anchors.append((s, int(full[s[1], s[0]]) - 1, ground_or_reached, ground_or_reached))
    for r in sorted(reachable):
        if any((r[0] + dx, r[1] + dy) in members for dx, dy in OFFSETS):
            h = int(full[r[1], r[0]]) - 1
            anchors.append((r, h, lambda c: c in members or c in reachable,
                            lambda c: c in members))
    memo: dict[tuple[Site, Site, int, bool], list[tuple[Blocks, Site]]] = {}
    highest = max((int(grid.p[y, x]) for x, y in reachable), default=0) if turns else 0

    def lanes(top: Site, d: Site, total: int, on: Callable[[Site], bool],
              lands: Callable[[Site], bool]) -> list[tuple[Blocks, Site]]:
        # the straight lane, then (on ground and reached sites) cheaper ones that turn
        over_ground = lands is ground_or_reached
        key = (top, d, total, over_ground)
        if key not in memo:
            straight = _lane(grid, top, d, total, used, on, lands)
            found_lanes = [] if straight is None else [
                (straight, (straight[-1][0][0] + d[0], straight[-1][0][1] + d[1]))]
            if turns and over_ground:
                cost = None if straight is None else sum(h for _, h in straight)
                found_lanes += _turning_lanes(grid, top, d, total, used, on, lands, members,
                                              cost, highest)
            memo[key] = found_lanes
        return memo[key]

    for s, total, on, lands in anchors:
        if total < 1:
            continue
        x, y = s
        for d in OFFSETS:
            top = (x + d[0], y + d[1])
            if not grid.inside(top) or top in used:
                continue
            if lands is ground_or_reached and top in members:
                continue
            first = lanes(top, d, total, on, lands)
            if not first:
                continue
            for side in _turned(d):
                # side by side: the neighbour of the anchor on that side is an anchor too
                # (beside a part a site of the part; beside a reached site, a part's site or
                # another reached one: a dead end's staircase may lean on its neighbour)
                s2 = (x + side[0], y + side[1])
                if grid.inside(s2) and int(full[s2[1], s2[0]]) - 1 == total and (
                        (s2 in members) == (s in members)
                        or (s in members and s2 in reachable)):
                    top2 = (s2[0] + d[0], s2[1] + d[1])
                    for lane in first:
                        for other in lanes(top2, d, total, on, lands):
                            add(lane, other, None)
                # at right angles round the anchor, the corner cell between the tops
                top_b = (x + side[0], y + side[1])
                corner = (x + d[0] + side[0], y + d[1] + side[1])
                if not grid.inside(corner) or not grid.inside(top_b) or corner in used:
                    continue
                hc = int(grid.p[corner[1], corner[0]])
                if hc >= total or not on(corner) or (lands is ground_or_reached
                                                     and top_b in members):
                    continue
                for lane in first:
                    for other in lanes(top_b, side, total, on, lands):
                        add(lane, other, (corner, total - hc))
    return sorted(found.values(), key=lambda item: (sum(h for _, h in item[0]), item[1]))


def _heights_of(stair: Staircase, corner: bool) -> list[tuple[Site, int]]:
    """Temporary blocks per cell: lanes rising one per cell to one below the part."""
    up = list(stair.up)
    down = list(stair.down)
    out: list[tuple[Site, int]] = []
    if corner:
        top = len(down)
        out += [(c, k) for k, c in enumerate(up[:-1], start=1)]
        out.append((up[-1], top))
        out += [(c, top - k) for k, c in enumerate(down)]
        return out
    out += [(c, k) for k, c in enumerate(up, start=1)]
    out += [(c, len(down) - k) for k, c in enumerate(down)]
    return out


def plan_reach(structure: Structure, *, extra: IntArray | None = None,
               tries: int = TRIED_PER_PART, far_exit: bool = False, turns: bool = False,
               cheapest: bool = False) -> ReachPlan | str:
    """Staircases that bring every site within reach, or why none were found (each order of
    parts, and the first part it could not serve). ``extra``: temporary blocks already placed
    (bridges between the parts of a disconnected design), walked like permanent ones; they
    are in the result's ``temporary``. ``far_exit``: also a way out at the corner across from
    the marker (for a staged build whose entrance and exits lie side by side). ``turns``:
    lanes over mixed ground may turn (:func:`general_stairs`); ``cheapest``: each part's
    staircases tried fewest blocks first."""
    base = np.asarray(structure.heights, dtype=np.int64)
    extra = np.zeros_like(base) if extra is None else np.asarray(extra, dtype=np.int64)
    walked = Structure(heights=base + extra)
    found = reach(walked)
    if not found.parts:
        return ReachPlan(base, extra.copy(), (), 0)
    margin = max(p.height for p in found.parts) + 1
    reasons = []
    behind = behind_trenches(np.pad(base + extra, margin))
    served = False
    for order in ORDERS:
        if order == BY_LEVEL and served:
            # level by level only where no order on the final heights found staircases (not
            # where they lacked a way out)
            break
        grid = Grid(walked, margin, found)
        outcome = _greedy(grid, order, tries, behind, turns, cheapest)
        if isinstance(outcome, str):
            reasons.append(f"{order}: {outcome}")
            continue
        served = True
        temp, stairs = outcome
        if far_exit:
            far = _far_exit(grid, temp, set().union(*(set(c for c, _ in st.blocks)
                                                      for st in stairs)))
            if far is None:
                reasons.append(f"{order}: no way out found across from the marker")
                continue
            temp = temp.copy()
            for (x, y), h in far.blocks:
                temp[y, x] = max(temp[y, x], h)
            stairs.append(far)
        padded = np.pad(extra, margin)
        return ReachPlan(grid.p - padded, temp + padded, tuple(stairs), margin)
    return "; ".join(reasons)


#: How near (steps) to the corner across from the marker a way out must be: a plan built level
#: by level sweeps from the marker's corner to there, and its last stage at each level ends
#: beside a way down.
EXIT_NEAR = 3


def _far_exit(grid: Grid, temp: IntArray, used: set[Site]) -> Stair | None:
    """A way out at the corner of the structure across from the marker, where there is none:
    a pad one block high beside a site two high, or two lanes meeting a taller site (the
    marker stands at the height-1 site nearest a corner, :func:`~termesc.search.stages.
    marker_candidates`). None when one is there already, or none is found."""
    p = grid.p
    full = p + temp
    structure = Structure(heights=full)
    low = sorted(structure.entry_candidates)
    if not low:
        return None
    ys, xs = np.nonzero(full > 0)
    corners = [(int(xs.min()), int(ys.min())), (int(xs.max()), int(ys.min())),
               (int(xs.min()), int(ys.max())), (int(xs.max()), int(ys.max()))]

    def near(c: Site, d: Site) -> int:
        return abs(c[0] - d[0]) + abs(c[1] - d[1])

    marker = min(low, key=lambda c: (min(near(c, k) for k in corners), c[1], c[0]))
    home = min(corners, key=lambda k: near(marker, k))
    far = (corners[0][0] + corners[3][0] - home[0], corners[0][1] + corners[3][1] - home[1])
    if any(near(c, far) <= EXIT_NEAR for c in low if c != marker):
        return None
    # a pad beside a site two high costs one block: the nearest of those first, within the far
    # half of the structure; else lanes up to the site nearest the corner
    half = (abs(corners[0][0] - corners[3][0]) + abs(corners[0][1] - corners[3][1])) // 2
    rim = sorted(structure.outer_perimeter,
                 key=lambda c: (int(full[c[1], c[0]]) != 2 or near(c, far) > half,
                                near(c, far), int(full[c[1], c[0]]), c[1], c[0]))
    for site in rim[:12]:
        x, y = site
        h = int(full[y, x])
        if h == 2:
            for dx, dy in OFFSETS:
                pad = (x + dx, y + dy)
                if grid.inside(pad) and grid.ground[pad[1], pad[0]] and pad not in used \
                        and full[pad[1], pad[0]] == 0:
                    return Stair(((pad, 1),), (site,), (pad,))
        elif h > 2:
            for stair in _corner_stairs(grid, site, used):
                return Stair(tuple(_heights_of(stair, True)), (site,),
                             (*stair.up, *stair.down))
    return None


def dead_ends(full: IntArray) -> list[Site]:
    """Sites two or more high with at most one neighbour within a block of them: a route can
    enter such a site only to leave it the same way, so above the first level nothing can be
    built there without a second way in (a staircase beside it)."""
    return [(int(x), int(y))
            for y, x in np.argwhere((full >= 2) & (walkable_links(full) <= 1)).tolist()]


def behind_trenches(full: IntArray) -> set[Site]:
    """Cells robots reach from the ground over the design only through a trench (a doorway
    between walls more than 2 above it): once the design stands, removers there could not
    leave, so no staircase stands on them (:func:`walkable_reach` with trenches, less without)."""
    depth, width = full.shape
    trench = np.zeros(full.shape, dtype=bool)
    for y in range(depth):
        for x in range(width):
            h = int(full[y, x])
            for (ax, ay), (bx, by) in (((x - 1, y), (x + 1, y)), ((x, y - 1), (x, y + 1))):
                if (0 <= ax < width and 0 <= bx < width and 0 <= ay < depth and 0 <= by < depth
                        and full[ay, ax] - h > 2 and full[by, bx] - h > 2):
                    trench[y, x] = True
    zero = np.zeros_like(full)
    with_them = walkable_reach(full, zero)
    blocked = full.copy()
    blocked[trench] = 10 ** 6  # a trench cell is not stepped on
    without = walkable_reach(blocked, zero)
    return {(int(x), int(y)) for y, x in np.argwhere(with_them & ~without & ~trench).tolist()}


def level_parts(full: IntArray, level: int | None = None
                ) -> tuple[int, list[list[Site]], set[Site]] | None:
    """The first level whose sites robots cannot all walk to when it begins, its groups of
    those sites (4-connected), and its dead ends; None when every level can be walked to.

    A plan built level by level raises at level ``k`` every cell whose full height is at least
    ``k`` from ``k - 1``; when the level begins, the heights are ``min(full, k - 1)``. A site
    out of reach at the end (a low site between a cliff and tall neighbours, on a mound's edge)
    needs no staircase of its own when it was within reach on every level it was raised on:
    this asks reach only there. Dead ends are sites being raised (to two or more) with fewer
    than two neighbours within a block when the level begins: a route could enter them only to
    leave the same way.
    ``level``: only that level."""
    top = int(full.max(initial=0))
    for k in range(level or 2, (level or top) + 1):
        state = np.minimum(full, k - 1)
        raised = full >= k
        reached = walkable_reach(state, np.zeros_like(state))
        need = raised & ~reached
        ends = {(int(x), int(y)) for y, x in np.argwhere(
            raised & (walkable_links(state) <= 1)).tolist()}
        if need.any():
            return k, site_groups({(int(x), int(y)) for y, x in np.argwhere(need).tolist()}), ends
        if ends:
            return k, [[c] for c in sorted(ends, key=lambda c: (c[1], c[0]))], ends
    return None


def peel_left(full: IntArray, level: int) -> set[Site]:
    """The sites of ``level`` (full height at least ``level``) that no order raises from its
    ways down when it begins (:func:`~termesc.search.stages.peel.peel`): the ways down are the
    cells one below beside it that robots walk to from the ground."""
    from termesc.search.stages.peel import peel

    state = np.minimum(full, level - 1)
    layer = full >= level
    reached = walkable_reach(state, np.zeros_like(state))
    near = np.zeros_like(layer)
    near[1:, :] |= layer[:-1, :]
    near[:-1, :] |= layer[1:, :]
    near[:, 1:] |= layer[:, :-1]
    near[:, :-1] |= layer[:, 1:]
    ways = near & ~layer & (state == level - 1) & reached
    _, left = peel([(int(x), int(y)) for y, x in np.argwhere(layer).tolist()],
                   [(int(x), int(y)) for y, x in np.argwhere(ways).tolist()])
    return left


def _greedy(grid: Grid, order: str, tries: int, behind: set[Site] | None = None,
            turns: bool = False, cheapest: bool = False) -> tuple[IntArray, list[Stair]] | str:
    """Staircases one part at a time: of the parts in ``order``, the first some staircase
    brings within reach (a part beyond another waits until that one is reached)."""
    p = grid.p
    temp = np.zeros_like(p)
    stairs: list[Stair] = []
    used: set[Site] = set()
    while True:
        full = p + temp
        level = None
        if order == BY_LEVEL:
            met = level_parts(full)
            if met is None:
                return temp, stairs
            level, groups, ends = met
            groups = [g for g in groups if not set(g) <= used] or groups
        else:
            groups = _parts(full, p)
            if not groups:
                # every site within reach: a dead end two or more high still needs a second
                # way in
                groups = [[c] for c in dead_ends(full) if c not in used]
            if not groups:
                return temp, stairs
            ends = set(dead_ends(full))
        if level is None:
            reached = walkable_reach(p, temp)
            grid.reachable = {(int(x), int(y))
                              for y, x in np.argwhere(reached & (p > 0)).tolist()}
        else:
            # lanes may stand on permanent sites finished by the level and walked to when it
            # begins
            state = np.minimum(full, level - 1)
            reached = walkable_reach(state, np.zeros_like(state))
            grid.reachable = {(int(x), int(y)) for y, x in np.argwhere(
                reached & (p > 0) & (full == p) & (p <= level - 1)).tolist()}
        blocked = used | (behind or set())
        if order == FEWEST_WAYS:
            ways = {g[0]: _ways(grid, g, full, blocked, turns) for g in groups}
            groups.sort(key=lambda g: (ways[g[0]] == 0, ways[g[0]], g[0][1], g[0][0]))
        else:
            groups.sort(key=lambda g: (_edge_height(full, g) if order == "lowest first"
                                       else -max(int(full[y, x]) for x, y in g),
                                       g[0][1], g[0][0]))
        chosen = None
        for group in groups:
            chosen = _serve(grid, group, temp, blocked, ends, tries, level, turns, cheapest)
            if chosen is not None:
                break
        if chosen is None:
            group = groups[0]
            m = grid.margin
            x, y = group[0]
            at = "" if level is None else f" at level {level}"
            return (f"no staircase brings the part at ({x - m},{y - m}) ({len(group)} "
                    f"site{'s' * (len(group) != 1)}, edge height {_edge_height(full, group)}) "
                    f"within reach{at}")
        blocks, route, temp = chosen
        used |= {c for c, _ in blocks}
        stairs.append(Stair(tuple(blocks), tuple(group), route))


def _ways(grid: Grid, group: list[Site], full: IntArray, used: set[Site], turns: bool
          ) -> int:
    """How many staircases :func:`_serve` could try for ``group`` now (before it checks that
    they bring the part within reach): the fewer, the sooner the part should get one, before
    the staircases of other parts take the ground it needs."""
    return len(_staircases(grid, group, full, used, TRIED_PER_PART, turns))


def _staircases(grid: Grid, group: list[Site], full: IntArray, used: set[Site], tries: int,
                turns: bool = False, cheapest: bool = False
                ) -> list[tuple[Blocks, tuple[Site, ...]]]:
    """The staircases :func:`_serve` tries for ``group``, in its order, as (temporary blocks
    per cell, route up one lane and down the other); ``cheapest``: fewest blocks first (else
    the standard ones on one level of ground first, which are cheap to build on)."""
    m = grid.margin
    part = Part(tuple((x - m, y - m) for x, y in group), _edge_height(full, group))
    options: list[tuple[Blocks, tuple[Site, ...]]] = []
    standard = candidates(grid, part, grid.p, used, 1)[:tries]
    if len(group) == 1 or not standard:
        options += [(_heights_of(st, True), (*st.up, *st.down))
                    for st in _corner_stairs(grid, group[0], used)]
    options += [(_heights_of(st, False), (*st.up, *st.down)) for st in standard]
    options += general_stairs(grid, group, full, used, turns)[:tries]
    if cheapest:
        options.sort(key=lambda item: sum(h for _, h in item[0]))
    return options


def _serve(grid: Grid, group: list[Site], temp: IntArray, used: set[Site], ends: set[Site],
           tries: int, level: int | None = None, turns: bool = False,
           cheapest: bool = False) -> tuple[Blocks, tuple[Site, ...], IntArray] | None:
    """The first staircase that brings ``group`` within reach (and gives a dead end its second
    way in): a part's standard staircases on one level of ground or base, corner stairs for a
    single site, then lanes over mixed ground, bases and courtyards (:func:`general_stairs`).
    ``level``: within reach when that level begins (:func:`level_parts`), not at the end."""
    p = grid.p
    options = _staircases(grid, group, p + temp, used, tries, turns, cheapest)
    tried: set[tuple[tuple[Site, int], ...]] = set()
    # level by level: of the staircases that serve, the first whose level then has an order
    # of raising from its ways down, else the one leaving the fewest sites without
    best: tuple[int, tuple[Blocks, tuple[Site, ...], IntArray]] | None = None
    for blocks, route in options:
        key = tuple(sorted(blocks))
        if key in tried:
            continue
        tried.add(key)
        trial = temp.copy()
        for (x, y), h in blocks:
            trial[y, x] = max(trial[y, x], h)
        if level is None:
            now = walkable_reach(p, trial)
            if all(now[y, x] for x, y in group) and not (
                    set(group) <= ends and set(group) & set(dead_ends(p + trial))):
                return blocks, route, trial
            continue
        met = level_parts(p + trial, level)
        if met is None or not (set(group) & {c for g in met[1] for c in g}):
            left = sum(len(peel_left(p + trial, k)) for k in range(2, level + 1))
            if not left:
                return blocks, route, trial
            if best is None or left < best[0]:
                best = (left, (blocks, route, trial))
    return None if best is None else best[1]
