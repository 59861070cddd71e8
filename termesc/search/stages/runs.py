"""Layer stages for the sensed hand-over: each level raised run by run, on one-way streets.

docs/handover.md lets robots of different stages meet on the structure, and asks two things of
the routes of a block of immediate switches: every step stays walkable whatever later stages
raise (C3), and the routes together have no cycle robots could wait on (C4). This planner
builds the levels above the first so that both hold by construction:

- **C3**: every step of a route, walkway or working, joins sites within one block of each other
  at the target heights (:class:`~termesc.search.stages.walkway.Walkway` with ``final``); in a
  level-by-level build such a step is walkable in every state.
- **C4, one-way streets**: a *flow* direction (say north) is chosen, from the marker's side of
  the structure to the side where robots leave, and each line across the flow (each row, for a
  flow north) gets a direction of its own, alternating from line to line as in a boustrophedon.
  A route steps along the flow only forwards, and along a line only in that line's direction:
  every step raises the pair (line, place along the line), so no route, and no set of routes,
  has a cycle.

The order of work keeps the no-sandwich rule: at each level the lines are raised from the
marker's side on, so of a cell's two neighbours along the flow the one behind it comes first and
the one ahead last; inside a line the *runs* (sites next to each other, linked at the target
heights) are raised in the line's direction, each from its first site to its last, so of a
cell's two neighbours along the line the one behind it comes first too. Each run is one stage:
a single path from the marker over fixed sites
to the run's first site, along the run, onto a fixed site one below its last site, and on to an
exit. A run no route serves is cut in two, down to single sites; a run with no route under these
rules gets any route walkable now, and :mod:`termesc.search.stages.switches` puts a sweep where
that breaks C3 or C4. Level 1, where robots work at ground level, is planned by
:class:`~termesc.search.stages.layer.LayerPlanner`.
"""

from __future__ import annotations

import itertools
import time
from collections.abc import Callable, Collection, Iterator

import numpy as np
import numpy.typing as npt

from termesc.search.stages.layer import (
    Attempt,
    LayerPlanner,
    LayerStage,
    NoLayerStage,
    Stuck,
)
from termesc.search.stages.peel import PeelPlanner
from termesc.search.stages.switches import closes_cycle
from termesc.search.stages.walkway import (
    Walkway,
    entry_pair,
    marker_pair,
    neighbours,
    path_between,
)
from termesc.structure import Site

IntArray = npt.NDArray[np.int64]
#: Ways to the ground a first-level stage tries, nearest first, for its turn
#: (:meth:`RunPlanner._to_ground`).
TURNS_TRIED = 12
#: Sites from which a design counts as large: there each level skips what failed at a level
#: below, from the second on (the runs, the layer planner keeping to linked steps), which on
#: Vittoria (3,980 sites) costs most of a level's time and fails again level after level
#: (docs/helped.md).
LARGE_SITES = 2000
#: The flow directions (a unit step along the flow).
FLOWS: dict[str, Site] = {"north": (0, -1), "south": (0, 1), "east": (1, 0), "west": (-1, 0)}


