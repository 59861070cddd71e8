"""Choosing the switch between each two stages of a plan for the sensed hand-over.

docs/handover.md: stages joined by immediate switches form a block, in which robots of
different stages may meet; that is safe when every route of the block stays walkable in every
later state of the block (C3: the steps between the ground and an entry, an exit or a removal
path's end too, and no site walked in a trench) and the routes together have no
cycle (C4). A sweep ends a block; it needs every route of the block to be a single path, and a
switch between building and removal is always a sweep. :func:`choose_switches` makes blocks as
long as these rules allow, so sweeps (which cost a walk of the block's routes while the other
robots wait) come only where they must. The verifier checks the same rules with code of its
own (:mod:`termesc.verify.sensed`).
"""

from __future__ import annotations

import itertools
from collections.abc import Collection, Mapping, Sequence
from dataclasses import dataclass
from typing import TypeVar

import numpy as np
import numpy.typing as npt

from termesc.plans.staged import Stage
from termesc.structure import Site

IntArray = npt.NDArray[np.int64]
T = TypeVar("T")


@dataclass
class Switches:
    """The switches chosen, or why the plan cannot use the sensed hand-over."""

    switches: tuple[str, ...] | None
    reason: str = ""
    #: why each sweep is there: "phase" (building to removal or back), "walkable" (C3: a route
    #: of the block would become unwalkable), "cycle" (C4)
    causes: tuple[str, ...] = ()

    @property
    def sweeps(self) -> int:
        return 0 if self.switches is None else self.switches.count("sweep")


def stage_edges(stage: Stage) -> list[tuple[Site, Site]]:
    """The steps robots take in a stage: its structpath's edges or its removal paths'."""
    if stage.is_build:
        return list(stage.edges)
    out: list[tuple[Site, Site]] = []
    for route in stage.routes:
        out += list(itertools.pairwise(route))
    return out


def marker_only(like: IntArray, marker: Site) -> IntArray:
    """The heights before a staged plan's first stage: the marker block on the ground."""
    first = np.zeros_like(like)
    first[marker[1], marker[0]] = 1
    return first


def stage_heights(first: IntArray, stages: Sequence[Stage]) -> list[tuple[IntArray, IntArray]]:
    """(start, end) heights of each stage, from ``first`` (the heights before stage 1)."""
    out = []
    current = first.copy()
    for stage in stages:
        end = current.copy()
        for (x, y), h in stage.heights:
            end[y, x] = h
        out.append((current, end))
        current = end
    return out


class _Block:
    """The routes of the block being grown: its edges, their union graph."""

    def __init__(self, width: int) -> None:
        self.width = width
        self.tails: list[int] = []
        self.heads: list[int] = []
        self.keys: set[tuple[int, int]] = set()
        self.succ: dict[int, set[int]] = {}
        self.kinds: list[str] = []
        #: sites robots step onto from the ground or off to it (they must stay at most 1 high)
        self.ground: set[int] = set()

    def cells(self, edges: list[tuple[Site, Site]]) -> list[tuple[int, int]]:
        w = self.width
        return [(a[1] * w + a[0], b[1] * w + b[0]) for a, b in edges]

    def stays_walkable(self, start: IntArray, end: IntArray) -> bool:
        """C3 for the block's edges over the states of one later stage (and no trench), the
        steps between the ground and an entry, an exit or a removal path's end included."""
        low = np.minimum(start, end)
        high = np.maximum(start, end)
        lo, hi = low.ravel(), high.ravel()
        if self.ground and int(hi[sorted(self.ground)].max()) > 1:
            return False
        if not self.tails:
            return True
        t = np.asarray(self.tails)
        h = np.asarray(self.heads)
        if bool(np.any(np.maximum(hi[t] - lo[h], hi[h] - lo[t]) > 1)):
            return False
        return not _walked_in_trench(sorted(set(self.tails) | set(self.heads)), low, high,
                                     self.keys)

    def closes_cycle(self, keys: list[tuple[int, int]]) -> bool:
        """Whether adding these directed edges to the union makes a directed cycle."""
        return closes_cycle(self.succ, keys)

    def add(self, keys: list[tuple[int, int]], stage: Stage) -> None:
        w = self.width
        if stage.is_build:
            ends = [*([stage.entry] if stage.entry is not None else []), *stage.exits]
        else:
            ends = [c for route in stage.routes for c in (route[0], route[-1])]
        self.ground |= {y * w + x for x, y in ends}
        kind = stage.kind
        for k in keys:
            if k not in self.keys:
                self.keys.add(k)
                self.tails.append(k[0])
                self.heads.append(k[1])
                self.succ.setdefault(k[0], set()).add(k[1])
        self.kinds.append(kind)


def closes_cycle(succ: Mapping[T, Collection[T]], new: Collection[tuple[T, T]]) -> bool:
    """Whether adding the directed edges ``new`` to the graph ``succ`` (successors per node,
    acyclic) makes a directed cycle: some new edge ``a -> b`` with ``a`` reachable from ``b``."""
    added = [(a, b) for a, b in new if b not in succ.get(a, ())]
    if not added:
        return False
    more: dict[T, list[T]] = {}
    for a, b in added:
        more.setdefault(a, []).append(b)
    for a, b in added:
        seen = {b}
        stack = [b]
        while stack:
            c = stack.pop()
            if c == a:
                return True
            for n in (*succ.get(c, ()), *more.get(c, ())):
                if n not in seen:
                    seen.add(n)
                    stack.append(n)
    return False


