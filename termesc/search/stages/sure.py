"""The sure plan: a plan built by construction for every design of a class, never by search.

docs/helped.md ("A plan by construction") states the theorem and proves it; this module is
that proof's construction, step for step. For a design ``t`` of greatest height ``H`` on a
grid grown by ``max(H, 2)`` cells of ground on every side, let ``R`` be the grid less its
outermost ring and ``F = max(E, 1 on R)``, where ``E(x) = max over sites s of t(s) - |x - s|`` (the
envelope). ``F`` is at least the design, no two neighbours differ by more than a block, and
``R``'s border and the ring round it stand at 1 and 0. The plan:

1. **Level 1**: one stage, a single path from the marker at ``R``'s north-west corner
   snaking along ``R``'s rows, lays ``R``'s first level.
2. **Levels 2 and up**: one stage per level and row, a straight path along the row of ``R``
   from its west door to its east door, raising the row's cells of that level from west to
   east. Every state is walkable everywhere, and all those routes run east, so they have no
   cycle between them.
3. **Layers from the top down to 2**: at layer ``m`` the cells whose temporary blocks reach
   ``m`` come down: first along whole rows and columns that stand in cells of design height
   at most ``m`` (:func:`_lines`), then the rest one at a time, in the order of a walk from
   the cells already at ``m - 1`` (so each has a neighbour one lower to step down onto),
   each by a removal path from one door of ``R``'s border to the cell, down onto that
   neighbour and on to another door, the two ways sharing no cell (:func:`two_ways`), over
   the cells of design height at most ``m`` (which stay walkable everywhere while the layer
   comes down).
4. **Layer 1**: the ground's blocks, each carried off as the robot steps onto the open ground
   beside it, in an order that keeps the blocks still to go joined to the marker
   (:func:`_ground_order`), the marker's last.

It works whenever the design keeps three conditions, checked by :func:`outside_class` (the
first two) and as the carving goes (the third): no cell of ``R`` lies between two
neighbours on one axis more than 2 above it (*no trench*), no cell of ``R`` holds water (every
cell has a way to the grid's edge over cells no higher than itself), and each removal's two
ways exist (*two ways*: the edge from the cell to its lower neighbour lies in a biconnected
block, with the open ground, of the cells of design height at most ``m``).
"""

from __future__ import annotations

import itertools
import time
from collections import deque
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

from termesc.plans.staged import Stage
from termesc.search.stages.surface import (
    keeps_joined,
    lifted,
    parts_nothing,
    shortest_way,
    sides,
    spill,
    trenches,
)
from termesc.structure import Site, Structure, steps_within
from termesc.wording import count_text

if TYPE_CHECKING:
    from termesc.search.options import CompileOptions, CompileResult

IntArray = npt.NDArray[np.int64]
#: The name of this plan in the document and the statistics.
SURE_HELP = "plan by construction"


@dataclass(frozen=True)
class SurePlan:
    """The sure plan of a design: its grid's permanent and temporary heights, where the
    design's (0, 0) lies in that grid, the marker, and the build and removal stages."""

    permanent: IntArray
    temporary: IntArray
    offset: tuple[int, int]
    marker: Site
    build: list[Stage]
    removal: list[Stage]


def grown(g: IntArray) -> tuple[IntArray, IntArray, int]:
    """The design ``g`` on its grown grid, the fill ``F`` there, and the pad."""
    pad = max(int(g.max(initial=0)), 2)  # the marker at (1, 1) on the ground
    perm = np.pad(g, pad)
    inner = np.zeros_like(perm)
    inner[1:-1, 1:-1] = 1
    return perm, np.maximum(lifted(perm), inner), pad


def outside_class(g: IntArray) -> str:
    """Why the design ``g`` is not of the sure plan's class (a trench or a cell holding water,
    in the design's coordinates), or "" where it is (the third condition, two ways, is
    checked as the plan is made)."""
    if not (g > 0).any():
        return "the design has no site"
    perm, _, pad = grown(g)
    inner = np.zeros(perm.shape, dtype=bool)
    inner[1:-1, 1:-1] = True
    for name, cells in (("lies in a trench (between two neighbours on one axis more than 2 "
                         "above it)", trenches(perm) & inner),
                        ("holds water (every way from it to the open ground climbs above it)",
                         (spill(perm) > perm) & inner)):
        found = np.argwhere(cells)
        if len(found):
            y, x = (int(v) for v in found[0])
            return f"the cell at ({x - pad},{y - pad}) {name}"
    return ""


