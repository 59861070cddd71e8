"""Layer stages: one level of a structure, built over one or more stages.

At level ``k`` the sites of target at least ``k`` (the *layer*) are all at ``k - 1``, and each
gets one block. Within the layer every pair of neighbours is walkable, so the only rules left
are the no-sandwich rule between neighbours of the layer, and what the hand-over asks of a
branching stage: one last site (*sink*) that every route passes, every other site with a
successor in the stage. One stage builds one 4-connected part of the layer; where that fails,
or the part is large, it is cut into *bands* of lines (rows or columns, swept in one direction),
each band built after the one before it. A band never traps a site: a site of a later band has
at most one neighbour per axis in earlier bands (the one on the side the sweep comes from).

Each stage is ordered by a quick search (:mod:`termesc.search.stages.tour`) or, where that finds
nothing, oriented by the exact model of :mod:`termesc.search.stages.cpsat`, then given its
walkways (:mod:`termesc.search.stages.walkway`): a tree from an entry to a feeder of each first
site, and a path from a site one below the sink to an exit.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable, Collection
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from termesc.plans.structpath import Edge
from termesc.search.stages.cpsat import DETERMINISTIC_LIMIT, order_layer, orient_layer
from termesc.search.stages.tour import quick_order
from termesc.search.stages.walkway import (
    Walkway,
    axes,
    disjoint_pair,
    marker_pair,
    neighbours,
)
from termesc.structure import Site, site_groups

IntArray = npt.NDArray[np.int64]

#: A layer part with at most this many sites is first tried as one stage.
WHOLE_MAX_SITES = 200
#: CP-SAT work limit (deterministic units) of the one attempt at a whole part: a large part
#: either orders quickly or is cut into bands, which are cheaper to order.
WHOLE_WORK_LIMIT = 3.0
#: Bands hold at most this many sites.
BAND_MAX_SITES = 200
#: Sinks tried per band before it is cut smaller.
SINKS_PER_BAND = 6
#: How the attempt at a whole part is named in the account.
WHOLE = "whole part"
#: Sweep directions (the line index of a site): rows top down, bottom up, columns left to
#: right, right to left.
SWEEPS: tuple[tuple[str, Callable[[Site], int]], ...] = (
    ("rows, top down", lambda s: s[1]), ("rows, bottom up", lambda s: -s[1]),
    ("columns, left to right", lambda s: s[0]), ("columns, right to left", lambda s: -s[0]))


@dataclass
class LayerStage:
    """One stage of a layer: the sites it raises to ``level`` and its structpath."""

    level: int
    sites: list[Site]
    entry: Site
    exit: Site
    edges: list[Edge]
    path: list[Site] | None = None


@dataclass
class Attempt:
    """What was tried on a part of a layer, for the account when it fails."""

    level: int
    part: int
    start: Site
    tried: list[str] = field(default_factory=list)


@dataclass(frozen=True)
class Stuck:
    """A level's sites the peel with routes left (:mod:`termesc.search.stages.peel`: a
    heuristic, so no proof that no order serves them): where ways down may help
    (:func:`~termesc.search.stages.outlets.stuck_outlets`). ``first``: those of them a way
    down of their own would let robots raise first (robots reach them, and they are between
    no two raised sites), nearest the marker first."""

    level: int
    sites: frozenset[Site]
    first: tuple[Site, ...] = ()


class NoLayerStage(Exception):
    """A part of a layer could not be built in stages (with what was tried)."""

    def __init__(self, attempt: Attempt, reason: str,
                 stuck: Stuck | None = None) -> None:
        super().__init__(reason)
        self.attempt = attempt
        self.reason = reason
        #: a level's sites that no order of raising serves, where ways down would help
        self.stuck = stuck


class LayerPlanner:
    """Plans the stages of one level; ``heights`` (the current heights) is updated as stages
    are planned, ``beside_ground`` are the sites robots step on and off from the ground.

    With ``sensed`` (plans for the sensed hand-over, docs/handover.md) every stage is a single
    path that enters at the marker, and every step of it, walkway or layer, is also walkable at
    the target heights, so that a robot of this stage can walk on whatever later stages of the
    build have raised."""

    def __init__(self, heights: IntArray, target: IntArray, level: int,
                 beside_ground: Collection[Site], marker: Site | None, seed: int,
                 deadline: Callable[[], bool], sensed: bool = False, links: bool = True
                 ) -> None:
        self.heights = heights
        self.target = target
        self.sensed = sensed
        #: with ``sensed``: keep to steps walkable at the target heights too
        self.links = sensed and links
        self.level = level
        self.beside_ground = frozenset(beside_ground)
        self.marker = marker
        self.seed = seed
        self.over = deadline
        ys, xs = np.nonzero(target >= level)
        self.layer = set(zip(xs.tolist(), ys.tolist(), strict=True))
        # sites of the layer already standing at the level: the marker at the first level,
        # and where a build starts from heights of its own (a later phase), what stands
        self.built: set[Site] = {s for s in self.layer if int(heights[s[1], s[0]]) >= level}
        if level == 1 and marker is not None:
            self.built.add(marker)

    def linked(self, a: Site, b: Site) -> bool:
        """Whether a stage may step between neighbours ``a`` and ``b`` (with ``sensed``: only
        where they stay within a step of each other at the target heights)."""
        if not self.links:
            return True
        t = self.target
        return abs(int(t[a[1], a[0]]) - int(t[b[1], b[0]])) <= 1

    def walkway(self, raised: Collection[Site]) -> Walkway:
        return Walkway(self.heights, raised, self.beside_ground,
                       self.target if self.links else None)

    def plan(self) -> list[LayerStage]:
        stages: list[LayerStage] = []
        linked = self.linked if self.links else None
        for number, part in enumerate(site_groups(self.layer, linked), start=1):
            stages += self._part(part, number)
        return stages

    # -- one part -------------------------------------------------------------------------------
    def _part(self, part: list[Site], number: int) -> list[LayerStage]:
        """A part of the layer: one path over all of it, else bands of paths swept across it,
        else the same with branching stages (slower to build: robots at a split choose at
        random, and a site takes its block only once every route into it is built)."""
        attempt = Attempt(self.level, number, part[0])
        todo = {s for s in part if s not in self.built}
        if not todo:
            return []
        for branching in ((False,) if self.sensed else (False, True)):
            if len(todo) <= WHOLE_MAX_SITES:
                stage = self._stage(sorted(todo, key=lambda c: (c[1], c[0])), todo, attempt,
                                    WHOLE, branching)
                if stage is not None:
                    return [stage]
            for name, line in SWEEPS:
                saved = (set(self.built), self.heights.copy())
                try:
                    return self._sweep(todo, line, name, attempt, branching)
                except NoLayerStage:
                    self.built, self.heights[:] = saved[0], saved[1]
        raise NoLayerStage(attempt, f"level {self.level}, part {number} (from "
                           f"({part[0][0]},{part[0][1]}), {len(todo)} sites): no stage found "
                           f"({'; '.join(attempt.tried[-6:])})")

    def _sweep(self, todo: set[Site], line: Callable[[Site], int], name: str,
               attempt: Attempt, branching: bool) -> list[LayerStage]:
        stages = []
        left = set(todo)
        while left:
            if self.over():
                raise NoLayerStage(attempt, "time limit")
            stage = self._next_band(left, line, name, attempt, branching)
            if stage is None:
                raise NoLayerStage(attempt, f"sweep by {name} stuck with {len(left)} sites left")
            stages.append(stage)
            left -= set(stage.sites)
        return stages

    def _next_band(self, left: set[Site], line: Callable[[Site], int], name: str,
                   attempt: Attempt, branching: bool) -> LayerStage | None:
        lines = sorted({line(s) for s in left})
        sizes: dict[int, int] = {}
        for s in left:
            sizes[line(s)] = sizes.get(line(s), 0) + 1
        count, last = 0, 0
        for i, value in enumerate(lines):
            count += sizes[value]
            if count > BAND_MAX_SITES and i > 0:
                break
            last = i
        span = last + 1
        while span >= 1:
            cut = lines[span - 1]
            band = [s for s in left if line(s) <= cut]
            first = min(site_groups(band, self.linked if self.links else None),
                        key=lambda p: min(line(s) for s in p))
            stage = self._stage(first, left, attempt, f"{name}, {span} line(s)", branching)
            if stage is not None:
                return stage
            span = span // 2 if span > 1 else 0
        return None

    # -- one stage ------------------------------------------------------------------------------
    def _stage(self, sites: list[Site], left: Collection[Site], attempt: Attempt,
               how: str, branching: bool) -> LayerStage | None:
        k = self.level
        inside = set(sites)
        later = {s for s in left if s not in inside}
        done = self.built | inside
        for s in later:  # a site left between two raised ones could never be raised
            for a, b in axes(s):
                if a in done and b in done:
                    attempt.tried.append(f"{how}: would trap ({s[0]},{s[1]})")
                    return None
        walk = self.walkway(inside)
        feed_candidates = sorted({w for s in sites for w in neighbours(s) if walk.is_fixed(w)
                                  and walk.height(w) in (k - 1, k)}, key=lambda c: (c[1], c[0]))
        if not branching:
            work = WHOLE_WORK_LIMIT if how == WHOLE else DETERMINISTIC_LIMIT
            return self._path_stage(sites, inside, later, walk, attempt, how, work)
        tried = 0
        for sink in self._sinks(sites, inside, walk):
            if tried >= SINKS_PER_BAND or self.over():
                break
            tried += 1
            if k == 1:
                down: list[Site] = []
                entries = [e for e in walk.ends()]
            else:
                starts = [w for w in neighbours(sink) if walk.is_fixed(w)
                          and walk.height(w) == k - 1]
                pair = disjoint_pair(walk, starts, feed_candidates)
                if pair is None:
                    attempt.tried.append(f"{how}: sink ({sink[0]},{sink[1]}): no way down "
                                         "beside a way up")
                    continue
                down, up_path = pair
                entries = [up_path[0]]
            banned = set(down)
            entries = [e for e in entries if e not in banned]
            if not entries:
                continue
            reach = walk.reach(entries, banned)
            feeders = {s: [w for w in neighbours(s) if w in reach
                           and walk.height(w) in (k - 1, k)]
                       for s in sites}
            feedable = {s for s, ws in feeders.items() if ws}
            if not feedable:
                attempt.tried.append(f"{how}: nothing the walkway can feed")
                return None
            status, succ = orient_layer(sites, sink=sink, before=self.built & self.layer,
                                        later=later, feedable=feedable, seed=self.seed)
            if succ is None:
                attempt.tried.append(f"{how}: sink ({sink[0]},{sink[1]}) {status}")
                continue
            has_pred = {t for ts in succ.values() for t in ts}
            sources = {s: feeders[s] for s in sites if s not in has_pred}
            up = walk.up_tree(sources, banned, entries)
            if up is None:
                attempt.tried.append(f"{how}: sink ({sink[0]},{sink[1]}): no walkway to feed "
                                     "its first sites")
                continue
            stage = self._assemble(sites, succ, sink, down, up)
            self._apply(sites)
            return stage
        if not tried:
            attempt.tried.append(f"{how}: no site can be the last (none beside a walkway one "
                                 "below it, with a way down)")
        return None

    def _path_stage(self, sites: list[Site], inside: set[Site], later: set[Site],
                    walk: Walkway, attempt: Attempt, how: str, work_limit: float
                    ) -> LayerStage | None:
        """The stage as one path through the layer sites, when there is one whose ends the
        walkway can serve (a way up to its first site beside a way down from its last)."""
        k = self.level
        ends = walk.ends()
        marker = self.marker if self.sensed else None
        reach = walk.reach([marker] if marker is not None else ends)
        down_reach = (walk.reach([e for e in ends if e != marker]) if marker is not None
                      else reach)
        feeders = {s: [w for w in neighbours(s) if w in reach and walk.height(w) in (k - 1, k)
                       and walk.linked(w, s)]
                   for s in sites}
        starts = {s: ws for s, ws in feeders.items() if ws}
        exits: dict[Site, list[Site]] = {}
        for s in self._sinks(sites, inside, walk):
            if k == 1:
                if marker is None or s != marker:
                    exits[s] = []
            else:
                below = [w for w in neighbours(s) if walk.is_fixed(w) and walk.height(w) == k - 1
                         and walk.linked(w, s)]
                if any(w in down_reach for w in below):
                    exits[s] = below
        cut = frozenset(frozenset((a, b)) for a in sites for b in neighbours(a)
                        if b in inside and not walk.linked(a, b))
        forbidden: set[Site] = set()
        for _ in range(SINKS_PER_BAND):
            if self.over():
                return None
            options = [s for s in exits if s not in forbidden]
            before = self.built & self.layer
            order = quick_order(sites, starts=starts, ends=options, before=before, cut=cut)
            status = "found"
            if order is None:
                status, order = order_layer(sites, starts=starts, ends=options, before=before,
                                            later=later, seed=self.seed, work_limit=work_limit,
                                            cut=cut)
            if order is None:
                attempt.tried.append(f"{how}: one path: {status}")
                return None
            first, sink = order[0], order[-1]
            if k == 1:
                up = walk.up_tree({first: starts[first]}, (),
                                  None if marker is None else [marker])
                if up is None:
                    return None
                _, tree, chosen = up
                climb = [chosen[first]]
                while climb[-1] in tree:
                    climb.append(tree[climb[-1]])
                climb.reverse()
                down: list[Site] = []
            else:
                pair = (disjoint_pair(walk, exits[sink], starts[first]) if marker is None
                        else marker_pair(walk, marker, exits[sink], starts[first]))
                if pair is None:
                    forbidden.add(sink)
                    attempt.tried.append(f"{how}: one path ending at ({sink[0]},{sink[1]}): "
                                         "no way down beside a way up")
                    continue
                down, climb = pair
            route = [*climb, *order, *down]
            edges = list(itertools.pairwise(route))
            self._apply(sites)
            return LayerStage(k, sorted(sites, key=lambda c: (c[1], c[0])), route[0], route[-1],
                              edges, route)
        return None

    def _sinks(self, sites: list[Site], inside: set[Site], walk: Walkway) -> list[Site]:
        """Sites that may be a stage's last site: robots step from it onto a walkway site one
        below (onto the ground at level 1), and no two opposite neighbours come before it."""
        k = self.level
        found = []
        for s in sites:
            if k == 1:
                if s not in self.beside_ground:
                    continue
            elif not any(walk.is_fixed(w) and walk.height(w) == k - 1 for w in neighbours(s)):
                continue
            if any((a in inside or a in self.built) and (b in inside or b in self.built)
                   for a, b in axes(s)):
                continue
            found.append(s)
        # sinks far from the walkway's entries first: robots then cross the stage to leave
        origin = sites[0]
        found.sort(key=lambda s: (-(abs(s[0] - origin[0]) + abs(s[1] - origin[1])), s[1], s[0]))
        return found

    def _assemble(self, sites: list[Site], succ: dict[Site, list[Site]], sink: Site,
                  down: list[Site], up: tuple[Site, dict[Site, Site], dict[Site, Site]]
                  ) -> LayerStage:
        entry, tree, chosen = up
        edges: list[Edge] = [(parent, child) for child, parent in tree.items()]
        edges += [(w, s) for s, w in chosen.items()]
        edges += [(a, b) for a in sites for b in succ[a]]
        if down:
            edges.append((sink, down[0]))
            edges += list(itertools.pairwise(down))
        exit_site = down[-1] if down else sink
        edges = sorted(set(edges), key=lambda e: (e[0][1], e[0][0], e[1][1], e[1][0]))
        return LayerStage(self.level, sorted(sites, key=lambda c: (c[1], c[0])), entry,
                          exit_site, edges, _chain(entry, edges))

    def _apply(self, sites: list[Site]) -> None:
        for x, y in sites:
            self.heights[y, x] = self.level
        self.built.update(sites)


def _chain(entry: Site, edges: list[Edge]) -> list[Site] | None:
    """The edges as one path from ``entry``, when they form one."""
    succ: dict[Site, Site] = {}
    preds: dict[Site, int] = {}
    for a, b in edges:
        if a in succ:
            return None
        succ[a] = b
        preds[b] = preds.get(b, 0) + 1
        if preds[b] > 1:
            return None
    path = [entry]
    while path[-1] in succ:
        path.append(succ[path[-1]])
        if len(path) > len(edges) + 1:
            return None
    return path if len(path) == len(edges) + 1 else None
