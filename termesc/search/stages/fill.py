"""The last resort for a design the helped planner gives up on: fill and carve.

The design's footprint and a ring of ground round it are filled with temporary blocks up to
the design's top, two one-cell lanes lead up to that plateau (one to the west end of its top
row, one down from the east end of its bottom row), the whole is built in stages like any
other target (:func:`~termesc.search.stages.build_stages`), and then the temporary blocks are
taken away one at a time, layer by layer from the top (:func:`carve`). A plateau is what the
stage planners build best: its levels are flat, so routes are easy, where the design's own
levels (towers, cliffs, narrow ridges) are what made the helped planner give up.

What may be filled is decided by what can be taken away again (docs/helped.md, "Fill and
carve"). A robot takes a temporary block by stepping off its cell onto a neighbour one lower,
with its way in over another neighbour: so a cell whose last temporary block would have fewer
than two neighbours within a block of it then, or none to step down to, is left unfilled (it
stands at its own height, a pit in the plateau, built before the plateau rises round it); a
ground cell inside the ring is left empty (its last block could only be carried off at a
door beside the open ground); a cell the plateau's build could enter only one way at some
level is filled lower; and so is a temporary block without two neighbours standing within a
block below it, which no robot could attach (:func:`unsupported`). These rules are applied
until nothing changes; where a cell of the design itself breaks the last, no build reaches
the fill, and that shape gives up at once. They are necessary
conditions, not a proof: the build or the carving can still fail, and then the design gives
up as before.

Where no build can reach the plateau (a block no robot could attach, or a level with no order
of raising, :func:`unordered`: a round footprint's rows widen at both ends with nothing beside
them), the *box* is tried, the plateau widened to its ring's bounding box over the open
ground, whose levels are full rectangles where the design leaves no pit; before the envelope
where it needs at most :data:`BOX_RATIO` times its temporary blocks, else after it.

Where the plateau fails, the *envelope* is tried (:func:`envelope`): each cell filled to the
lowest height with no step of more than a block to a neighbour, so that every level of its
build is walkable everywhere, with the cells that hold water left unfilled and the same rules
applied. Its skirt is wider than a cell, so its ground is carved from the outside in: ground
cleared by earlier stages is open ground for later removal paths.

Where every fill has a block no robot could attach, the *capped phases* are tried last
(:func:`_capped`): the design cut below that block's level with its cell at full height, built
in a box and carved while the cell's neighbours still stand low, then the rest in the next
phase (docs/helped.md, "Capped phases").
"""

from __future__ import annotations

import itertools
import random
import time
from collections import deque
from collections.abc import Callable, Collection, Iterable, Iterator
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

from termesc.plans.staged import Stage
from termesc.search.scaffold.removal import first_problem
from termesc.search.stages.surface import (
    keeps_joined,
    lifted,
    marker_part,
    parts_nothing,
    shortest_way,
    sides,
    spill,
    trenches,
)
from termesc.search.stages.switches import carried_in_trench, closes_cycle
from termesc.structure import OFFSETS, Site, Structure, steps_within

if TYPE_CHECKING:
    from termesc.search.options import CompileOptions, CompileResult

IntArray = npt.NDArray[np.int64]
#: Orders tried for one layer of the carving (the first by the cells' places, the others
#: shuffled, reproducibly) before the carving gives up.
LAYER_TRIES = 16
#: Rounds of the filling rules before the fill is taken as it stands.
FILL_ROUNDS = 50
#: Blocks one carving stage takes at most (a run along its removal path).
RUN_MAX = 12


@dataclass(frozen=True)
class Fill:
    """The permanent heights on the grown grid, the temporary blocks on each cell, and where
    the design's (0, 0) lies in that grid."""

    permanent: IntArray
    temporary: IntArray
    offset: tuple[int, int]


def _two_core(cells: set[Site], feet: list[Site]) -> set[Site]:
    """The cells of ``cells`` that keep two neighbours when cells with fewer are taken away
    one after another (the ground counts as one cell, joined to the lanes' ``feet``)."""
    adj: dict[Site | None, set[Site | None]] = {c: set() for c in cells}
    adj[None] = set()
    for c in cells:
        for z in sides(c):
            if z in cells:
                adj[c].add(z)
    for c in feet:
        if c in cells:
            adj[None].add(c)
            adj[c].add(None)
    queue = [v for v, ns in adj.items() if len(ns) < 2]
    gone: set[Site | None] = set()
    while queue:
        v = queue.pop()
        if v in gone:
            continue
        gone.add(v)
        for n in adj[v]:
            adj[n].discard(v)
            if n not in gone and len(adj[n]) < 2:
                queue.append(n)
        adj[v] = set()
    return {c for c in cells if c not in gone}


def _two_ways(cells: set[Site], feet: list[Site]) -> set[Site]:
    """The cells of ``cells`` with two ways to the ground that share no cell but their own
    (the ground counts as one cell, joined to ``feet``; a foot is beside it already): the
    cells of the blocks (biconnected components) of that graph that hold the ground. A cell
    joined to the rest by one cell only (a courtyard behind a door one cell wide) is in none."""
    adj: dict[Site | None, list[Site | None]] = {c: [] for c in cells}
    adj[None] = []
    for c in cells:
        adj[c] = [z for z in sides(c) if z in cells]
    for c in feet:
        if c in cells:
            adj[None].append(c)
            adj[c].append(None)
    order: dict[Site | None, int] = {None: 0}
    low: dict[Site | None, int] = {None: 0}
    edges: list[tuple[Site | None, Site | None]] = []
    found: set[Site] = set()
    stack: list[tuple[Site | None, Site | None, Iterator[Site | None]]] = [
        (None, None, iter(adj[None]))]
    while stack:
        v, parent, rest = stack[-1]
        for w in rest:
            if w not in order:
                order[w] = low[w] = len(order)
                edges.append((v, w))
                stack.append((w, v, iter(adj[w])))
                break
            if w != parent and order[w] < order[v]:
                edges.append((v, w))
                low[v] = min(low[v], order[w])
        else:
            stack.pop()
            if parent is None and v is None:
                continue
            low[parent] = min(low[parent], low[v])
            if low[v] >= order[parent]:
                # the block hanging from parent through v ends here
                block: set[Site | None] = set()
                while edges:
                    a, b = edges.pop()
                    block |= {a, b}
                    if (a, b) == (parent, v):
                        break
                if None in block:
                    found |= {c for c in block if c is not None}
    return found | {c for c in feet if c in cells}


def _feet_below(full: IntArray, cells: set[Site], level: int) -> list[Site]:
    """The cells of ``cells`` beside a cell a block below ``level`` that the open ground
    reaches over cells lower than ``level`` (steps of at most a block): where robots come up
    to a layer at ``level`` and leave it (an envelope's slope; not a pit the design closes
    in)."""
    depth, width = full.shape
    rows = full.tolist()
    edge = [(x, y) for y in range(depth) for x in range(width)
            if (x in (0, width - 1) or y in (0, depth - 1)) and rows[y][x] < level]
    low = _steps_from(rows, edge, lambda c: rows[c[1]][c[0]] < level)
    return sorted(c for c in cells
                  if any(z in low and rows[z[1]][z[0]] == level - 1 for z in sides(c)))