def sure_plan(g: IntArray, deadline: float | None = None) -> SurePlan | str:
    """The sure plan of the design ``g`` (see the module docstring), or why the design is not
    of its class, or that ``deadline`` (a :func:`time.perf_counter` time) came first."""
    why = outside_class(g)
    if why:
        return why
    perm, full, pad = grown(g)
    marker = (1, 1)
    build = _build(full, marker)
    removal = _carve(perm, full, marker, deadline, pad)
    if isinstance(removal, str):
        return removal
    if _over(deadline):
        return "time limit while making it"
    return SurePlan(perm, full - perm, (pad, pad), marker, build, removal)


def _build(full: IntArray, marker: Site) -> list[Stage]:
    """Level 1 by a snake over ``R`` from ``marker`` (its north-west corner), then each
    higher level row by row along straight paths from the west door to the east door."""
    depth, width = full.shape
    xs = range(1, width - 1)
    snake: list[Site] = []
    for i, y in enumerate(range(1, depth - 1)):
        snake += [(x, y) for x in (xs if i % 2 == 0 else reversed(xs))]
    assert snake[0] == marker
    stages = [_path_stage(snake, [(c, 1) for c in snake[1:]], "level 1: the ground of the plan")]
    rows = full.tolist()
    for level in range(2, int(full.max()) + 1):
        for y in range(1, depth - 1):
            raised = [((x, y), level) for x in xs if rows[y][x] >= level]
            if raised:
                stages.append(_path_stage([(x, y) for x in xs], raised,
                                          f"level {level}: row {y}"))
    return stages


def _path_stage(path: list[Site], heights: list[tuple[Site, int]], label: str) -> Stage:
    return Stage("path", tuple(heights), entry=path[0], exits=(path[-1],),
                 edges=tuple(itertools.pairwise(path)), path=tuple(path),
                 label=label)


def _carve(perm: IntArray, full: IntArray, marker: Site, deadline: float | None, pad: int
           ) -> list[Stage] | str:
    """The removal stages of steps 3 and 4 of the module docstring, or where the third
    condition (two ways) fails (in the design's coordinates: ``pad`` cells in from the
    grid's), or that ``deadline`` came first."""
    depth, width = full.shape
    now = full.copy()
    stages: list[Stage] = []
    doors = {(x, y) for x in range(1, width - 1) for y in (1, depth - 2)} | {
        (x, y) for y in range(1, depth - 1) for x in (1, width - 2)}
    for m in range(int(full.max()), 1, -1):
        if _over(deadline):
            return f"time limit while planning the removal of its temporary blocks, at layer {m}"
        layer = {(int(x), int(y)) for y, x in np.argwhere((full >= m) & (perm < m))}
        if not layer:
            continue
        low = {(int(x), int(y)) for y, x in np.argwhere(perm <= m)
               if 0 < x < width - 1 and 0 < y < depth - 1}
        stages += _lines(now, layer, low, m)
        # the walk from the cells already one lower: each cell steps down onto its parent
        parent: dict[Site, Site] = {}
        queue: deque[Site] = deque()
        for c in sorted(layer, key=lambda c: (c[1], c[0])):
            for z in sides(c):
                if z in low and z not in layer and now[z[1], z[0]] == m - 1:
                    parent[c] = z
                    queue.append(c)
                    break
        order: list[Site] = []
        while queue:
            c = queue.popleft()
            order.append(c)
            for z in sides(c):
                if z in layer and z not in parent:
                    parent[z] = c
                    queue.append(z)
        if len(order) != len(layer):
            x, y = min(layer - set(order), key=lambda c: (c[1], c[0]))
            return (f"no cell one lower beside ({x - pad},{y - pad}) at layer {m}: water "
                    "stands there")
        for c in order:
            if _over(deadline):
                blocks = count_text(int((full - perm).sum()))
                return (f"time limit while planning the removal of its {blocks} temporary "
                        f"blocks, at layer {m}")
            ways = two_ways(low, doors, c, parent[c])
            if ways is None:
                return (f"no two ways that share no cell to take the temporary block at "
                        f"({c[0] - pad},{c[1] - pad}) of layer {m}")
            into, out = ways
            now[c[1], c[0]] = m - 1
            stages.append(Stage("removal", ((c, m - 1),), routes=((*into, *out[::-1]),),
                                label=f"carving layer {m}: ({c[0]},{c[1]})"))
    # layer 1: the ground's blocks from the outside in, the marker's last
    ground = {(int(x), int(y)) for y, x in np.argwhere((full >= 1) & (perm == 0))}
    inside = {(x, y) for x in range(1, width - 1) for y in range(1, depth - 1)}
    found = _ground_order(ground, inside, marker, pad)
    if isinstance(found, tuple):
        x, y = found
        return f"the ground at ({x - pad},{y - pad}) is closed in: water stands there"
    if isinstance(found, str):
        return found
    stages += [_ground_stage(c, "carving layer 1") for c in found]
    stages.append(_ground_stage(marker, "carving the marker's block"))
    return stages