class RunPlanner:
    """The stages of every level of ``target`` from ``marker``, with robots flowing ``flow``."""

    def __init__(self, target: IntArray, marker: Site, beside_ground: Collection[Site],
                 flow: str, deadline: Callable[[], bool], parity: int = 0,
                 failed: dict[int, tuple[str, Stuck | None]] | None = None,
                 away: bool = False, start: IntArray | None = None) -> None:
        self.target = target
        self.marker = marker
        self.beside_ground = frozenset(beside_ground)
        self.flow = flow
        self.step = FLOWS[flow]
        self.over = deadline
        #: levels whose fallbacks (peel order, layer planner) failed under another flow from
        #: the same heights, shared by the flows of one marker: every level below is built
        #: to its full height whatever the flow, so they would fail again
        self.failed = {} if failed is None else failed
        #: the heights the build starts from: the marker alone, or ``start`` (a later phase
        #: of a plan, :mod:`termesc.search.stages.fill`), whose sites already standing at a
        #: level are not raised again there
        self.heights = np.zeros_like(target) if start is None else start.copy()
        self.heights[marker[1], marker[0]] = 1
        #: the unit step along each line: +1 or -1 along x (rows) or y (columns), alternating
        self.parity = parity
        self.phi = self.potential()
        #: the steps of the routes planned since the last place a sweep must go (the block a
        #: new route should not close a cycle in), and where those places are
        self.block: set[tuple[Site, Site]] = set()
        self.cuts: list[int] = []
        self.planned = 0
        #: whether a level may fall back on stages entering away from the marker
        #: (:meth:`_away`), and whether the stage being planned may
        self.away = away
        self.entries = False
        #: on a large design, what failed at a level below, above the first (``"runs"``, the
        #: layer planner keeping to linked steps ``"links"``), not tried again above it
        self.large = int(np.count_nonzero(target)) >= LARGE_SITES
        self.failed_below: set[str] = set()

    def potential(self) -> dict[Site, tuple[int, int]]:
        """Per site: (distance from the marker minus distance to the nearest exit, row-major
        index), over steps linked at the target heights. It grows along every shortest way from
        the marker to an exit, so routes that climb it go from the one towards the other."""
        t = self.target
        depth, width = t.shape
        exits = [e for e in self.beside_ground if int(t[e[1], e[0]]) == 1 and e != self.marker]
        d_m = _distances(t, [self.marker])
        d_x = _distances(t, exits)
        far = width * depth
        return {c: (d_m.get(c, far) - d_x.get(c, far), c[1] * width + c[0])
                for c in zip(*[v.tolist() for v in np.nonzero(t > 0)[::-1]], strict=True)}

    def along(self, c: Site) -> Site:
        """The step along the line of ``c`` in that line's direction."""
        if self.step[0] == 0:
            sign = 1 if (c[1] + self.parity) % 2 == 0 else -1
            return (sign, 0)
        sign = 1 if (c[0] + self.parity) % 2 == 0 else -1
        return (0, sign)

    def linked(self, a: Site, b: Site) -> bool:
        t = self.target
        return abs(int(t[a[1], a[0]]) - int(t[b[1], b[0]])) <= 1

    def one_way(self, a: Site, b: Site) -> bool:
        """Whether the one-way streets let a robot step from ``a`` to ``b``."""
        d = (b[0] - a[0], b[1] - a[1])
        return d == self.step or d == self.along(a)

    def fresh(self, a: Site, b: Site) -> bool:
        """Whether no route of the block steps from ``b`` to ``a`` (no head-on pair)."""
        return (b, a) not in self.block

    def uphill(self, a: Site, b: Site) -> bool:
        """Whether ``b`` lies higher than ``a`` on the potential."""
        phi = self.phi
        return phi.get(b, (-1, -1)) > phi.get(a, (-1, -1))

    def plan(self) -> list[LayerStage]:
        """Every level by runs (at level 1, where robots work at ground level, a run ends at a
        site they step off onto the ground from); a level whose runs do not all get routes is
        planned again by the layer planner."""
        stages: list[LayerStage] = []
        for level in range(1, int(self.target.max()) + 1):
            stages += self._level(level)
        return stages

    def _level(self, level: int) -> list[LayerStage]:
        """One level by runs; where a run has no route, the whole level again by the layer
        planner (bands and exact orders), keeping to linked steps and then not; then in the
        peel order (:mod:`termesc.search.stages.peel`); last by runs that wait for one
        another (:meth:`_waiting`)."""
        saved = self._saved()
        # on a large design, what failed at a level above the first (whose runs and stages
        # keep rules of their own) is not tried again at the levels above it
        skip = self.failed_below
        self.failed_below = set()
        counted = self.large and level >= 2
        reasons: list[str] = []
        if "runs" not in skip:
            try:
                return self._by_runs(level, wait=False)
            except NoLayerStage as failure:
                if self.over():
                    raise
                reasons.append(failure.reason)
        if counted or "runs" in skip:
            self.failed_below.add("runs")
        if level in self.failed:
            # the fallbacks before the waiting runs do not depend on the flow: they failed at
            # this level before (the layer planner keeping to links among them)
            first, stuck = self.failed[level]
            if counted or "links" in skip:
                self.failed_below.add("links")
            self._restore(saved)
            return self._last_resorts(level, reasons or [first], stuck)
        for links in (True, False):
            if links and "links" in skip:
                self.failed_below.add("links")
                continue
            self._restore(saved)
            planner = LayerPlanner(self.heights, self.target, level, self.beside_ground,
                                   self.marker, 0, self.over, sensed=True, links=links)
            try:
                out = planner.plan()
            except NoLayerStage as failure:
                reasons.append(failure.reason)
                if links and counted:
                    self.failed_below.add("links")
                continue
            self._account(out)
            return out
        stuck = None
        if level >= 2 and not self.over():
            self._restore(saved)
            try:
                out = PeelPlanner(self.heights, self.target, level, self.beside_ground,
                                  self.marker, self.over).plan()
            except NoLayerStage as failure:
                reasons.append(failure.reason)
                stuck = failure.stuck
            else:
                self._account(out)
                return out
        if not self.over():
            self.failed[level] = (reasons[0], stuck)
        self._restore(saved)
        return self._last_resorts(level, reasons, stuck)

    def _last_resorts(self, level: int, reasons: list[str], stuck: Stuck | None
                      ) -> list[LayerStage]:
        """Runs that wait, then those that may also enter away from the marker; raises
        :class:`NoLayerStage` with the level's first reason where neither gets through."""
        waited = self._waiting(level, reasons)
        waited = self._away(level, reasons) if waited is None else waited
        if waited is None:
            raise NoLayerStage(Attempt(level, 0, self.marker), reasons[0], stuck)
        return waited

    def _away(self, level: int, reasons: list[str]) -> list[LayerStage] | None:
        """The level by runs that wait, with stages that may also enter away from the marker,
        at any height-1 site beside the ground (and leave at another, neither the marker):
        above the first level the whole footprint stands, so robots find such an entry from the
        station by walking round it (docs/handover.md). The last resort of a level, so that
        plans the marker serves keep entering there; None where it does not get through."""
        if not self.away or level < 2 or self.over():
            return None
        self.entries = True
        try:
            return self._waiting(level, reasons)
        finally:
            self.entries = False

    def _waiting(self, level: int, reasons: list[str]) -> list[LayerStage] | None:
        """The level by runs that wait for one another; on the flat first level also along
        whole lines, whose ends keep the ground beside them where runs cut at a step of the
        target lose it to a staircase's lanes. None (the heights as they were) where neither
        gets through."""
        saved = self._saved()
        for whole in ((False, True) if level == 1 else (False,)):
            if self.over():
                break
            try:
                return self._by_runs(level, whole)
            except NoLayerStage as failure:
                reasons.append(failure.reason)
                self._restore(saved)
        return None

    def _by_runs(self, level: int, whole: bool = False, wait: bool = True
                 ) -> list[LayerStage]:
        """The level's runs in line order; with ``wait``, a run with no route yet waits until
        the others of the level have had theirs (a site on the first level whose only
        neighbour on the structure comes later in its line), while a pass over the waiting
        ones gets on. ``whole``: runs not cut where the target heights part (:meth:`_runs`).
        At the first level, where a pass gets none of the waiting runs on, the level starts
        again with stages that may turn to the ground (:meth:`_to_ground`): each run first
        as before, then turning, before the runs after it close it in."""
        out: list[LayerStage] = []
        runs = list(self._runs(level, whole))
        waiting = list(runs)
        begun = self._saved()
        turn = False
        while waiting:
            left: list[list[Site]] = []
            first: NoLayerStage | None = None
            for run in waiting:
                if self.over():
                    raise NoLayerStage(Attempt(level, 0, run[0]), "time limit")
                if not wait:
                    out += self._stages_of(level, run)
                    continue
                saved = self._saved()
                try:
                    out += self._stages_of(level, run, turn)
                except NoLayerStage as failure:
                    self._restore(saved)
                    left.append(run)
                    first = first or failure
            if first is not None and len(left) == len(waiting):
                if level == 1 and not turn:
                    self._restore(begun)
                    out, waiting, turn = [], list(runs), True
                    continue
                raise first
            waiting = left
        return out

    def _saved(self) -> tuple[IntArray, set[tuple[Site, Site]], list[int], int]:
        """A copy of what planning stages changes, for :meth:`_restore`."""
        return self.heights.copy(), set(self.block), list(self.cuts), self.planned

    def _restore(self, saved: tuple[IntArray, set[tuple[Site, Site]], list[int], int]) -> None:
        self.heights[:] = saved[0]
        self.block, self.cuts, self.planned = set(saved[1]), list(saved[2]), saved[3]

    def _account(self, stages: list[LayerStage]) -> None:
        """Stages planned by another planner: a sweep before each that closes a cycle."""
        for stage in stages:
            if _closes_cycle(self.block, stage.edges):
                self.cuts.append(self.planned)
                self.block = set()
            self.block |= set(stage.edges)
            self.planned += 1

    def _lines(self) -> list[list[Site]]:
        """The lines across the flow, from the marker's side on, each in its direction."""
        depth, width = self.target.shape
        dx, dy = self.step
        lines: list[list[Site]] = []
        if dx == 0:  # flow north or south: lines are rows
            for y in (range(depth) if dy > 0 else range(depth - 1, -1, -1)):
                xs = range(width) if self.along((0, y))[0] > 0 else range(width - 1, -1, -1)
                lines.append([(x, y) for x in xs])
        else:
            for x in (range(width) if dx > 0 else range(width - 1, -1, -1)):
                ys = range(depth) if self.along((x, 0))[1] > 0 else range(depth - 1, -1, -1)
                lines.append([(x, y) for y in ys])
        return lines

    def _runs(self, level: int, whole: bool = False) -> Iterator[list[Site]]:
        """The level's sites along each line, cut where the target heights of two neighbours
        part by more than a block (not with ``whole``)."""
        t = self.target
        for line in self._lines():
            run: list[Site] = []
            for c in line:
                if t[c[1], c[0]] < level or self.heights[c[1], c[0]] >= level:
                    if run:
                        yield run
                    run = []
                    continue
                if run and not whole and not self.linked(run[-1], c):
                    yield run
                    run = []
                run.append(c)
            if run:
                yield run

    def _stages_of(self, level: int, run: list[Site], turn: bool = False
                   ) -> list[LayerStage]:
        """The run as one stage, else cut in two, down to single sites; raises
        :class:`NoLayerStage` when a single site has no route. ``turn``: a stage that finds
        none may turn to the ground (:meth:`_to_ground`); sites an earlier turn raised are
        left out."""
        pieces = self._unraised(level, run)
        if len(pieces) != 1:
            return [stage for piece in pieces for stage in self._stages_of(level, piece, turn)]
        run = pieces[0]
        stage = self._stage(level, run)
        if stage is None and turn:
            stage = self._stage(level, run, turn=True)
        if stage is not None:
            return [stage]
        if len(run) == 1:
            c = run[0]
            raise NoLayerStage(Attempt(level, 0, c),
                               f"level {level}: no route from the marker to ({c[0]},{c[1]}) and "
                               f"on to an exit over steps walkable now (flow {self.flow})")
        half = len(run) // 2
        return (self._stages_of(level, run[:half], turn)
                + self._stages_of(level, run[half:], turn))

    def _unraised(self, level: int, run: list[Site]) -> list[list[Site]]:
        """The pieces of ``run`` still to be raised to ``level``, each of neighbours."""
        pieces: list[list[Site]] = []
        for c in run:
            if int(self.heights[c[1], c[0]]) >= level:
                continue
            if pieces and abs(pieces[-1][-1][0] - c[0]) + abs(pieces[-1][-1][1] - c[1]) == 1:
                pieces[-1].append(c)
            else:
                pieces.append([c])
        return pieces

    def _to_ground(self, order: list[Site], final: IntArray | None,
                   allow: Callable[[Site, Site], bool] | None) -> list[Site] | None:
        """At the first level, the sites after ``order``'s last on a shortest way to a site
        beside the ground over sites still at the ground (not the marker's), each step linked
        at ``final`` where given and allowed by ``allow``: a stage whose last site has no
        ground beside it (between two holes the design leaves on its line) raises them too,
        as the robot walks on to step off. The nearest ways first, the first that traps no
        site (:meth:`_traps`); None where none is found."""
        t, h = self.target, self.heights
        depth, width = t.shape
        taken = set(order)
        came: dict[Site, Site | None] = {order[-1]: None}
        queue = [order[-1]]
        for u in queue:
            for z in neighbours(u):
                x, y = z
                if (0 <= x < width and 0 <= y < depth and z not in came and z not in taken
                        and int(t[y, x]) >= 1 and int(h[y, x]) == 0 and z != self.marker
                        and (final is None or abs(int(final[y, x]) - int(final[u[1], u[0]]))
                             <= 1)
                        and (allow is None or allow(u, z))):
                    came[z] = u
                    queue.append(z)
        ends = [u for u in queue if u in self.beside_ground and u != order[-1]]
        for end in ends[:TURNS_TRIED]:
            way = [end]
            while (prev := came[way[-1]]) is not None and prev != order[-1]:
                way.append(prev)
            way.reverse()
            if not self._traps(taken | set(way), way):
                return way
        return None

    def _traps(self, raised: set[Site], way: list[Site]) -> bool:
        """Whether raising ``raised`` at the first level leaves, on a line through a site of
        ``way``, sites of the level still at the ground between two raised ones: the last of
        them could never be raised (the rule against pushing a block between two)."""
        t, h = self.target, self.heights
        depth, width = t.shape

        def inside(z: Site) -> bool:
            return 0 <= z[0] < width and 0 <= z[1] < depth

        def up(z: Site) -> bool:
            return z in raised or (inside(z) and int(h[z[1], z[0]]) >= 1)

        for c in way:
            for dx, dy in ((1, 0), (-1, 0), (0, 1), (0, -1)):
                z, gap = (c[0] + dx, c[1] + dy), 0
                while inside(z) and not up(z) and int(t[z[1], z[0]]) >= 1:
                    z, gap = (z[0] + dx, z[1] + dy), gap + 1
                if gap and up(z):
                    return True
        return False

    def _keeps_sandwich_rule(self, level: int, order: list[Site]) -> bool:
        """Whether raising ``order`` in turn never pushes a block between two at its level."""
        h = self.heights
        depth, width = h.shape
        done: set[Site] = set()

        def high(c: Site) -> bool:
            x, y = c
            return c in done or (0 <= x < width and 0 <= y < depth and int(h[y, x]) >= level)

        for x, y in order:
            if (high((x - 1, y)) and high((x + 1, y))) or (high((x, y - 1)) and high((x, y + 1))):
                return False
            done.add((x, y))
        return True

    def _stage(self, level: int, run: list[Site], turn: bool = False) -> LayerStage | None:
        """One stage raising ``run``: on the one-way streets with every step linked at the
        target heights; else linked only; else walkable now only. ``turn``: at the first
        level, a run whose last site has no ground beside it goes on to some
        (:meth:`_to_ground`)."""
        fallback: LayerStage | None = None
        for final, rule in ((self.target, "streets"), (self.target, "potential"),
                            (self.target, "fresh"), (self.target, ""), (None, "fresh"),
                            (None, "")):
            stage = self._stage_over(level, run, final, rule, commit=False, turn=turn)
            if stage is None:
                continue
            if not _closes_cycle(self.block, stage.edges):
                return self._commit(stage)
            fallback = fallback or stage
        if fallback is None:
            return None
        # every route found closes a cycle with the block: a sweep goes before this stage
        self.cuts.append(self.planned)
        self.block = set()
        return self._commit(fallback)

    def _commit(self, stage: LayerStage) -> LayerStage:
        for x, y in stage.sites:
            self.heights[y, x] = stage.level
        self.block |= set(stage.edges)
        self.planned += 1
        return stage

    def _stage_over(self, level: int, run: list[Site], final: IntArray | None, rule: str,
                    commit: bool = True, turn: bool = False) -> LayerStage | None:
        k = level
        allow = {"streets": self.one_way, "potential": self.uphill,
                 "fresh": self.fresh}.get(rule)
        walk = Walkway(self.heights, set(run), self.beside_ground, final, allow)
        # on the streets a run is walked in its line's direction, the order of _runs
        for order in ([run] if rule == "streets" or len(run) == 1 else [run, run[::-1]]):
            if allow is not None and not all(allow(a, b) for a, b in itertools.pairwise(order)):
                continue
            if not self._keeps_sandwich_rule(level, order):
                continue
            first, last = order[0], order[-1]
            feeders = [w for w in neighbours(first) if walk.is_fixed(w)
                       and walk.height(w) in (k - 1, k) and walk.linked(w, first)
                       and (allow is None or allow(w, first))]
            if not feeders:
                continue
            if k == 1:
                # at ground level the last site's block goes on as the robot steps off it
                if last not in self.beside_ground:
                    way = self._to_ground(order, final, allow) if turn else None
                    if way is None:
                        continue
                    order = [*order, *way]
                    if not self._keeps_sandwich_rule(level, order):
                        continue
                up = path_between(walk, [self.marker], feeders)
                if up is None:
                    continue
                route = [*up, *order]
            else:
                below = [w for w in neighbours(last) if walk.is_fixed(w)
                         and walk.height(w) == k - 1 and walk.linked(w, last)
                         and (allow is None or allow(last, w))]
                pair = marker_pair(walk, self.marker, below, feeders) if below else None
                if pair is None and below and self.entries:
                    pair = entry_pair(walk, self.marker, below, feeders)
                if pair is None:
                    continue
                route = [*pair[1], *order, *pair[0]]
            stage = LayerStage(k, sorted(order, key=lambda c: (c[1], c[0])), route[0],
                               route[-1], list(itertools.pairwise(route)), route)
            return self._commit(stage) if commit else stage
        return None