def _steps_from(rows: list[list[int]], starts: Iterable[Site],
                allowed: Callable[[Site], bool] = lambda c: True) -> dict[Site, int]:
    """How many steps each cell of the grid ``rows`` that ``allowed`` admits lies from the
    nearest of ``starts``, over side steps of at most a block (breadth first); cells not
    reached are left out."""
    depth, width = len(rows), len(rows[0]) if rows else 0
    steps = {c: 0 for c in starts}
    queue = deque(steps)
    while queue:
        c = queue.popleft()
        x, y = c
        for z in sides(c):
            nx, ny = z
            if (0 <= nx < width and 0 <= ny < depth and z not in steps and allowed(z)
                    and abs(rows[ny][nx] - rows[y][x]) <= 1):
                steps[z] = steps[c] + 1
                queue.append(z)
    return steps


def unsupported(full: IntArray, start: IntArray | None = None) -> tuple[Site, int] | None:
    """The first cell and level (row by row, lowest level first) where a build up to ``full``
    from ``start`` (the heights standing first; the ground where None) can never attach a
    block: ``(cell, k)`` for a cell's ``k``-th block (``k >= 2``) when fewer than two of its
    neighbours can stand at ``k - 1`` or ``k`` then, or none at ``k - 1``; None where every
    block has them. A robot attaches a cell's block standing on a successor at the cell's
    height, having come from a predecessor a block higher or finished at that height (the
    robot rule, MODEL.md), two different neighbours, and heights only grow while a build
    stands up (docs/helped.md, "What may be filled")."""
    f = np.asarray(full, dtype=np.int64)
    s = np.zeros_like(f) if start is None else np.asarray(start, dtype=np.int64)
    for k in range(2, int(f.max(initial=0)) + 1):
        cells = (s < k) & (f >= k)
        if not cells.any():
            continue
        count = sum(v.astype(np.int64) for v in _beside((f >= k - 1) & (s <= k)))
        low = np.logical_or.reduce(_beside((f >= k - 1) & (s <= k - 1)))
        bad = cells & ((count < 2) | ~low)
        if bad.any():
            y, x = (int(v[0]) for v in np.nonzero(bad))
            return (x, y), k
    return None


def _beside(mask: npt.NDArray[np.bool_]) -> list[npt.NDArray[np.bool_]]:
    """``mask`` seen from each cell's four neighbours (off the grid: False), one array a side."""
    p = np.pad(mask, 1)
    depth, width = mask.shape
    return [p[1 + dy:1 + dy + depth, 1 + dx:1 + dx + width] for dx, dy in OFFSETS]


def unordered(full: IntArray, beside_ground: Collection[Site]) -> tuple[int, int, int] | None:
    """The first level ``k >= 2`` of a build of ``full`` level by level (each level starting
    from ``full`` cut at ``k - 1``) that no order of raising gets through, whatever the
    marker: ``(k, sites left, sites of the level)`` where the peel closure from the level's
    ways down leaves sites (:mod:`~termesc.search.stages.peel`: then no order exists), None
    where every level has one. Every exit counts as a way out (a marker would take one)."""
    from termesc.search.stages.peel import PeelPlanner, peel

    f = np.asarray(full, dtype=np.int64)
    for k in range(2, int(f.max(initial=0)) + 1):
        planner = PeelPlanner(np.minimum(f, k - 1), f, k, beside_ground, (-1, -1),
                              lambda: False)
        layer = planner.layer()
        _, left = peel(layer, planner.outlets(layer))
        if left:
            return k, len(left), len(layer)
    return None


def _components(cells: set[Site]) -> list[list[Site]]:
    seen: set[Site] = set()
    parts: list[list[Site]] = []
    for start in sorted(cells):
        if start not in seen:
            part = _spread([start], cells)
            seen |= part
            parts.append(sorted(part))
    return parts


def _region(perm: IntArray) -> tuple[set[Site], set[Site]]:
    """The footprint and the ring round it that gets filled: ground cells beside it
    (diagonals too) with a side on the open ground beyond, and none that would close in an
    empty cell (a channel through the ring opens it); (region, its ground cells)."""
    depth, width = perm.shape
    foot = perm > 0
    near = foot.copy()
    for dy in (-1, 0, 1):
        for dx in (-1, 0, 1):
            near |= np.roll(np.roll(foot, dy, 0), dx, 1)

    def inside(c: Site) -> bool:
        return 0 <= c[0] < width and 0 <= c[1] < depth

    region = {(int(x), int(y)) for y, x in zip(*np.nonzero(foot), strict=True)}
    for y, x in zip(*np.nonzero(near & ~foot), strict=True):
        if any(inside(z) and not near[z[1], z[0]] for z in sides((int(x), int(y)))):
            region.add((int(x), int(y)))
    ring = {c for c in region if perm[c[1], c[0]] == 0}
    while True:
        free = {(x, y) for y in range(depth) for x in range(width)} - region
        out = _spread([c for c in free if c[0] in (0, width - 1) or c[1] in (0, depth - 1)],
                      free)
        holes = sorted(free - out)
        if not holes:
            break
        came: dict[Site, Site | None] = {holes[0]: None}
        queue = [holes[0]]
        end: Site | None = None
        for u in queue:
            if u in out:
                end = u
                break
            for z in sides(u):
                if inside(z) and z not in came and (z in free or z in ring):
                    came[z] = u
                    queue.append(z)
        if end is None:
            break  # closed in by the design itself: a courtyard stays empty
        step: Site | None = end
        while step is not None:
            if step in ring:
                ring.discard(step)
                region.discard(step)
            step = came[step]
    # ring cells touching the footprint at a corner only, cut off from it, hold nothing up
    joined = _spread([c for c in region if perm[c[1], c[0]] > 0], region)
    return joined, ring & joined


def _boxed(perm: IntArray, region: set[Site], ring: set[Site]) -> tuple[set[Site], set[Site]]:
    """``region`` and its ``ring`` widened to their bounding box over the open ground (the
    ground cells the grid's edge reaches without crossing the design; a courtyard stays
    empty)."""
    depth, width = perm.shape
    ground = {(x, y) for y in range(depth) for x in range(width) if perm[y, x] == 0}
    open_ground = _spread([c for c in ground if c[0] in (0, width - 1) or c[1] in (0, depth - 1)],
                          ground)
    x0, x1 = min(c[0] for c in region), max(c[0] for c in region)
    y0, y1 = min(c[1] for c in region), max(c[1] for c in region)
    added = {c for c in open_ground if x0 <= c[0] <= x1 and y0 <= c[1] <= y1}
    return region | added, ring | added


def _spread(starts: list[Site], within: set[Site]) -> set[Site]:
    """The cells of ``within`` joined side by side to one of ``starts`` (with them)."""
    reached = set(starts)
    queue = list(starts)
    for u in queue:
        for z in sides(u):
            if z in within and z not in reached:
                reached.add(z)
                queue.append(z)
    return reached