def _walked_in_trench(cells: list[int], low: IntArray, high: IntArray,
                      steps: set[tuple[int, int]]) -> bool:
    """Whether a site the block's routes walk can lie between two sites more than 2 above it
    (a neighbour the routes step to from the site stays within a block: no trench there)."""
    if not cells:
        return False
    width = low.shape[1]
    at = np.asarray(cells)
    floor = low.ravel()[at] + 2
    # beyond the grid's edge no neighbour stands
    padded = np.pad(high, 1, constant_values=np.iinfo(high.dtype).min)
    ys, xs = at // width + 1, at % width + 1
    for axis, (a, b) in ((width, (padded[ys - 1, xs], padded[ys + 1, xs])),
                         (1, (padded[ys, xs - 1], padded[ys, xs + 1]))):
        # the few sites between two higher ones, then whether the routes step to either
        for c in at[(a > floor) & (b > floor)].tolist():
            if not {(c, c - axis), (c - axis, c), (c, c + axis), (c + axis, c)} & steps:
                return True
    return False


def walked_in_trench(route: Sequence[Site], low: IntArray, high: IntArray) -> bool:
    """Whether a site of ``route`` can lie in a trench while robots walk it: at its ``low``
    height, between two neighbours more than 2 above it at their ``high`` ones (not where the
    route steps to them)."""
    return _route_in_trench(route, route, low, high)


def carried_in_trench(route: Sequence[Site], low: IntArray, high: IntArray) -> bool:
    """:func:`walked_in_trench` for a removal path ``route`` over the cells where a remover
    stands holding a block: all but the first, which removers only climb onto empty-handed
    (a remover takes the block of the cell it has just stepped down from), as the verifier's
    E608 for removal stages."""
    return _route_in_trench(route, route[1:], low, high)


def _route_in_trench(route: Sequence[Site], cells: Sequence[Site], low: IntArray,
                     high: IntArray) -> bool:
    width = low.shape[1]
    ids = sorted({y * width + x for x, y in cells})
    steps = {(a[1] * width + a[0], b[1] * width + b[0]) for a, b in itertools.pairwise(route)}
    return _walked_in_trench(ids, low, high, steps)


def trench_walked(first: IntArray, stages: Sequence[Stage]) -> str:
    """Which build stage walks a site that lies in a trench while robots walk it (at its start
    height, between two neighbours more than 2 above it at the stage's end, not stepped to),
    or "": the verifier's E608, which the planners' walkways do not look at."""
    for number, (stage, (start, end)) in enumerate(zip(stages, stage_heights(first, stages),
                                                       strict=True), start=1):
        if not stage.is_build:
            continue
        width = start.shape[1]
        cells = sorted({y * width + x for edge in stage.edges for x, y in edge}
                       | {y * width + x for (x, y), _ in stage.heights})
        steps = {(a[1] * width + a[0], b[1] * width + b[0]) for a, b in stage.edges}
        if _walked_in_trench(cells, start, end, steps):
            return f"stage {number} walks a site in a trench (E608)"
    return ""


def entries_found(first: IntArray, stages: Sequence[Stage]) -> str:
    """Why robots could not find some build stage's entry away from the marker, or "".

    docs/handover.md: a robot finds an entry other than the marker by walking round the
    footprint from the station, so such a stage may only start once every cell the plan ever
    raises stands at least 1 high (the outline it follows is then the plan's, and build stages
    only raise it); ``first``: the heights before stage 1 (the marker on the ground)."""
    marker = stages[0].entry if stages else None
    heights = stage_heights(first, stages)
    footprint = np.zeros(first.shape, dtype=bool)
    for _, end in heights:
        footprint |= end > 0
    for j, stage in enumerate(stages):
        if stage.is_build and stage.entry != marker:
            low = np.argwhere(footprint & (heights[j][0] < 1))
            if len(low):
                y, x = (int(v) for v in low[0])
                entry = stage.entry or (0, 0)
                return (f"stage {j + 1} enters at ({entry[0]},{entry[1]}), away from the marker, "
                        f"before the footprint stands (({x},{y}) is still on the ground): robots "
                        "could not find that entry by walking round it")
    return ""


def choose_switches(first: IntArray, stages: Sequence[Stage]) -> Switches:
    """Immediate switches wherever the block rules allow, sweeps elsewhere (see the module
    docstring); ``first``: the heights before stage 1 (the marker on the ground)."""
    heights = stage_heights(first, stages)
    width = first.shape[1]
    switches: list[str] = []
    causes: list[str] = []
    block = _Block(width)
    for j, stage in enumerate(stages):
        keys = block.cells(stage_edges(stage))
        if j:
            previous = stages[j - 1]
            start, end = heights[j]
            cause = ("phase" if previous.is_build != stage.is_build else
                     "walkable" if not block.stays_walkable(start, end) else
                     "cycle" if block.closes_cycle(keys) else "")
            if not cause:
                switches.append("immediate")
            else:
                causes.append(cause)
                if "graph" in block.kinds:
                    return Switches(None, f"stage {j + 1} cannot join the block before it, and "
                                    "that block has a branching stage, which no sweep can "
                                    "walk behind every robot")
                switches.append("sweep")
                block = _Block(width)
        block.add(keys, stage)
    return Switches(tuple(switches), causes=tuple(causes))