def _closes_cycle(edges: set[tuple[Site, Site]], new: Collection[tuple[Site, Site]]) -> bool:
    succ: dict[Site, set[Site]] = {}
    for a, b in edges:
        succ.setdefault(a, set()).add(b)
    return closes_cycle(succ, new)


def _distances(target: IntArray, starts: Collection[Site]) -> dict[Site, int]:
    """Steps from the nearest of ``starts`` over sites linked at the target heights."""
    depth, width = target.shape
    dist = {s: 0 for s in starts}
    queue = list(starts)
    for c in queue:
        x, y = c
        for n in neighbours(c):
            nx, ny = n
            if (0 <= nx < width and 0 <= ny < depth and n not in dist and target[ny, nx] > 0
                    and abs(int(target[ny, nx]) - int(target[y, x])) <= 1):
                dist[n] = dist[c] + 1
                queue.append(n)
    return dist


def flows_for(target: IntArray, marker: Site) -> list[str]:
    """The flow directions, the one leading away from the marker first (from the side of the
    structure the marker is on towards the far side)."""
    ys, xs = np.nonzero(target > 0)
    far = {"north": marker[1] - int(ys.min()), "south": int(ys.max()) - marker[1],
           "east": int(xs.max()) - marker[0], "west": marker[0] - int(xs.min())}
    return sorted(FLOWS, key=lambda f: -far[f])