def fill(heights: IntArray, shape: str = "plateau", *, strict: bool = False) -> Fill | None:
    """The filled help for a design's ``heights``, or None where the design has no site:
    ``shape`` "plateau" (the footprint and its ring at the design's top, with two lanes),
    "box" (the plateau widened to the ring's bounding box over the open ground, so that
    every row of a level has its ends at the box's sides: a round footprint's plateau has
    rows that widen on both sides with nothing beside their ends, and no order of raising,
    :func:`unordered`) or "envelope" (the lowest surface over the design with no step of
    more than one block, :func:`envelope`). ``strict``: every temporary block, not only a
    cell's last, keeps two neighbours low enough to walk onto it from and step down onto
    (:func:`_shape`; the plan in capped phases asks it)."""
    g = np.asarray(heights, dtype=np.int64)
    if not (g > 0).any():
        return None
    if shape == "envelope":
        return envelope(g)
    top_h = int(g.max())
    depth, width = g.shape
    # room for a lane of top_h - 1 cells above and below, a ring and the ground beyond
    y0, x0 = top_h + 2, 2
    perm = np.zeros((2 * top_h + depth + 4, width + 4), dtype=np.int64)
    perm[y0:y0 + depth, x0:x0 + width] = g
    region, ring = _region(perm)
    if shape == "box":
        region, ring = _boxed(perm, region, ring)
    full = perm.copy()
    for x, y in region:
        full[y, x] = top_h
    top = min(y for _, y in region)
    bottom = max(y for _, y in region)
    x_top = min(x for x, y in region if y == top)
    x_bottom = max(x for x, y in region if y == bottom)
    lanes: set[Site] = set()
    for k in range(1, top_h):
        full[top - k, x_top] = top_h - k
        full[bottom + k, x_bottom] = top_h - k
        lanes |= {(x_top, top - k), (x_bottom, bottom + k)}
    feet = [(x_top, top - (top_h - 1)), (x_bottom, bottom + (top_h - 1))]
    _shape(perm, full, region, ring, lanes, feet, top_h, strict)
    return Fill(perm, full - perm, (x0, y0))


def envelope(g: IntArray, pad: int | None = None) -> Fill:
    """The envelope for the design ``g`` (with a site): each cell filled to the lowest height
    no neighbour stands more than one block above (the design's sites' heights less their
    distance), so that every cell can be walked onto from every neighbour, and then lowered
    where the rules of the module docstring ask. Cells that hold water (every way from them
    to the grid's edge climbs above them) are left unfilled: a temporary block there could
    only leave over a higher cell. ``pad``: the ground added round ``g`` (by default its
    height and 2: room for the slopes down to the ground)."""
    top_h = int(g.max())
    pad = top_h + 2 if pad is None else pad
    perm = np.pad(g, pad)
    full = lifted(perm)
    # a trench of the design holds no temporary block and is not walked once its sides stand
    # (:func:`_shape`): water behind a door that is such a trench stands as in a basin
    dammed = np.where(trenches(perm), top_h, perm)
    wet = spill(dammed) > dammed  # never a trench cell: it stands at the top
    full[wet] = perm[wet]
    region = {(int(x), int(y)) for y, x in zip(*np.nonzero(full > 0), strict=True)}
    ring = {c for c in region if perm[c[1], c[0]] == 0}
    feet = [c for c in region if any(z not in region for z in sides(c))]
    _shape(perm, full, region, ring, set(), feet, top_h)
    return Fill(perm, full - perm, (pad, pad))


def lowered_rims(h: IntArray) -> IntArray | None:
    """The first phase's design for ``h`` (padded by at least a cell of ground), or None where
    no cell that holds water would be filled by the envelope: the rims of the basins lowered
    (each cell of a rim, reached from the grid's edge over dry cells, with a wet neighbour,
    diagonals too, capped at the highest of those neighbours) until no water stands where
    the envelope would fill. The basins' insides stay as designed, and the rims rise again
    in the second phase, once nothing inside needs a way in over them."""
    low = h
    for _ in range(int(h.max()) * max(h.shape) + 1):
        wet = spill(low) > low
        if not (wet & (lifted(low) > low)).any():
            return None if low is h else low
        depth, width = low.shape
        dry = {(int(x), int(y)) for y, x in zip(*np.nonzero(~wet), strict=True)}
        edge = [c for c in dry if c[0] in (0, width - 1) or c[1] in (0, depth - 1)]
        water = np.where(wet, low, -1)
        # the highest wet neighbour of each cell, diagonals too
        near = np.full_like(low, -1)
        padded = np.pad(water, 1, constant_values=-1)
        for dy in (-1, 0, 1):
            for dx in (-1, 0, 1):
                near = np.maximum(near, padded[1 + dy:1 + dy + depth, 1 + dx:1 + dx + width])
        rim = [c for c in _spread(edge, dry) if near[c[1], c[0]] >= 0
               and low[c[1], c[0]] > near[c[1], c[0]]]
        if not rim:
            return None
        low = low.copy()
        for x, y in rim:
            low[y, x] = near[y, x]
    return None


def _shape(perm: IntArray, full: IntArray, region: set[Site], ring: set[Site],
           lanes: set[Site], feet: list[Site], top_h: int, strict: bool = False) -> None:
    """Lower ``full`` (in place) where the rules of the module docstring ask, until none
    does. ``strict``: a cell's temporary block at a level also needs two neighbours in the
    core that stand no higher than that level for good (a robot walks onto it from one and
    steps down onto the other, both within a block of it before and after)."""

    def p(c: Site) -> int:
        return int(perm[c[1], c[0]])

    def f(c: Site) -> int:
        return int(full[c[1], c[0]])

    def lower(c: Site, to: int) -> bool:
        if f(c) == to:
            return False
        full[c[1], c[0]] = to
        return True

    # a cell in a trench of the design (two neighbours on one axis more than 2 above it at
    # their permanent heights) holds none: the stage taking its last block walks it, and
    # leaves it in that trench (E608)
    for y, x in zip(*np.nonzero(trenches(perm)), strict=True):
        if (int(x), int(y)) in region:
            lower((int(x), int(y)), p((int(x), int(y))))
    for _ in range(FILL_ROUNDS):
        changed = False
        for level in range(top_h):
            # the layer taken from level + 1 down to level: who can stand beside whom
            layer = {c for c in region if p(c) <= level + 1 and f(c) >= level} | lanes
            core = _two_ways(layer, feet + _feet_below(full, layer, level))
            for c in sorted(region - ring):
                if p(c) != level or f(c) <= level:
                    continue
                down = any(z in core and (z in lanes or (z in region and p(z) <= level
                                                         and f(z) >= level))
                           for z in sides(c))
                if c not in core or not down:
                    changed |= lower(c, p(c))
            # each part of what stands at this level once the layer is gone needs a cell
            # already there when the layer begins, to step down to first
            standing = {c for c in region if p(c) <= level and f(c) >= level}
            for part in _components(standing):
                if any(f(c) == level for c in part) or any(z in lanes for c in part
                                                            for z in sides(c)):
                    continue
                at = [c for c in part if p(c) == level and c not in ring]
                for c in at[:1] or [c for c in part if c not in ring]:
                    changed |= lower(c, p(c))
        for level in range(2, top_h + 1):
            # a cell raised at this level needs two ways among what stands a level below
            core = _two_core({c for c in region if f(c) >= level - 1} | lanes, feet)
            for c in sorted(region):
                if f(c) < level or p(c) >= level:
                    continue
                if c not in core or (strict and sum(
                        1 for z in sides(c)
                        if z in core and (z in lanes or p(z) <= level)) < 2):
                    changed |= lower(c, level - 1 if c in ring else p(c))
        changed |= _lower_unsupported(perm, full, region | lanes)
        if not changed:
            return


