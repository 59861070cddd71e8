"""The world of a whole plan, read for one run: every site any stage uses, with each stage's
routes and targets.

A *plan* is a staged structpath (format 1.2/1.3), a structpath with a removal plan (format
1.1/1.3: a build stage, then a removal stage) or a plain structpath (one build stage). Its
sites are the cells any stage raises above the ground; robots on the ground walk one ring
round all of them (docs/simulation.md), so a stage's entry and exits and a removal path's ends
get doors on that ring. The marker is stage 1's entry; the signal station of the sensed
hand-over is at its foot, the ring cell robots climb onto it from.

Sites are numbered in row-major order. A stage keeps only what robots on it need, keyed by site
number: targets (a build stage's heights; a removal stage's floor, the heights it leaves), the
successors, predecessors and split chances of its structpath, its removal paths, and the sites
it changes with the heights it leaves there.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from functools import cached_property
from typing import Any

import numpy as np

from termesc.errors import InputError
from termesc.simulate.removal_plan import _route_door
from termesc.simulate.world import (
    DIRECTIONS,
    Cell,
    World,
    _erase_loops,
    _outside_mask,
    _walk_and_doors,
    opposite_sites,
    ring_places,
    ring_tour,
)

Routes = tuple[tuple[int, ...], ...]


@dataclass(frozen=True, eq=False)
class StageRoutes:
    """One stage as robots walk it (site numbers of the plan's world)."""

    index: int
    kind: str  # "path", "graph" or "removal"
    label: str
    #: build: route site -> its target in the stage; removal: route site -> the floor (blocks
    #: above it are the stage's to take)
    targets: dict[int, int]
    changed: tuple[tuple[int, int], ...]  # (site, height the stage leaves) where it changes
    succ: dict[int, tuple[int, ...]]
    pred: dict[int, tuple[int, ...]]
    #: where a build stage splits with the document's chances: the running sums (engine.pick)
    cumulative: dict[int, tuple[float, ...]]
    entry: int  # a build stage's entry (-1 for a removal)
    entry_pos: int  # the ring position robots climb onto the entry from
    exit_pos: dict[int, int]  # exit site -> the ring position beside it
    routes: Routes = ()  # a removal stage's paths, walked in order
    route_entry_pos: tuple[int, ...] = ()
    route_exit_pos: tuple[int, ...] = ()

    @property
    def is_build(self) -> bool:
        return self.kind != "removal"

    def route_edges(self) -> list[tuple[int, int]]:
        """The edges robots walk in the stage: its structpath's, or each removal path's."""
        if self.is_build:
            return [(a, b) for a, heads in self.succ.items() for b in heads]
        return [(r[i], r[i + 1]) for r in self.routes for i in range(len(r) - 1)]

    @property
    def length(self) -> int:
        """Sites on its routes (a removal's paths counted each)."""
        return len(self.targets) if self.is_build else sum(len(r) for r in self.routes)


@dataclass(frozen=True, eq=False)
class PlanWorld:
    """Every site of a plan, the ground ring round them, and the stages in order."""

    name: str
    width: int
    depth: int
    coords: tuple[Cell, ...]
    #: per site ((west, east), (north, south)) neighbours (site number or -1)
    opposite: tuple[tuple[tuple[int, int], tuple[int, int]], ...]
    tour: tuple[Cell, ...]
    marker: int
    marker_pos: int
    start: tuple[int, ...]  # heights before stage 1: the marker only
    final: tuple[int, ...]  # the heights the last stage leaves: the design
    stages: tuple[StageRoutes, ...]
    #: the document's hand-over: "sensed" with ``switches``, or "barrier" (switches empty)
    handover: str
    switches: tuple[str, ...]
    #: what the plan was read from: "stages", "removal" (format 1.1) or "structpath"
    source: str
    #: format 1.1: the removal's hand-over protocol as the document names it
    removal_handover: str | None = None

    @property
    def sites(self) -> int:
        return len(self.coords)

    @property
    def blocks_expected(self) -> int:
        """Blocks robots place over the whole plan (every stage's rises)."""
        return self._moves[0]

    @property
    def blocks_taken(self) -> int:
        """Blocks robots take away over the whole plan (every removal's drops)."""
        return self._moves[1]

    @cached_property
    def _moves(self) -> tuple[int, int]:
        placed = taken = 0
        before = list(self.start)
        for stage in self.stages:
            for s, end in stage.changed:
                placed += max(end - before[s], 0)
                taken += max(before[s] - end, 0)
                before[s] = end
        return placed, taken


def stuck_limit(world: PlanWorld, cache_distance_steps: int) -> int:
    """Consecutive waiting steps after which a robot is reported stuck (as for a build)."""
    return 2 * (world.sites + len(world.tour) + cache_distance_steps) + 100


def _trip(world: PlanWorld, stage: StageRoutes, cache_distance_steps: int) -> int:
    """A generous trip on ``stage``: its routes walked twice, the ring round twice, the cache."""
    return 2 * stage.length + 2 * len(world.tour) + cache_distance_steps + 8


def step_limit(world: PlanWorld, robots: int, cache_distance_steps: int) -> int:
    """Four times what one robot alone could need, stage by stage (every block a full trip,
    every robot a trip to find the stage complete, a sweep of every route), as for a build."""
    total = 1000 + 10 * robots
    before = list(world.start)
    for stage in world.stages:
        blocks = 0
        for s, end in stage.changed:
            blocks += abs(end - before[s])
            before[s] = end
        trip = _trip(world, stage, cache_distance_steps)
        routes = max(len(stage.routes), 1)
        total += 4 * (blocks + 1) * trip + 4 * (robots + 1) * routes * trip
    return total


def quiet_limit(world: PlanWorld, cache_distance_steps: int) -> int:
    """Steps with no block placed or taken, no pad set and no switch after which nothing
    will change any more (robots circulate for ever): longer than any sweep can take."""
    sweep = sum(max(len(s.routes), 1) * _trip(world, s, cache_distance_steps)
                for s in world.stages)
    return 4 * stuck_limit(world, cache_distance_steps) + 4 * sweep


def _fail(message: str, pointer: str) -> InputError:
    return InputError("E403", f"plan does not fit together at {pointer}: {message}",
                      details={"pointer": pointer})


def _single_successor_map(pairs: Sequence[tuple[int, int]]) -> tuple[
        dict[int, tuple[int, ...]], dict[int, tuple[int, ...]]]:
    succ: dict[int, list[int]] = {}
    pred: dict[int, list[int]] = {}
    for a, b in pairs:
        succ.setdefault(a, []).append(b)
        pred.setdefault(b, []).append(a)
        succ.setdefault(b, [])
        pred.setdefault(a, [])
    return ({k: tuple(v) for k, v in succ.items()}, {k: tuple(v) for k, v in pred.items()})


def _has_cycle(succ: dict[int, tuple[int, ...]]) -> bool:
    indegree = dict.fromkeys(succ, 0)
    for heads in succ.values():
        for b in heads:
            indegree[b] += 1
    queue = [s for s, d in indegree.items() if d == 0]
    seen = 0
    while queue:
        s = queue.pop()
        seen += 1
        for b in succ[s]:
            indegree[b] -= 1
            if indegree[b] == 0:
                queue.append(b)
    return seen != len(succ)


def _cumulative(succ: dict[int, tuple[int, ...]], chances: dict[tuple[int, int], float]
                ) -> dict[int, tuple[float, ...]]:
    """Running sums of the chances out of each split (scaled to 1, the last exactly 1)."""
    out: dict[int, tuple[float, ...]] = {}
    for a, heads in succ.items():
        if len(heads) < 2 or not chances:
            continue
        values = [chances[(a, b)] for b in heads]
        total = sum(values)
        running: list[float] = []
        acc = 0.0
        for v in values:
            acc += v / total
            running.append(acc)
        running[-1] = 1.0
        out[a] = tuple(running)
    return out


class _Doors:
    """Ring positions beside sites of the plan: straight on from a route where that cell is on
    the ring, else the first ring cell beside it (as docs/simulation.md's doors)."""

    def __init__(self, full: Sequence[Cell], walk: Sequence[Cell], coords: Sequence[Cell]):
        self.coords = coords
        self.places = ring_places(full, walk)
        self.kept = set(walk)

    def at(self, site: int, towards: int | None, what: str, pointer: str,
           start: Any = None) -> int:
        """The walk position of ``site``'s door; with a removal stage's ``start`` heights, a
        site beside ground that earlier stages cleared inside the ring is served from the
        ring cell nearest it through that ground (docs/simulation.md, "Plans", the world)."""
        end = self.coords[site]
        pos = _route_door(end, None if towards is None else self.coords[towards], self.places,
                          self.kept)
        if pos is None and start is not None:
            pos = self._through_cleared(end, start)
        if pos is None:
            raise _fail(f"{what} {list(end)} has no empty ground cell beside it outside the "
                        "structure", pointer)
        return pos


    def _through_cleared(self, end: Cell, start: Any) -> int | None:
        """The walk position of the first ring cell reached from ``end`` over ground empty
        at ``start`` and open to the outside, or None."""
        depth, width = start.shape
        open_ground = _outside_mask(np.asarray(start, dtype=np.int64))[1:-1, 1:-1]

        def ground(c: Cell) -> bool:
            return 0 <= c[0] < width and 0 <= c[1] < depth and bool(open_ground[c[1], c[0]])

        queue = [z for z in ((end[0] + dx, end[1] + dy) for dx, dy in DIRECTIONS) if ground(z)]
        seen = set(queue)
        for c in queue:
            for dx, dy in DIRECTIONS:
                z = (c[0] + dx, c[1] + dy)
                if z in self.places:
                    return self.places[z]
                if z not in seen and ground(z):
                    seen.add(z)
                    queue.append(z)
        return None


def _ground(grid: Any, marker: Cell, marker_next: Cell | None, coords: tuple[Cell, ...]
            ) -> tuple[list[Cell], int, _Doors]:
    """The ring walk (rotated as docs/simulation.md says for the marker), the marker's door,
    and the doors of everything else."""
    depth, width = grid.shape
    full = ring_tour(grid, width, depth)
    index = {c: i for i, c in enumerate(coords)}
    walked = _walk_and_doors(full, _erase_loops(list(full)), coords, index[marker], (),
                             None if marker_next is None else index[marker_next], {})
    if isinstance(walked, int):
        raise _fail(f"the marker {list(marker)} has no empty ground cell beside it outside the "
                    "structure: robots could not climb onto it", "/stages/0/entry")
    walk, marker_pos, _ = walked
    return walk, marker_pos, _Doors(full, walk, coords)


def plan_of_world(world: World) -> PlanWorld:
    """A structpath (format 1.0/1.1) as a plan: its build, then its removal if it has one."""
    coords = world.coords
    n = world.sites
    succ = dict(enumerate(world.succ))
    pred = dict(enumerate(world.pred))
    cumulative = {s: c for s, c in enumerate(world.cumulative) if c is not None}
    target = world.target
    start = [0] * n
    start[world.entry] = 1
    build = StageRoutes(
        0, world.kind, "build", dict(enumerate(target)),
        tuple((s, target[s]) for s in range(n) if target[s] != start[s]), succ, pred,
        cumulative, world.entry, world.entry_ground_pos, dict(world.exit_ground_pos))
    stages = [build]
    removal = world.removal
    final = tuple(target)
    if removal is not None:
        perm = world.permanent
        on_routes = sorted({s for r in removal.routes for s in r})
        stages.append(StageRoutes(
            1, "removal", "removal", {s: perm[s] for s in on_routes},
            tuple((s, perm[s]) for s in range(n) if perm[s] != target[s]), {}, {}, {}, -1, -1,
            {}, removal.routes, removal.entry_pos, removal.exit_pos))
        final = tuple(perm)
    rows = world.opposite
    return PlanWorld(
        name=world.name, width=world.width, depth=world.depth, coords=coords, opposite=rows,
        tour=world.tour, marker=world.entry, marker_pos=world.entry_ground_pos,
        start=tuple(start), final=final, stages=tuple(stages),
        handover="sensed" if removal is not None and removal.handover == "sensed" else "barrier",
        switches=("sweep",) if removal is not None and removal.handover == "sensed" else (),
        source="removal" if removal is not None else "structpath",
        removal_handover=None if removal is None else removal.handover)


def plan_of_stages(document: dict[str, Any]) -> PlanWorld:
    """A staged structpath (format 1.2/1.3), read by the verifier's parser (E402/E403 where it
    breaks its schema or does not fit), as a plan over the union of its stages' sites."""
    from termesc.verify.stages import parse_stage_plan

    plan = parse_stage_plan(document)
    stages = plan.stages
    peak = np.max(np.stack([s.end for s in stages] + [s.start for s in stages]), axis=0)
    depth, width = peak.shape
    ys, xs = np.nonzero(peak > 0)
    coords: tuple[Cell, ...] = tuple(zip(xs.tolist(), ys.tolist(), strict=True))
    index = {c: i for i, c in enumerate(coords)}
    grid_index = np.full((depth, width), -1, dtype=np.int64)
    grid_index[ys, xs] = np.arange(len(coords))
    first = stages[0]
    assert first.entry is not None  # the parser requires stage 1 to build
    marker = first.entry
    marker_next = min((b for a, b in first.edges if a == marker), key=lambda c: index.get(
        c, -1), default=None)
    walk, marker_pos, doors = _ground(peak, marker, marker_next, coords)
    out: list[StageRoutes] = []
    for spec in stages:
        where = f"/stages/{spec.index}"
        end_rows = spec.end
        changed_cells = np.argwhere(spec.start != spec.end)
        changed = tuple((index[(int(x), int(y))], int(end_rows[y, x]))
                        for y, x in changed_cells.tolist())
        if spec.is_build:
            out.append(_build_stage(spec, index, coords, doors, where, changed,
                                    marker_pos if spec.entry == marker else None))
        else:
            routes: list[tuple[int, ...]] = []
            entry_pos: list[int] = []
            exit_pos: list[int] = []
            for r, route in enumerate(spec.routes):
                at = f"{where}/paths/{r}/path"
                sites = tuple(_site_of(c, index, f"{at}/{i}") for i, c in enumerate(route))
                for i in range(1, len(route)):
                    if abs(route[i][0] - route[i - 1][0]) + abs(route[i][1] - route[i - 1][1]) \
                            != 1:
                        raise _fail(f"removal path steps {list(route[i - 1])} -> "
                                    f"{list(route[i])} are not 4-adjacent", f"{at}/{i}")
                routes.append(sites)
                entry_pos.append(doors.at(sites[0], sites[1] if len(sites) > 1 else None,
                                          "removal path start", f"{where}/paths/{r}",
                                          spec.start))
                exit_pos.append(doors.at(sites[-1], sites[-2] if len(sites) > 1 else None,
                                         "removal path end", f"{where}/paths/{r}", spec.start))
            floor = {s: int(end_rows[coords[s][1], coords[s][0]]) for r in routes for s in r}
            out.append(StageRoutes(spec.index, "removal", spec.label, floor, changed, {}, {},
                                   {}, -1, -1, {}, tuple(routes), tuple(entry_pos),
                                   tuple(exit_pos)))
    start = tuple(int(v) for v in stages[0].start[ys, xs].tolist())
    final = tuple(int(v) for v in stages[-1].end[ys, xs].tolist())
    return PlanWorld(
        name=plan.structure.name, width=width, depth=depth, coords=coords,
        opposite=_opposite(grid_index, xs, ys), tour=tuple(walk), marker=index[marker],
        marker_pos=marker_pos, start=start, final=final, stages=tuple(out),
        handover=plan.handover, switches=plan.switches, source="stages")


def _opposite(grid_index: Any, xs: Any, ys: Any
              ) -> tuple[tuple[tuple[int, int], tuple[int, int]], ...]:
    rows = opposite_sites(grid_index, xs, ys).tolist()
    return tuple(((w, e), (n, s)) for w, e, n, s in rows)


def _site_of(cell: Cell, index: dict[Cell, int], pointer: str) -> int:
    site = index.get((int(cell[0]), int(cell[1])))
    if site is None:
        raise _fail(f"{list(cell)} is not a site of any stage (its height is 0 throughout)",
                    pointer)
    return site


def _build_stage(spec: Any, index: dict[Cell, int], coords: tuple[Cell, ...], doors: _Doors,
                 where: str, changed: tuple[tuple[int, int], ...], marker_pos: int | None
                 ) -> StageRoutes:
    """A build stage's structpath in site numbers, checked (E403) as a structpath must be:
    edges between neighbours, no cycle, one entry without predecessors, the declared exits
    the sites without successors."""
    pairs: list[tuple[int, int]] = []
    for k, (a, b) in enumerate(spec.edges):
        if abs(a[0] - b[0]) + abs(a[1] - b[1]) != 1:
            raise _fail(f"edge {list(a)} -> {list(b)} joins sites that are not 4-adjacent",
                        f"{where}/edges/{k}")
        pairs.append((_site_of(a, index, f"{where}/edges/{k}/0"),
                      _site_of(b, index, f"{where}/edges/{k}/1")))
    entry = _site_of(spec.entry, index, f"{where}/entry")
    succ, pred = _single_successor_map(pairs)
    succ.setdefault(entry, ())
    pred.setdefault(entry, ())
    if pred[entry]:
        raise _fail(f"the entry {list(spec.entry)} has a predecessor", f"{where}/entry")
    if _has_cycle(succ):
        raise _fail("the stage's structpath has a cycle", f"{where}/edges")
    exits = {_site_of(e, index, f"{where}/exits/{i}") for i, e in enumerate(spec.exits)}
    ends = {s for s, heads in succ.items() if not heads}
    if exits != ends:
        raise _fail("the exits are not the sites without a successor", f"{where}/exits")
    sources = [s for s, p in pred.items() if not p]
    if sources != [entry]:
        raise _fail("every site of a stage must be reached from its entry", f"{where}/edges")
    chances: dict[tuple[int, int], float] = {}
    if spec.probabilities is not None:
        chances = {pair: float(p) for pair, p in zip(pairs, spec.probabilities, strict=True)}
    end = spec.end
    targets = {s: int(end[coords[s][1], coords[s][0]]) for s in succ}
    first_next = min(succ[entry], default=None)
    exit_pos = {e: doors.at(e, min(pred[e], default=None), "exit", f"{where}/exits")
                for e in sorted(exits)}
    entry_pos = (marker_pos if marker_pos is not None
                 else doors.at(entry, first_next, "entry", f"{where}/entry"))
    return StageRoutes(spec.index, spec.kind, spec.label, targets, changed, succ, pred,
                       _cumulative(succ, chances), entry, entry_pos, exit_pos)