def _over(deadline: float | None) -> bool:
    return deadline is not None and time.perf_counter() > deadline


def _ground_order(ground: set[Site], standing: set[Site], marker: Site, pad: int = 0
                  ) -> list[Site] | Site | str:
    """The order in which layer 1 takes the ground's blocks (``ground``, the marker's left
    out), each beside the open ground when its turn comes (outside ``standing``, the cells
    standing at least 1 high, which it updates), or a ground cell no order reaches. Of the
    cells beside the open ground it takes the one farthest from the marker whose going
    leaves every ground block still to go joined to the marker over what stands: robots
    find a removal path's start by walking round the part the marker stands in (the
    verifier's E655). Where no cell's going does, why (in the design's coordinates, the grid
    grown by ``pad``)."""
    far = steps_within(standing, marker)
    left = ground - {marker}
    beside = {c for c in left if any(z not in standing for z in sides(c))}
    order: list[Site] = []
    while left:
        if not beside:
            return min(left, key=lambda c: (c[1], c[0]))
        ranked = sorted(beside, key=lambda c: (-far.get(c, 0), c[1], c[0]))
        pick = next((c for c in ranked if parts_nothing(c, standing)
                     or keeps_joined(c, standing, left, marker)), None)
        if pick is None:
            x, y = ranked[0]
            return (f"no ground block beside the open ground can go and leave the rest joined "
                    f"to the marker (robots find a removal's start by walking round the "
                    f"marker's part): ({x - pad},{y - pad}) would cut some off")
        order.append(pick)
        left.discard(pick)
        beside.discard(pick)
        standing.discard(pick)
        beside.update(z for z in sides(pick) if z in left)
    return order




def _lines(now: IntArray, layer: set[Site], low: set[Site], m: int) -> list[Stage]:
    """Removal stages of layer ``m`` along whole rows and columns of ``R`` that stand in
    ``low`` (every cell of design height at most ``m``), one per line and way along it: the
    cells of ``layer`` in runs that end beside a cell one lower, taken from that end back, as
    robots do walking the line from door to door. Each is the one-block removals of its run
    with the line as their removal path, in one stage. ``now`` and ``layer`` lose the cells
    taken."""
    depth, width = now.shape
    lines = [[(x, y) for x in range(1, width - 1)] for y in range(1, depth - 1)]
    lines += [[(x, y) for y in range(1, depth - 1)] for x in range(1, width - 1)]
    stages: list[Stage] = []
    for line in lines:
        if not layer.intersection(line) or not low.issuperset(line):
            continue
        for way in (line, line[::-1]):
            taken: list[Site] = []
            for c, after in zip(way[-2::-1], way[:0:-1], strict=True):
                if c in layer and (now[after[1], after[0]] == m - 1 or after in taken):
                    taken.append(c)
            if not taken:
                continue
            for x, y in taken:
                now[y, x] = m - 1
            layer.difference_update(taken)
            (x0, y0), (x1, y1) = way[0], way[-1]
            stages.append(Stage("removal", tuple((c, m - 1) for c in taken), routes=(tuple(way),),
                                label=f"carving layer {m}: {count_text(len(taken))} "
                                      f"block{'s' * (len(taken) != 1)} from ({x0},{y0}) "
                                      f"to ({x1},{y1})"))
    return stages