def _lower_unsupported(perm: IntArray, full: IntArray, cells: set[Site]) -> bool:
    """Fill lower (in place) each cell of ``cells`` whose top temporary block would have
    fewer than two neighbours standing a block below it or higher (:func:`unsupported`: no
    robot could attach it), to the highest height where it has them, or its own; whether any
    cell changed. The ground beside the grid stands at 0."""
    depth, width = full.shape

    def at(z: Site) -> int:
        return int(full[z[1], z[0]]) if 0 <= z[0] < width and 0 <= z[1] < depth else 0

    changed = False
    queue = sorted(cells)
    while queue:
        c = queue.pop()
        own, top = int(perm[c[1], c[0]]), at(c)
        heights = sorted((at(z) for z in sides(c)), reverse=True)
        # the block at level k needs two neighbours at k - 1 or more: k <= second highest + 1
        fits = max(own, min(top, heights[1] + 1))
        if top < 2 or fits >= top:
            continue
        full[c[1], c[0]] = fits
        changed = True
        queue += [z for z in sides(c) if z in cells]
    return changed


def carve(perm: IntArray, temp: IntArray, marker: Site, deadline: float) -> list[Stage] | str:
    """Removal stages taking every temporary block away, layer by layer from the top, each
    stage the blocks of a run of the layer along its removal path (one block where no longer
    run keeps the rules), the marker's block last; or why not. Every removal path starts and
    ends beside the open ground of the heights its stage starts from: ground cleared by the
    stages before joins it."""
    left = temp.copy()
    stages: list[Stage] = []
    rng = random.Random(0)
    # the steps of the removal paths since the last place a sweep must go (a new path that
    # closes a cycle with them): later paths keep off the reverse of these where they can
    block: dict[Site, set[Site]] = {}
    depth: list[list[int]] | None = None
    while left.sum() > 0:
        full = perm + left
        level = int(full[left > 0].max()) - 1
        layer = [(int(x), int(y)) for y, x in zip(*np.nonzero((full == level + 1) & (left > 0)),
                                                   strict=True)]
        got: tuple[IntArray, list[Stage]] | None = None
        todo: list[Site] = []
        for attempt in range(LAYER_TRIES + 1):
            if time.perf_counter() > deadline:
                return f"time limit while taking the help away, at layer {level + 1}"
            now, out, todo = left.copy(), [], list(layer)
            flows = {a: set(bs) for a, bs in block.items()}
            if attempt == LAYER_TRIES:
                # last, the deepest first: where the design leaves one way into a courtyard
                # (a door), its floor's blocks go while the help round its walls still gives
                # the second way
                if depth is None:
                    depth = _depths(perm)
                todo.sort(key=lambda c: (-depth[c[1]][c[0]], _urgency(perm, c, level)))
            else:
                if attempt:
                    rng.shuffle(todo)
                if attempt % 2:
                    todo.sort(key=lambda c: _urgency(perm, c, level))
            outside = Structure(heights=perm + now).outside
            while todo:
                taken = None
                avoid = {(b, a) for a, bs in flows.items() for b in bs}
                if level == 0:  # the ground: its blocks still to go kept joined to the marker
                    taken, c = _joined_take(perm + now, todo, marker, outside, avoid)
                for c in todo if taken is None else ():
                    if c == marker and now.sum() > 1:
                        continue
                    taken = _take(perm + now, c, outside, avoid) or _take(perm + now, c, outside)
                    if (taken is not None and level == 0
                            and taken[0][0] not in marker_part(perm + now, marker)):
                        taken = None  # its start cut off from the marker's part (E655)
                    if taken is not None:
                        break
                if taken is None:
                    break
                route, after = taken
                steps = list(itertools.pairwise(route))
                if closes_cycle(flows, steps):
                    flows = {}
                for a, b in steps:
                    flows.setdefault(a, set()).add(b)
                run = _run(perm + now, route, c, set(todo) - {marker}, outside)
                out.append(Stage("removal", tuple((r, after) for r in run), routes=(route,),
                                 label=f"carving layer {level + 1}: ({c[0]},{c[1]})"
                                 + (f" and {len(run) - 1} before it" if len(run) > 1 else "")))
                for r in run:
                    now[r[1], r[0]] -= 1
                    todo.remove(r)
                if after == 0:  # ground cleared: it joins the open ground
                    outside = _cleared(outside, perm + now, run)
            if not todo or todo == [marker]:
                got = (now, out)
                block = flows
                break
        if got is None:
            return (f"no way to take away the temporary block on ({todo[0][0]},{todo[0][1]}) "
                    f"at layer {level + 1} ({len(todo)} of the layer's {len(layer)} left)")
        left, out = got
        stages += out
        if left.sum() == 1 and left[marker[1], marker[0]] == 1:
            taken = _take(perm + left, marker, Structure(heights=perm + left).outside)
            if taken is None:
                return "no way to take away the marker's block last"
            stages.append(Stage("removal", ((marker, taken[1]),), routes=(taken[0],),
                                label="carving the marker's block"))
            left[marker[1], marker[0]] = 0
    return stages


def _joined_take(full: IntArray, todo: list[Site], marker: Site, outside: npt.NDArray[np.bool_],
                 avoid: Collection[tuple[Site, Site]]
                 ) -> tuple[tuple[tuple[Site, ...], int] | None, Site]:
    """The removal of a ground block of ``todo`` (standing at ``full``) beside the open ground
    (``outside``, padded) whose going leaves every other block of ``todo`` joined to the
    marker over what stands, the farthest from the marker first: robots find a removal
    path's start by walking round the marker's part (docs/helped.md, "A plan by
    construction", where the same order is used). ``(None, marker)`` where there is none."""
    from termesc.search.stages.helped import beside_outside

    standing = {(int(x), int(y)) for y, x in np.argwhere(full >= 1)}
    far = steps_within(standing, marker)
    left = set(todo) - {marker}
    for c in sorted(left, key=lambda c: (-far.get(c, 0), c[1], c[0])):
        if c not in far or not beside_outside(outside[1:-1, 1:-1], c):
            continue  # cut off already, or no door beside it
        if not (parts_nothing(c, standing) or keeps_joined(c, standing, left, marker)):
            continue
        taken = _take(full, c, outside, avoid) or _take(full, c, outside)
        if taken is not None and taken[0][0] in far:
            return taken, c
    return None, marker


def _cleared(outside: npt.NDArray[np.bool_], full: IntArray, cells: Iterable[Site]
             ) -> npt.NDArray[np.bool_]:
    """``outside`` (:attr:`Structure.outside` of the heights before, padded by one) once
    ``cells`` stand empty in ``full``: each that touches the open ground joins it, with the
    empty cells it reaches (the flood fill of the whole grid, only from where it changed)."""
    out = outside.copy()
    depth, width = full.shape
    rows = full.tolist()
    for x, y in cells:
        if rows[y][x] or not any(out[y + 1 + dy, x + 1 + dx] for dx, dy in OFFSETS):
            continue
        out[y + 1, x + 1] = True
        stack = [(x, y)]
        while stack:
            cx, cy = stack.pop()
            for dx, dy in OFFSETS:
                nx, ny = cx + dx, cy + dy
                if (0 <= nx < width and 0 <= ny < depth and not rows[ny][nx]
                        and not out[ny + 1, nx + 1]):
                    out[ny + 1, nx + 1] = True
                    stack.append((nx, ny))
    return out


