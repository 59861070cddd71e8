"""One level in the *peel order*: the order of raising found backwards from the ways down.

At level ``k`` every site of the layer (target at least ``k``) stands at ``k - 1`` and gets one
block. A robot puts a site's block on as it steps from the site onto a neighbour still at
``k - 1`` (the attachment rule), and no block may go between two neighbours on opposite sides
that are already at ``k`` (the no-sandwich rule). Read backwards, an order of raising is a
*peel*: starting from the fixed sites at ``k - 1`` beside the layer (the *outlets*), take away
one layer site at a time, each beside something taken already (the neighbour the robot stood
on) and not between two on one axis that are still there (the neighbours raised before it).

Both conditions only get easier as more is taken away, so the peel is a closure: a site that
may be taken stays takeable, and taking every takeable site in any order ends in the same set.
The layer has an order of raising from these outlets exactly when the closure takes all of
it; where it does not, the sites left are the proof that no order exists (whatever the
routes). The order written is the peel reversed (far from the outlets first), taken along lines
where it can, and cut into runs: each run is one stage, a single path from the marker to its
first site, along it, onto a site one below its last and on to an exit.

The peel *with routes* (a site taken only where its stage has a route in the state the peel
stands for) is no closure: routes depend on sites far away. It is a greedy heuristic, and the
sites it leaves (:class:`~termesc.search.stages.layer.Stuck`) are where ways down may help,
not a proof that none exists.
"""

from __future__ import annotations

import itertools
from collections import deque
from collections.abc import Callable, Collection

import numpy as np
import numpy.typing as npt

from termesc.search.stages.layer import Attempt, LayerStage, NoLayerStage, Stuck
from termesc.search.stages.walkway import Walkway, axes, marker_pair, neighbours
from termesc.structure import Site

IntArray = npt.NDArray[np.int64]
#: A run of the peel order holds at most this many sites (a longer one is cut).
RUN_MAX_SITES = 24
#: Levels of at most this many sites are also peeled with routes (a route search for each
#: site the peel looks at: the time grows with the square of the level's size).
ROUTED_MAX_SITES = 600
#: Where no route serves the next site of the order, at most this many others are tried.
DETOURS = 40


def peel(layer: Collection[Site], outlets: Collection[Site], raised: Collection[Site] = (),
         served: Callable[[Site], bool] | None = None,
         taken: Callable[[Site], None] | None = None) -> tuple[list[Site], set[Site]]:
    """The peel of ``layer`` from ``outlets``: (the sites in the order taken, the sites left).

    A site is taken when a neighbour is an outlet or taken, and on neither axis are both
    neighbours still there (layer sites not taken, or sites of ``raised``, which are never
    taken: raised already). After a site is taken, a neighbour that can be taken next is taken
    next (the peel runs along lines, so that the order of raising has runs). ``served``, when
    given, must also hold of a site for it to be taken (a route for its stage in the state the
    peel stands for), and ``taken`` is told of each site taken."""
    left = set(layer)
    high = frozenset(raised)
    gone = set(outlets) - left - high
    order: list[Site] = []

    def takeable(c: Site) -> bool:
        if c not in left or not any(n in gone for n in neighbours(c)):
            return False
        if any((a in left or a in high) and (b in left or b in high) for a, b in axes(c)):
            return False
        return served is None or served(c)

    queue: deque[Site] = deque(sorted({n for o in gone for n in neighbours(o) if n in left},
                                      key=lambda c: (c[1], c[0])))
    while queue:
        c = queue.popleft()
        if not takeable(c):
            continue
        # follow a line while it goes: the next site straight on, else round a corner
        heading: Site | None = None
        while True:
            left.discard(c)
            gone.add(c)
            order.append(c)
            if taken is not None:
                taken(c)
            nxt = None
            options = list(neighbours(c))
            if heading is not None:
                straight = (c[0] + heading[0], c[1] + heading[1])
                options.sort(key=lambda n: n != straight)
            for n in options:
                if takeable(n):
                    nxt = n
                    break
            queue.extend(n for n in neighbours(c) if n in left)
            if nxt is None:
                break
            heading = (nxt[0] - c[0], nxt[1] - c[1])
            c = nxt
    return order, left