def _ground_stage(c: Site, label: str) -> Stage:
    return Stage("removal", ((c, 0),), routes=((c,),), label=f"{label}: ({c[0]},{c[1]})")


def two_ways(cells: set[Site], doors: set[Site], c: Site, y: Site
             ) -> tuple[list[Site], list[Site]] | None:
    """Two ways over ``cells`` from ``doors`` that share no cell, one ending at ``c`` and not
    through ``y``, the other ending at ``y`` and not through ``c`` (each from its door to its
    end), or None where there are none: a shortest way from ``y`` and one to ``c`` round it,
    else a flow of two through cells of capacity one, which finds them whenever they exist
    (Menger's theorem)."""
    if c not in cells or y not in cells:
        return None
    # most often a shortest way from ``y`` and then one to ``c`` round it do
    out = shortest_way([y], doors, {c}, lambda _, b: b in cells)
    if out is not None:
        into = shortest_way(sorted(doors - set(out)), {c}, {y, *out}, lambda _, b: b in cells)
        if into is not None:
            return into, out[::-1]
    # each cell a node "in" (2 * i) and "out" (2 * i + 1); the source and the sink two more
    index = {z: i for i, z in enumerate(sorted(cells))}
    source, sink = 2 * len(index), 2 * len(index) + 1
    cap: dict[int, dict[int, int]] = {}

    def edge(a: int, b: int) -> None:
        cap.setdefault(a, {})[b] = 1
        cap.setdefault(b, {}).setdefault(a, 0)

    for z, i in index.items():
        if z not in (c, y):
            edge(2 * i, 2 * i + 1)
            for w in sides(z):
                if w in index:
                    edge(2 * i + 1, 2 * index[w])
        if z in doors and z not in (c, y):
            edge(source, 2 * i)
    for end in (c, y):
        edge(2 * index[end], sink)
        if end in doors:
            edge(source, 2 * index[end])
    for _ in range(2):
        came: dict[int, int] = {source: source}
        todo = deque([source])
        while todo and sink not in came:
            a = todo.popleft()
            for b, left in cap.get(a, {}).items():
                if left > 0 and b not in came:
                    came[b] = a
                    todo.append(b)
        if sink not in came:
            return None
        b = sink
        while b != source:
            a = came[b]
            cap[a][b] -= 1
            cap[b][a] += 1
            b = a
    cells_of = {i: z for z, i in index.items()}
    ways: dict[Site, list[Site]] = {}
    for first, left in cap[source].items():
        if left:
            continue
        way, node = [], first
        while node != sink:
            if node % 2 == 0:
                way.append(cells_of[node // 2])
            node = next(b for b, rest in cap[node].items()
                        if rest == 0 and _forward(node, b, sink))
        ways[way[-1]] = way
    return ways[c], ways[y]


def _forward(a: int, b: int, sink: int) -> bool:
    """Whether ``a -> b`` is an edge of the flow network as built (not a reverse one): from a
    cell's "in" to its "out", from an "out" to another cell's "in", or into the sink."""
    return (b == sink or (a % 2 == 0 and b == a + 1)
            or (a % 2 == 1 and b % 2 == 0 and b != a - 1))


def compile_sure(structure: Structure, options: CompileOptions, start: float | None = None,
                 made: SurePlan | str | None = None) -> CompileResult:
    """The sure plan of ``structure`` (``made``, where made already) as a compile result
    (found, with its switches), or "gave up" with why the design is not of its class;
    ``start``: when the compile began (its time is counted from there)."""
    from termesc.search.options import CompileResult
    from termesc.search.stages.helped import lower_bound, staged_result

    start = time.perf_counter() if start is None else start
    bound, each = lower_bound(structure)
    stats: dict[str, Any] = {"help": SURE_HELP, "lower_bound": bound, "part_bounds": each}
    if made is None:
        made = sure_plan(np.asarray(structure.heights, dtype=np.int64),
                         start + options.time_limit_s)
    if isinstance(made, str):
        return CompileResult("gave_up", None, f"{SURE_HELP}: {made}", "helped",
                             ["construction"], time.perf_counter() - start, stats)
    stats["staircases"] = 0
    stats["fill"] = "construction"
    return staged_result(structure, options, stats, made.permanent, made.temporary,
                         made.offset, made.build, made.removal, made.marker, "", start,
                         SURE_HELP)