def _depths(perm: IntArray) -> list[list[int]]:
    """How many steps each cell lies from the open ground over the design alone (steps of at
    most a block between its permanent heights); cells robots cannot walk to so, deeper than
    any."""
    outside = Structure(heights=perm).outside[1:-1, 1:-1]
    depth, width = perm.shape
    ys, xs = np.nonzero(outside)
    steps = _steps_from(perm.tolist(), zip(xs.tolist(), ys.tolist(), strict=True))
    return [[steps.get((x, y), depth * width) for x in range(width)] for y in range(depth)]


def _urgency(perm: IntArray, c: Site, level: int) -> tuple[bool, int]:
    """How soon ``c``'s block at ``level + 1`` should go in its layer: a cell losing its last
    temporary block, with few neighbours low enough ever to be a way onto it, first (its ways
    in close as the layer round it goes)."""
    depth, width = perm.shape
    ways = sum(1 for x, y in sides(c)
               if 0 <= x < width and 0 <= y < depth and int(perm[y, x]) <= level + 2)
    return int(perm[c[1], c[0]]) != level, ways


def _with_ground(heights: IntArray, temporary: IntArray, outside: npt.NDArray[np.bool_]
                 ) -> Structure:
    """The structure of ``heights`` and ``temporary`` whose open ground is ``outside``
    (padded by one, as :attr:`Structure.outside`): the outside of the full heights, known
    already (the flood fill is most of the carving's time otherwise)."""
    structure = Structure(heights=heights, temporary=temporary)
    structure.__dict__["outside"] = outside
    return structure


def _run(full: IntArray, route: tuple[Site, ...], c: Site, standing: set[Site],
         outside: npt.NDArray[np.bool_]) -> list[Site]:
    """The cells whose top blocks one removal path ``route`` takes: ``c`` and the cells of the
    layer (``standing``, at ``c``'s height) just before it on the route, as many as keep
    R0-R3 and stay out of trenches (at most RUN_MAX): robots take them from the last backwards,
    each stepping down onto the one after it, already taken."""
    at = route.index(c)
    height = int(full[c[1], c[0]])
    best = [c]
    for start in range(at - 1, max(at - RUN_MAX, 0) - 1, -1):
        cell = route[start]
        if cell not in standing or int(full[cell[1], cell[0]]) != height:
            break
        run = list(route[start:at + 1])
        mine = np.zeros_like(full)
        for x, y in run:
            mine[y, x] = 1
        low = full - mine
        if (first_problem(_with_ground(low, mine, outside), route) is not None
                or carried_in_trench(route, low, full)):
            break
        best = run
    return best


def _take(full: IntArray, c: Site, padded: npt.NDArray[np.bool_],
          avoid: Collection[tuple[Site, Site]] = frozenset()
          ) -> tuple[tuple[Site, ...], int] | None:
    """A removal path taking the top block of ``c`` (standing at ``full``), with the height
    it leaves: from a door beside the open ground (``padded``: ``full``'s
    :attr:`Structure.outside`) to ``c``, down onto a neighbour one lower and on to another
    door, the two ways sharing no cell, both walkable before and after, out of trenches; or
    None."""
    from termesc.search.stages.helped import beside_outside

    outside = padded[1:-1, 1:-1]
    depth, width = full.shape
    low = full.copy()
    low[c[1], c[0]] -= 1
    mine = np.zeros_like(full)
    mine[c[1], c[0]] = 1
    height = int(full[c[1], c[0]])
    structure = _with_ground(low, mine, padded)
    if height == 1:
        # the last block on the ground: carried off as the robot steps onto the ground
        route: tuple[Site, ...] = (c,)
        if (beside_outside(outside, c) and first_problem(structure, route) is None
                and not carried_in_trench(route, low, full)):
            return route, 0
        return None

    # cells robots may walk: standing before and after, in no trench at either height
    walkable = ((full >= 1) & (low >= 1) & ~trenches(low) & ~trenches(full)).tolist()
    # plain lists: the walks below ask these hundreds of thousands of times on a mesh
    before, after = full.tolist(), low.tolist()

    def cell(z: Site) -> bool:
        x, y = z
        return 0 <= x < width and 0 <= y < depth and walkable[y][x]

    def step(a: Site, b: Site) -> bool:
        (ax, ay), (bx, by) = a, b
        return (0 <= bx < width and 0 <= by < depth and walkable[by][bx]
                and -1 <= before[ay][ax] - before[by][bx] <= 1
                and -1 <= after[ay][ax] - after[by][bx] <= 1 and (a, b) not in avoid)

    touching = padded[:-2, 1:-1] | padded[2:, 1:-1] | padded[1:-1, :-2] | padded[1:-1, 2:]
    doors = [(int(x), int(y)) for y, x in zip(*np.nonzero((full == 1) & (low == 1) & touching),
                                               strict=True)]
    for w in sides(c):
        if not cell(w) or after[w[1]][w[0]] != height - 1:
            continue
        for way_in_first in (True, False):
            if way_in_first:
                up = shortest_way(doors, {c}, {w}, step)
                on = shortest_way([w], set(doors) - set(up), set(up), step) if up else None
            else:
                on = shortest_way([w], set(doors), {c}, step)
                up = (shortest_way([d for d in doors if d not in on], {c}, set(on), step)
                      if on else None)
            if not up or not on:
                continue
            route = (*up, *on)
            if (len(set(route)) == len(route) and first_problem(structure, route) is None
                    and not carried_in_trench(route, low, full)):
                return route, height - 1
    return None


#: The name of this kind of help in the document and the statistics.
FILL_HELP = "fill and carve"