class PeelPlanner:
    """The stages of level ``level`` in the peel order; ``heights`` (the current heights) is
    updated as stages are planned. Every stage is a single path entering at ``marker``; its
    steps are kept walkable at ``target`` too where a route allows (docs/handover.md, C3), and
    taken walkable now only where none does (a sweep then goes before the stage)."""

    def __init__(self, heights: IntArray, target: IntArray, level: int,
                 beside_ground: Collection[Site], marker: Site,
                 deadline: Callable[[], bool]) -> None:
        if level < 2:
            raise ValueError("the peel order plans levels above the first")
        self.heights = heights
        self.target = target
        self.level = level
        self.beside_ground = frozenset(beside_ground)
        self.marker = marker
        self.over = deadline

    def layer(self) -> list[Site]:
        k = self.level
        ys, xs = np.nonzero((self.target >= k) & (self.heights == k - 1))
        return sorted(zip(xs.tolist(), ys.tolist(), strict=True), key=lambda c: (c[1], c[0]))

    def standing(self) -> frozenset[Site]:
        """Sites already at the level or higher before it starts (a later phase of a plan
        starts from heights of its own): raised before every site of the layer, so that the
        no-sandwich rule counts them."""
        ys, xs = np.nonzero(self.heights >= self.level)
        return frozenset(zip(xs.tolist(), ys.tolist(), strict=True))

    def outlets(self, layer: Collection[Site]) -> list[Site]:
        """Fixed sites at ``level - 1`` beside the layer from which robots can walk to an exit."""
        k = self.level
        inside = set(layer)
        walk = Walkway(self.heights, (), self.beside_ground)
        exits = [e for e in walk.ends() if e != self.marker]
        down = walk.reach(exits)
        return sorted({n for c in inside for n in neighbours(c)
                       if n not in inside and n in down and walk.height(n) == k - 1},
                      key=lambda c: (c[1], c[0]))

    def plan(self) -> list[LayerStage]:
        k = self.level
        layer = self.layer()
        if not layer:
            return []
        outlets = self.outlets(layer)
        standing = self.standing()
        order, left = peel(layer, outlets, standing)
        attempt = Attempt(k, 0, layer[0])
        rest: set[Site] = set(left)
        if not left and len(layer) <= ROUTED_MAX_SITES:
            # again, taking only sites whose stage has a route in the state the peel stands
            # for (everything not taken yet raised); where that leaves sites, the plain order
            routed, rest = self._routed_peel(layer, outlets, standing)
            if not rest:
                order = routed
        if left:
            c = min(left, key=lambda s: (s[1], s[0]))
            raise NoLayerStage(attempt, (
                f"level {k}: no order raises {len(left)} of its {len(layer)} sites (from "
                f"({c[0]},{c[1]})): each would be the last of a row with nothing left at "
                f"{k - 1} beside it, or between two raised before it ({len(outlets)} ways down "
                f"at {k - 1})"), Stuck(k, frozenset(left)))
        todo = order[::-1]
        raised: set[Site] = set(standing)
        stages: list[LayerStage] = []
        while todo:
            if self.over():
                raise NoLayerStage(attempt, "time limit")
            stage, todo = self._next(todo, raised, outlets)
            if stage is None:
                c = todo[0]
                raise NoLayerStage(attempt, (
                    f"level {k}: no route from the marker to ({c[0]},{c[1]}) and on to an exit "
                    f"over steps walkable now, nor to any of the {min(len(todo), DETOURS)} "
                    f"sites that may be raised instead (peel order)"),
                    self._stuck(rest) if rest else None)
            for x, y in stage.sites:
                self.heights[y, x] = k
            raised.update(stage.sites)
            stages.append(stage)
        return stages

    def _stuck(self, rest: set[Site]) -> Stuck:
        """``rest`` (what the peel with routes left) with the sites a way down of their own
        would let robots raise first: between no two sites of ``rest`` (or standing ones),
        beside an empty cell (where an outlet could stand), with a way up from the marker to a
        neighbour while everything of ``rest`` is raised (nearest the marker first)."""
        k = self.level
        state = self.heights.copy()
        for x, y in rest:
            state[y, x] = k
        walk = Walkway(state, (), self.beside_ground)
        came = walk.reach([self.marker])
        first: list[tuple[int, Site]] = []
        boxed = set(rest) | self.standing()
        for c in sorted(rest, key=lambda s: (s[1], s[0])):
            if any(a in boxed and b in boxed for a, b in axes(c)):
                continue
            if not any(int(self.target[n[1], n[0]]) == 0 if _inside(self.target, n) else True
                       for n in neighbours(c)):
                continue
            ups = [came[n][1] for n in neighbours(c) if n in came]
            if ups:
                first.append((min(ups), c))
        return Stuck(k, frozenset(rest), tuple(c for _, c in sorted(first)))

    def _routed_peel(self, layer: list[Site], outlets: list[Site],
                     standing: Collection[Site] = ()) -> tuple[list[Site], set[Site]]:
        k = self.level
        state = self.heights.copy()
        for x, y in layer:
            state[y, x] = k

        def served(c: Site) -> bool:
            if self.over():
                raise NoLayerStage(Attempt(k, 0, c), "time limit")
            return self._stage([c], state) is not None

        def taken(c: Site) -> None:
            state[c[1], c[0]] = k - 1

        return peel(layer, outlets, standing, served, taken)

    def _next(self, todo: list[Site], raised: set[Site], outlets: list[Site]
              ) -> tuple[LayerStage | None, list[Site]]:
        """The next stage: a run from the head of ``todo`` (the order of raising), else from
        another site that may be raised now (the order of the rest then found again): (the
        stage or None, the order left after it)."""
        for i, c in enumerate(todo[:DETOURS]):
            if i == 0:
                rest = todo
            else:
                if any(a in raised and b in raised for a, b in axes(c)):
                    continue
                others = [s for s in todo if s != c]
                order, left = peel(others, outlets, raised | {c})
                if left:
                    continue
                rest = [c, *order[::-1]]
            stage = self._stage([c])
            if stage is None:
                continue
            run = [c]
            # a longer run while the next site is beside the last and a route still serves it
            while (len(run) < len(rest) and len(run) < RUN_MAX_SITES
                   and _beside(run[-1], rest[len(run)])):
                longer = self._stage([*run, rest[len(run)]])
                if longer is None:
                    break
                run.append(rest[len(run)])
                stage = longer
            return stage, rest[len(run):]
        return None, todo

    def _stage(self, run: list[Site], heights: IntArray | None = None) -> LayerStage | None:
        """``run`` raised by one single path (not applied to the heights), or None; over
        ``heights`` when given, else the current heights."""
        k = self.level
        first, last = run[0], run[-1]
        for final in (self.target, None):
            walk = Walkway(self.heights if heights is None else heights, set(run),
                           self.beside_ground, final)
            feeders = [w for w in neighbours(first) if walk.is_fixed(w)
                       and walk.height(w) in (k - 1, k) and walk.linked(w, first)]
            below = [w for w in neighbours(last) if walk.is_fixed(w)
                     and walk.height(w) == k - 1 and walk.linked(w, last)]
            if final is not None and not all(walk.linked(a, b)
                                              for a, b in itertools.pairwise(run)):
                continue
            if not feeders or not below:
                continue
            pair = marker_pair(walk, self.marker, below, feeders)
            if pair is None:
                continue
            down, up = pair
            route = [*up, *run, *down]
            return LayerStage(k, sorted(run, key=lambda c: (c[1], c[0])), route[0], route[-1],
                              list(itertools.pairwise(route)), route)
        return None


def _inside(a: IntArray, c: Site) -> bool:
    return 0 <= c[0] < a.shape[1] and 0 <= c[1] < a.shape[0]


def _beside(a: Site, b: Site) -> bool:
    return abs(a[0] - b[0]) + abs(a[1] - b[1]) == 1