def plan_by_runs(target: IntArray, marker: Site, beside_ground: Collection[Site], *,
                 deadline: float | None = None, prefer: tuple[str, int] | None = None,
                 stop_when_stuck: bool = False, away: bool = False,
                 start: IntArray | None = None) -> tuple[str, list[LayerStage]]:
    """The first flow whose runs all get a route: (its name, the stages); raises
    :class:`NoLayerStage` with each flow's failure when none does. ``prefer``: a flow and
    parity to try first; ``stop_when_stuck``: stop at the first flow that finds a level with
    sites no order serves (its failure's ``stuck``), for a caller that adds ways down;
    ``away``: a level no stage entering at the marker gets through may have stages entering
    elsewhere, once the footprint stands (:meth:`RunPlanner._away`); ``start``: the heights
    the build starts from, where not the marker alone."""
    failures = []
    stuck = None
    failed: dict[int, tuple[str, Stuck | None]] = {}
    tries = list(itertools.product(flows_for(target, marker), (0, 1)))
    if prefer is not None and prefer in tries:
        tries.remove(prefer)
        tries.insert(0, prefer)
    for flow, parity in tries:
        planner = RunPlanner(target, marker, beside_ground, flow,
                             lambda: deadline is not None and time.perf_counter() > deadline,
                             parity, failed, away, start)
        try:
            return flow, planner.plan()
        except NoLayerStage as failure:
            failures.append(f"flow {flow}: {failure.reason}")
            stuck = stuck or failure.stuck
            if (deadline is not None and time.perf_counter() > deadline) or (
                    stuck and stop_when_stuck):
                break
    raise NoLayerStage(Attempt(0, 0, marker), failures[0] + (
        f" (and {len(failures) - 1} other flow{'s' * (len(failures) != 2)} tried)"
        if len(failures) > 1 else ""), stuck)