def compile_filled(structure: Structure, options: CompileOptions) -> CompileResult:
    """A staged plan that fills and carves (see the module docstring), or why none: the
    plateau first, stopped after :data:`PLATEAU_SHARE` of the time (where it works its plan
    has fewer stages); where no build can reach it, the box and the envelope
    (:func:`_box_or_envelope` orders them); else the envelope with the rest; last the phases,
    where the design holds a basin."""
    from termesc.search.limits import time_cut
    from termesc.search.options import CompileResult
    from termesc.search.stages.helped import lower_bound
    from termesc.search.stages.sure import SURE_HELP, compile_sure, grown, sure_plan

    start = time.perf_counter()
    deadline = start + options.time_limit_s
    # the plan by construction first, in a share of the time: where it is found, it stands
    # by as the fallback (docs/helped.md, "A plan by construction"), and a share more is kept
    # for its switches
    keep = max(SURE_SHARE * options.time_limit_s, SURE_MIN_S)
    g = np.asarray(structure.heights, dtype=np.int64)
    perm_s, full_s, _ = grown(g)
    size = int((full_s - perm_s).sum())
    sure = (sure_plan(g, start + keep) if size <= SURE_MAX_BLOCKS else
            f"its fill would hold {size:,} temporary blocks, more than the {SURE_MAX_BLOCKS:,} "
            "it is made for")
    if not isinstance(sure, str):
        deadline -= max(keep, SURE_SWITCH_S * (len(sure.build) + len(sure.removal)))
    bound, each = lower_bound(structure)
    stats: dict[str, Any] = {"help": FILL_HELP, "lower_bound": bound, "part_bounds": each}
    reasons: list[str] = []
    heights = np.asarray(structure.heights, dtype=np.int64)
    basin = lowered_rims(np.pad(heights, 1)) is not None
    shapes = list(SHAPES)
    made: dict[str, Fill | None] = {}
    for shape in shapes:
        end = deadline
        if shape == "plateau":
            end = start + max(PLATEAU_SHARE * options.time_limit_s, PLATEAU_MIN_S)
        elif shape == "box" and "envelope" in shapes[shapes.index("box"):]:
            # the envelope keeps a share, and the phases after it where there is a basin
            end = time.perf_counter() + BOX_SHARE * (deadline - time.perf_counter())
        elif shape in ("box", "envelope") and basin:
            # a basin the envelope leaves dry inside: the phases get the rest after a share
            end = time.perf_counter() + ENVELOPE_SHARE * (deadline - time.perf_counter())
        elif shape == "phases" and not basin:
            continue
        found: CompileResult | str = (
            f"the {'capped phases' if shape == 'capped' else shape}: its time ran out")
        with time_cut(end - time.perf_counter()):
            found = (_phased(structure, options, end, stats, start) if shape == "phases"
                     else _capped(structure, options, end, stats, start) if shape == "capped"
                     else _filled(structure, options, shape, end, stats, start,
                                  made.get(shape)))
        if not isinstance(found, str):
            return found
        reasons.append(found)
        if shape == "plateau":  # only the shapes after it are moved
            _box_or_envelope(shapes, heights, isinstance(found, _Doomed), made)
    if not isinstance(sure, str):
        return compile_sure(structure, options, start, sure)
    reasons.append(f"{SURE_HELP}: {sure}")
    return CompileResult("gave_up", None, f"{FILL_HELP}: {'; '.join(reasons)}", "helped",
                         ["fill", "stages"], time.perf_counter() - start, stats)


def _box_or_envelope(shapes: list[str], heights: IntArray, doomed: bool,
                     made: dict[str, Fill | None]) -> None:
    """After the plateau: the box stays in ``shapes`` only where no build could reach the
    plateau (``doomed``), and comes before the envelope only where it needs at most
    :data:`BOX_RATIO` times the envelope's temporary blocks (counted before the rules lower
    them, which on a tall design's wide skirt takes seconds); ``made`` keeps the box's fill."""
    if "box" not in shapes:
        return
    shapes.remove("box")
    if not doomed:
        return
    boxed = fill(heights, "box")
    made["box"] = boxed
    top = int(heights.max(initial=0))
    padded = np.pad(heights, top + 2)
    skirt = int((lifted(padded) - padded).sum())
    later = boxed is None or int(boxed.temporary.sum()) > BOX_RATIO * skirt
    shapes.insert(shapes.index("envelope") + 1 if later and "envelope" in shapes
                  else shapes.index("plateau") + 1, "box")


def _filled(structure: Structure, options: CompileOptions, shape: str, end: float,
            stats: dict[str, Any], start: float, made: Fill | None = None
            ) -> CompileResult | str:
    """The plan filling ``structure`` with ``shape`` (its fill ``made``, where made already)
    by ``end``, or why not."""
    from dataclasses import replace

    from termesc.search.stages import build_stages
    from termesc.search.stages.helped import staged_result

    if made is None:
        made = fill(np.asarray(structure.heights, dtype=np.int64), shape)
    if made is None:
        return "the design has no site"
    perm, temp = made.permanent, made.temporary
    stuck = _unattachable(perm + temp, None, made.offset)
    if stuck:
        return _Doomed(f"the filled {shape} ({int(temp.sum())} temporary blocks): {stuck}")
    full = Structure(heights=perm, temporary=temp, name=structure.name, source=structure.source)
    if shape in ("plateau", "box"):
        # a round footprint's plateau: rows that widen with nothing beside their ends
        order = unordered(perm + temp, full.outer_perimeter)
        if order is not None:
            k, left, of = order
            return _Doomed(f"the filled {shape} ({int(temp.sum())} temporary blocks): no "
                            f"order raises {left} of the {of} sites of its level {k} (the "
                            f"peel from its ways down leaves them)")
    # the envelope's many levels are not weighed against the layer planner's: that would
    # take a third of its time, for a last resort
    built = build_stages(full, replace(options, time_limit_s=max(end - time.perf_counter(), 1.0)),
                         weigh=shape == "plateau")
    if isinstance(built, str):
        return (f"no staged build of the filled {shape} ({int(temp.sum())} temporary blocks): "
                f"{built}")
    stages, marker, note = built
    removals = carve(perm, temp, marker, end)
    if isinstance(removals, str):
        return f"the filled {shape}: {removals}"
    stats["staircases"] = 2 if shape in ("plateau", "box") else 0
    stats["fill"] = shape
    return staged_result(structure, options, stats, perm, temp, made.offset, stages, removals,
                         marker, note, start, FILL_HELP)


def _unattachable(full: IntArray, start: IntArray | None, offset: tuple[int, int]) -> str:
    """Why no build reaches ``full`` from ``start`` (:func:`unsupported`), in the design's
    coordinates (``offset``: where its (0, 0) lies in the fill's grid), or "" where nothing
    stands in the way."""
    found = unsupported(full, start)
    if found is None:
        return ""
    (x, y), k = found
    return (f"no robot can attach block {k} of the cell at ({x - offset[0]},{y - offset[1]}): "
            f"it needs two neighbours standing at {k - 1} or {k} then, one of them at "
            f"{k - 1} (a robot attaches a block from one after coming from the other), and "
            f"the fill cannot raise enough of them")


def _phased(structure: Structure, options: CompileOptions, end: float,
            stats: dict[str, Any], start: float) -> CompileResult | str:
    """The plan in two phases by ``end`` (docs/helped.md, "Phases"), or why not: first the
    design with its basins' rims lowered (:func:`lowered_rims`), on an apron of one block
    where the second phase's envelope stands, filled by its own envelope, built and carved
    down to that; then the design's envelope built from there and carved. The marker stands
    on the apron, where both phases leave one block, until the last stage."""
    from dataclasses import replace

    from termesc.search.stages import build_stages, marker_candidates
    from termesc.search.stages.helped import staged_result

    g = np.asarray(structure.heights, dtype=np.int64)
    second = envelope(g)
    perm = second.permanent
    full2 = perm + second.temporary
    rims = lowered_rims(perm)
    if rims is None:
        return "the phases: no basin to build inside first"
    first_design = np.maximum(rims, (full2 >= 1).astype(np.int64))
    first = envelope(first_design, pad=0)
    full1 = first.permanent + first.temporary
    for phase, stuck in (("first", _unattachable(full1, None, second.offset)),
                         ("second", _unattachable(full2, first.permanent, second.offset))):
        if stuck:
            return f"the phases: the {phase} phase's fill: {stuck}"
    # the marker: a block on the ground that both phases' fills leave at one block
    can = (perm == 0) & (full1 == 1) & (full2 == 1)
    one = Structure(heights=first.permanent, temporary=first.temporary, name=structure.name,
                    source=structure.source)
    markers = [m for m in marker_candidates(one) if can[m[1], m[0]]]
    if not markers:
        return "the phases: no ground cell both fills leave one block high for the marker"

    def share() -> CompileOptions:
        return replace(options, time_limit_s=max((end - time.perf_counter()) / 2, 1.0))

    not_first = [m for m in marker_candidates(one) if m not in markers]
    built = build_stages(one, share(), not_markers=not_first, weigh=False)
    if isinstance(built, str):
        return f"the phases: no staged build of the first phase: {built}"
    stages1, marker, note = built
    carved = carve(first.permanent, first.temporary, marker, end)
    if isinstance(carved, str):
        return f"the phases: the first phase: {carved}"
    two = Structure(heights=perm, temporary=second.temporary, name=structure.name,
                    source=structure.source)
    not_second = [m for m in marker_candidates(two) if m != marker]
    built = build_stages(two, share(), not_markers=not_second, weigh=False,
                         start=first.permanent)
    if isinstance(built, str):
        return f"the phases: no staged build of the second phase: {built}"
    stages2, _, note2 = built
    removals = carve(perm, second.temporary, marker, end)
    if isinstance(removals, str):
        return f"the phases: the second phase: {removals}"
    stats["staircases"] = 0
    stats["fill"] = "phases"
    # the temporary blocks: those each phase's carving takes away
    placed = (full1 - first.permanent) + second.temporary
    return staged_result(structure, options, stats, perm, placed, second.offset,
                         [*stages1, *carved, *stages2], removals, marker, note or note2,
                         start, FILL_HELP)


class _Doomed(str):
    """Why a fill was given up before its build was planned: no build can reach it (a block
    no robot can attach, a level with no order of raising). After the plateau, the box is
    tried then: its rows end at its sides, and it raises more of the design's neighbours."""


#: The shapes of the fill, in the order tried (:func:`fill`; the box only where no build can
#: reach the plateau), and the plan in phases (:func:`_phased`) where the design
#: holds a basin.
SHAPES = ("plateau", "box", "envelope", "phases", "capped")

#: How many times the envelope's temporary blocks the box may need and still be tried first:
#: its levels are flat, so it has fewer stages and sweeps, and builds faster (busted.STL: 2,306
#: blocks against 2,162, 995 stages against 1,689, 324,253 simulated steps against 506,695;
#: the teapot, at 1,205 against 428, builds slower by the box).
BOX_RATIO = 1.25
#: Share of the time left that the box gets where the envelope follows it (on cylinder.stl
#: it needs 12 to 21 s, with the faster walkways).
BOX_SHARE = 0.8
#: Share of the time left that the envelope gets where the phases may follow.
ENVELOPE_SHARE = 0.4
#: Share of fill and carve's time the plan by construction may take first (at least
#: SURE_MIN_S), and kept again for its switches where found: it takes 0.3 s on
#: angle_block.STL (9,238 temporary blocks) and 6.5 s on the samurai (8,773); on the
#: cylinder (272,544) it runs out of its share.
SURE_SHARE = 0.05
SURE_MIN_S = 2.0
#: Seconds kept per stage of the plan by construction for its switches, where that is more
#: than its share (the 20 mm cube's 2,731 stages take 4.7 s).
SURE_SWITCH_S = 0.002
#: Temporary blocks up to which the plan by construction is made (the cylinder's would hold
#: 272,544, and 35,619 stages).
SURE_MAX_BLOCKS = 20_000
#: Share of fill and carve's time the plateau gets (at least PLATEAU_MIN_S): where it works
#: it takes under a second on the benchmarks' mounds, where it fails (real meshes) it can take
#: all its time.
PLATEAU_SHARE = 0.15
PLATEAU_MIN_S = 2.0


#: Phases the plan in capped phases may have (each a fill of the whole design and its carving).
CAPPED_MAX = 6


def capped_targets(g: IntArray, shape: str = "box", lower: dict[int, int] | None = None
                   ) -> list[IntArray] | str:
    """The targets of a plan in capped phases (docs/helped.md, "Capped phases"), the last
    ``g`` itself, or why there are none: where the fill of what is left has a block no robot
    could attach (:func:`unsupported`, from the heights the phase starts at), at level ``k``,
    a phase first builds the design cut at ``k - 1``, with that cell (and each other cell
    that then fails at ``k`` or above) at its full height, while its neighbours stand lower
    and the blocks that help it can still be taken away. ``lower``: phase by phase, a cut
    below ``k - 1`` (:func:`_capped_phases`)."""
    state = np.zeros_like(g)
    targets: list[IntArray] = []
    for j in range(CAPPED_MAX):
        found = _unsupported_from(g, state, shape)
        if found is None:
            return [*targets, g]
        cell, k = found
        if not _on_design(g, cell):
            return (f"the capped phases: the box cannot get block {k} onto its own cell at "
                    f"({cell[0]},{cell[1]})")
        early = {cell}
        level = min(k - 1, (lower or {}).get(j, k - 1))
        cut = np.maximum(np.minimum(g, level), state)
        while True:
            target = cut.copy()
            for x, y in early:
                target[y, x] = g[y, x]
            again = _unsupported_from(target, state, shape)
            if again is None:
                break
            (x, y), k2 = again
            if not _on_design(g, (x, y)):
                return (f"the capped phases: the phase cut at {level} cannot raise block {k2} "
                        f"of the fill's cell at ({x},{y})")
            if k2 < k or (x, y) in early or len(early) >= int((g > 0).sum()):
                return (f"the capped phases: the phase cut at {level} cannot raise block "
                        f"{k2} of ({x},{y}) early")
            early.add((x, y))
        if (target == state).all():
            return "the capped phases: a phase adds nothing"
        targets.append(target)
        state = target
    return f"the capped phases: more than {CAPPED_MAX} phases"


def _on_design(g: IntArray, c: Site) -> bool:
    """Whether ``c`` is a site of the design ``g`` (not a cell of the fill round it)."""
    depth, width = g.shape
    return 0 <= c[0] < width and 0 <= c[1] < depth and int(g[c[1], c[0]]) > 0


def _unsupported_from(target: IntArray, state: IntArray, shape: str
                      ) -> tuple[Site, int] | None:
    """:func:`unsupported` for ``shape``'s fill of ``target`` built from ``state``, in the
    design's coordinates."""
    made = fill(target, shape, strict=True)
    if made is None:
        return None
    ox, oy = made.offset
    start = np.zeros_like(made.permanent)
    depth, width = target.shape
    start[oy:oy + depth, ox:ox + width] = state
    found = unsupported(made.permanent + made.temporary, start)
    if found is None:
        return None
    (x, y), k = found
    return (x - ox, y - oy), k


def _common_fill(target: IntArray, top: int, shape: str = "box") -> Fill | None:
    """``shape``'s fill of ``target`` (a plateau or a box) on the grid of a fill ``top`` high,
    its lanes those of that fill cut at its own top: every phase's lanes then end at the same
    feet, where the marker stands, and each phase's lanes stand below the next one's."""
    made = fill(target, shape, strict=True)
    if made is None:
        return None
    own = int(target.max())
    shift = top - own
    depth, width = made.permanent.shape
    perm = np.zeros((depth + 2 * shift, width), dtype=np.int64)
    full = np.zeros_like(perm)
    perm[shift:shift + depth] = made.permanent
    full[shift:shift + depth] = made.permanent + made.temporary
    ox, oy = made.offset
    oy += shift
    # the lanes: the one filled cell of the rows above and below the box
    rows = [y for y in range(full.shape[0]) if int((full[y] > 0).sum()) > 1]
    if not rows:
        return None
    first, last = min(rows), max(rows)
    for y0, step in ((first - 1, -1), (last + 1, 1)):
        xs = [int(v) for v in np.nonzero(full[y0] > 0)[0]] if 0 <= y0 < full.shape[0] else []
        if len(xs) != 1:
            continue
        x = xs[0]
        for k in range(1, top):
            yy = y0 + step * (k - 1)
            if 0 <= yy < full.shape[0]:
                full[yy, x] = min(top - k, own)
    return Fill(perm, full - perm, (ox, oy))


_Phases = tuple[list[Fill], list[IntArray], list[int], list[int]]


def _phases_for(g: IntArray, lower: dict[int, int]) -> _Phases | str:
    """The capped phases of ``g`` with the caps ``lower`` asks (:func:`capped_targets`): each
    phase's fill on the common grid, its full heights, the height its carving goes down to
    (all but the last) and its cap; or why there are none."""
    top = int(g.max())
    targets = capped_targets(g, lower=lower)
    if isinstance(targets, str):
        return targets
    if len(targets) < 2:
        return "the capped phases: none needed (the box has no block no robot could attach)"
    made = [_common_fill(t, top) for t in targets]
    fills = [f for f in made if f is not None]
    if len(fills) < len(made):
        return "the capped phases: a phase's fill has no lanes"
    fulls = [f.permanent + f.temporary for f in fills]
    cuts = [_cut(fills[j].permanent, fulls[j], fulls[j + 1]) for j in range(len(fills) - 1)]
    return fills, fulls, cuts, [_cap_of(t, g) for t in targets[:-1]]


def _capped_phases(g: IntArray, end: float) -> _Phases | str:
    """The phases of the plan in capped phases for the design ``g`` (:func:`_phases_for`), or
    why there are none. A phase whose carving must go below its cap would leave the design
    standing above what the next phase builds on, a wall round every cell it refills, so
    that phase is cut lower, one phase at a time, until the carvings keep to the caps. Where
    a cut would come below 2, a cap does not come down, no such phases exist, or ``end``
    passes first, the phases are taken as first found."""
    first = _phases_for(g, {})
    if isinstance(first, str):
        return first
    current: _Phases = first
    lower: dict[int, int] = {}
    while time.perf_counter() < end:
        cuts, caps = current[2], current[3]
        low = [j for j, cap in enumerate(caps) if cuts[j] < cap]
        if not low:
            return current
        j = low[0]
        if cuts[j] < 2 or cuts[j] >= lower.get(j, caps[j] + 1):
            break
        lower[j] = cuts[j]
        again = _phases_for(g, lower)
        if isinstance(again, str):
            break
        current = again
    return first


def _cut(perm: IntArray, full: IntArray, after: IntArray) -> int:
    """The height a phase's carving goes down to everywhere (``perm``: its target, ``full``:
    its fill's heights, ``after``: the next phase's): the lowest any cell must come down to,
    for the next phase fills it lower. The carving takes layers from the top, starting beside
    the lanes, so it cannot dig a pit in what it keeps."""
    kept = _kept(perm, full, after)
    return int(kept[kept < full].min()) if (kept < full).any() else int(full.max())


def _kept(perm: IntArray, full: IntArray, after: IntArray) -> IntArray:
    """What of a phase's fill (``full``, over its target ``perm``) the next phase's fill
    (``after``) stands on: each cell at the lower of the two, and never below the target."""
    return np.maximum(perm, np.minimum(full, after))


def _cap_of(target: IntArray, g: IntArray) -> int:
    """The height a phase's ``target`` cuts the design ``g`` at (its cells raised early
    aside)."""
    below = target[target < g]
    return int(below.max()) if below.size else int(g.max())


def _capped(structure: Structure, options: CompileOptions, end: float,
            stats: dict[str, Any], start: float) -> CompileResult | str:
    """The plan in capped phases by ``end`` (docs/helped.md, "Capped phases"), or why not:
    each phase's box built from the heights the one before left and carved down to what the
    next one builds on (:func:`_capped_phases`); the marker stands at the foot of the lanes,
    which every phase leaves one block high, until the last stage."""
    from dataclasses import replace

    from termesc.errors import TermescError
    from termesc.search import verify_staged_result
    from termesc.search.stages import build_stages, marker_candidates
    from termesc.search.stages.helped import staged_result

    g = np.asarray(structure.heights, dtype=np.int64)
    planned = _capped_phases(g, end)
    if isinstance(planned, str):
        return planned
    fills, fulls, cuts, _ = planned
    last = fills[-1]
    offset = last.offset
    whole = Structure(heights=last.permanent, temporary=last.temporary, name=structure.name,
                      source=structure.source)
    feet = [m for m in marker_candidates(whole) if all(int(f[m[1], m[0]]) == 1 for f in fulls)]
    if not feet:
        return "the capped phases: no lane foot every phase leaves one block high"
    marker = feet[0]
    stages: list[Stage] = []
    placed = np.zeros_like(last.permanent)
    state: IntArray | None = None
    note = ""
    for j, made in enumerate(fills):
        perm, full = made.permanent, fulls[j]
        phase = Structure(heights=perm, temporary=full - perm, name=structure.name,
                          source=structure.source)
        share = replace(options, time_limit_s=max((end - time.perf_counter())
                                                  / (len(fills) - j), 1.0))
        others = [m for m in marker_candidates(phase) if m != marker]
        built = build_stages(phase, share, not_markers=others, weigh=False, start=state)
        if isinstance(built, str):
            return f"the capped phases: no staged build of phase {j + 1}: {built}"
        stages_j, used, note_j = built
        if used != marker:
            return f"the capped phases: phase {j + 1} put its marker elsewhere"
        note = note or note_j
        # carved down to what the next phase builds on: its blocks stay where it fills them
        # as high, the marker's among them
        if j == len(fills) - 1:
            floor = perm
        else:
            floor = np.maximum(perm, np.minimum(_kept(perm, full, fulls[j + 1]), cuts[j]))
            # the marker's block stays for the phases after, where the carving goes down to
            # the ground (a cell the next phase leaves empty)
            floor[marker[1], marker[0]] = 1
        carved = carve(floor, full - floor, marker, end)
        if isinstance(carved, str):
            return f"the capped phases: phase {j + 1}: {carved}"
        placed += full - floor
        if j == len(fills) - 1:
            stats["staircases"] = 0
            stats["fill"] = "capped phases"
            stats["phases"] = len(fills)
            result = staged_result(structure, options, stats, perm, placed, offset,
                                   [*stages, *stages_j], carved, marker, note, start, FILL_HELP)
            # the newest of the shapes: a rule its phases break is reported as a reason, so
            # that the plan by construction still gets its turn
            try:
                assert result.staged is not None
                verify_staged_result(result.staged, options)
            except TermescError as refused:
                return f"the capped phases: the verifier refused the plan ({refused.message})"
            return result
        stages += [*stages_j, *carved]
        state = floor
    return "the capped phases: no phase"
