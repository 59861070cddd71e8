"""Walkways: how robots get from the ground to the sites a stage raises, and back down.

During a stage every site it does not raise keeps its height, so robots may walk over them:
the *walkway* is the graph of those sites (height 1 or more) with an edge wherever two
neighbours differ by at most one block. A stage's structpath climbs a tree of walkway edges
from its entry (a height-1 site beside the ground) to the *feeders* (walkway sites beside the
stage's first sites), runs over the raised sites to the last one, steps onto a walkway site one
below it and walks down a walkway path to an exit. The tree and the path must not share a site
(the structpath is a DAG).
"""

from __future__ import annotations

import itertools
from collections import deque
from collections.abc import Callable, Collection, Iterable
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from termesc.structure import OFFSETS, Site

IntArray = npt.NDArray[np.int64]


def neighbours(site: Site) -> Iterable[Site]:
    x, y = site
    for dx, dy in OFFSETS:
        yield (x + dx, y + dy)


def axes(site: Site) -> tuple[tuple[Site, Site], tuple[Site, Site]]:
    """The two pairs of opposite neighbours of ``site`` (north and south, west and east):
    the no-sandwich rule looks at each."""
    x, y = site
    return (((x, y - 1), (x, y + 1)), ((x - 1, y), (x + 1, y)))


@dataclass
class Walkway:
    """The fixed sites of one stage: heights ``heights`` (rows ``[y][x]``) everywhere but on
    ``raised``, ``beside_ground`` the sites robots may climb on from the ground or step off.

    With ``final`` (the heights at the end of the build) a step is only taken where it is also
    walkable there: a robot still on such a walkway when later stages have raised everything
    can walk on (docs/handover.md, C3)."""

    heights: IntArray
    raised: Collection[Site]
    beside_ground: Collection[Site]
    final: IntArray | None = None
    #: when given, only the steps ``a -> b`` it allows are taken (routes kept to one-way
    #: streets, so that together they have no cycle: docs/handover.md, C4)
    allow: Callable[[Site, Site], bool] | None = None

    def __post_init__(self) -> None:
        self.depth, self.width = self.heights.shape
        # plain lists and a set: these are asked millions of times on a large structure
        self._rows: list[list[int]] = self.heights.tolist()
        self._raised = frozenset(self.raised)
        self._final: list[list[int]] | None = (None if self.final is None
                                               else self.final.tolist())
        # each site's steps, worked out once: every part of a Walkway is fixed from here on
        # (heights, raised sites and ``allow`` do not change while it is in use)
        self._steps: dict[Site, tuple[Site, ...]] = {}
        self._ends: list[Site] | None = None

    def height(self, site: Site) -> int:
        x, y = site
        if 0 <= x < self.width and 0 <= y < self.depth:
            return self._rows[y][x]
        return 0

    def is_fixed(self, site: Site) -> bool:
        return site not in self._raised and self.height(site) >= 1

    def steps(self, site: Site, banned: Collection[Site] = ()) -> Iterable[Site]:
        """The sites a robot on ``site`` may step to (none of ``banned``), in OFFSETS order."""
        found = self._steps.get(site)
        if found is None:
            found = self._steps[site] = self._find_steps(site)
        if not banned:
            return found
        return [n for n in found if n not in banned]

    def _find_steps(self, site: Site) -> tuple[Site, ...]:
        x, y = site
        rows, raised, width, depth = self._rows, self._raised, self.width, self.depth
        final = self._final
        allow = self.allow
        inside = 0 <= x < width and 0 <= y < depth
        here = rows[y][x] if inside else 0
        end = final[y][x] if final is not None and inside else 0
        out = []
        for dx, dy in OFFSETS:
            nx, ny = x + dx, y + dy
            if not (0 <= nx < width and 0 <= ny < depth):
                continue
            h = rows[ny][nx]
            n = (nx, ny)
            if h >= 1 and -1 <= h - here <= 1 and n not in raised and (
                    final is None or -1 <= final[ny][nx] - end <= 1) and (
                    allow is None or allow(site, n)):
                out.append(n)
        return tuple(out)

    def linked(self, a: Site, b: Site) -> bool:
        """Whether neighbours ``a`` and ``b`` stay within a step of each other at the end."""
        if self._final is None:
            return True
        return abs(self._final[a[1]][a[0]] - self._final[b[1]][b[0]]) <= 1

    def ends(self) -> list[Site]:
        """Fixed height-1 sites beside the ground: where robots climb on and step off."""
        if self._ends is None:
            self._ends = sorted((s for s in self.beside_ground
                                 if self.is_fixed(s) and self.height(s) == 1),
                                key=lambda s: (s[1], s[0]))
        return list(self._ends)

    def reach(self, starts: Iterable[Site], banned: Collection[Site] = (),
              goals: Collection[Site] | None = None) -> dict[Site, tuple[Site, int]]:
        """Breadth-first tree from ``starts`` over the walkway: site -> (the site before it,
        its distance); a start comes from itself. With ``goals``, the search stops once every
        site as near as the nearest goal is in the tree (the tree up to there is the same)."""
        came: dict[Site, tuple[Site, int]] = {}
        queue: deque[Site] = deque()
        if not isinstance(banned, (set, frozenset)):
            banned = set(banned)
        stop = -1
        for s in starts:
            if s not in banned and self.is_fixed(s) and s not in came:
                came[s] = (s, 0)
                queue.append(s)
                if goals is not None and s in goals:
                    stop = 0
        steps, known = self._steps, self._find_steps
        while queue:
            s = queue.popleft()
            d = came[s][1] + 1
            if 0 <= stop < d:
                break
            found = steps.get(s)
            if found is None:
                found = steps[s] = known(s)
            for n in found:
                if n not in came and n not in banned:
                    came[n] = (s, d)
                    queue.append(n)
                    if stop < 0 and goals is not None and n in goals:
                        stop = d
        return came

    def down_path(self, start: Site, banned: Collection[Site] = ()) -> list[Site] | None:
        """A shortest walkway path from ``start`` to an end (height 1 beside the ground)."""
        return path_between(self, [start], self.ends(), banned)

    def up_tree(self, feeders: dict[Site, list[Site]], banned: Collection[Site],
                entries: Iterable[Site] | None = None
                ) -> tuple[Site, dict[Site, Site], dict[Site, Site]] | None:
        """An entry (of ``entries``, or any end) and a tree of walkway edges from it that
        reaches one feeder of every source: ``(entry, parent of each tree site, the feeder
        chosen per source)``, or None.

        ``feeders`` maps each source to the walkway sites beside it that may feed it.
        """
        for entry in (self.ends() if entries is None else entries):
            if entry in banned:
                continue
            came = self.reach([entry], banned)
            chosen: dict[Site, Site] = {}
            for source, options in feeders.items():
                here = [w for w in options if w in came]
                if not here:
                    break
                chosen[source] = min(here, key=lambda w: (came[w][1], w[1], w[0]))
            else:
                tree: dict[Site, Site] = {}
                for w in chosen.values():
                    while w not in tree and came[w][0] != w:
                        tree[w] = came[w][0]
                        w = came[w][0]
                return entry, tree, chosen
        return None



def path_between(walk: Walkway, starts: Collection[Site], goals: Collection[Site],
                 banned: Collection[Site] = ()) -> list[Site] | None:
    """A shortest walkway path from a site of ``starts`` to a site of ``goals``, or None."""
    targets = set(goals)
    came = walk.reach(starts, banned, targets)
    found = [s for s in came if s in targets]
    if not found:
        return None
    best = min(found, key=lambda s: (came[s][1], s[1], s[0]))
    path = [best]
    while came[path[-1]][0] != path[-1]:
        path.append(came[path[-1]][0])
    return path[::-1]


def marker_pair(walk: Walkway, marker: Site, down_from: Collection[Site],
                feeders: Collection[Site]) -> tuple[list[Site], list[Site]] | None:
    """A way up from ``marker`` to a site of ``feeders`` and a way down from a site of
    ``down_from`` to an end other than the marker, without a common site: ``(down, up)``.

    Both orders are tried (the way up first, avoiding the sites the way down needs most, then
    the way down first); each way is a shortest path around the other.
    """
    exits = [e for e in walk.ends() if e != marker]
    if not exits or not walk.is_fixed(marker):
        return None
    # a flow of two units from the run's two ends to the ends beside the ground: good when the
    # way up comes out at the marker and the way down elsewhere (found against the way robots
    # walk up, so where ``allow`` makes steps one-way, only over steps both ways: where these do
    # not join the marker to a feeder, the flow's way up could not be taken, and it is skipped)
    flow = (disjoint_pair(walk, down_from, feeders)
            if walk.allow is None or _two_way(walk, marker, set(feeders)) else None)
    if flow is not None and flow[1] and flow[1][0] == marker and flow[0] \
            and flow[0][-1] != marker:
        return flow
    for up_first in (True, False):
        if up_first:
            up = path_between(walk, [marker], feeders, banned=set(down_from) - set(feeders))
            if up is None:
                continue
            down = path_between(walk, down_from, exits, banned=set(up))
        else:
            down = path_between(walk, down_from, exits, banned={marker})
            if down is None:
                continue
            up = path_between(walk, [marker], feeders, banned=set(down))
        if up is not None and down is not None and not set(up) & set(down):
            return down, up
    return None


def _two_way(walk: Walkway, start: Site, goals: set[Site]) -> bool:
    """Whether walkway steps a robot may take both ways join ``start`` to a site of ``goals``."""
    seen = {start}
    stack = [start]
    while stack:
        a = stack.pop()
        if a in goals:
            return True
        for b in walk.steps(a):
            if b not in seen and a in walk.steps(b):
                seen.add(b)
                stack.append(b)
    return False


def entry_pair(walk: Walkway, marker: Site, down_from: Collection[Site],
               feeders: Collection[Site]) -> tuple[list[Site], list[Site]] | None:
    """Like :func:`marker_pair`, for a stage robots may enter away from the marker (at a level
    above the first, once the whole footprint stands: docs/handover.md): a way up from any end
    to a site of ``feeders`` and a way down from a site of ``down_from`` to another end, neither
    of them the marker, without a common site; ``(down, up)`` or None."""
    pair = disjoint_pair(walk, down_from, feeders, banned={marker})
    if pair is None or not pair[0] or not pair[1]:
        return None
    return pair


def disjoint_pair(walk: Walkway, down_from: Collection[Site], feeders: Collection[Site],
                  banned: Collection[Site] = ()) -> tuple[list[Site], list[Site]] | None:
    """Two walkway paths without a common site: one from a site of ``down_from`` to an end
    (the way down), one from an end to a site of ``feeders`` (the way up), or None.

    Both ends are height-1 sites beside the ground, so which is the entry and which the exit
    is free: this is a flow of two units from the two groups to the ends, found with two
    augmenting paths over sites split in two (each site carries at most one path). The
    network is never built: :func:`_arcs` lists each node's arcs when the search comes to it,
    in a fixed order (the augmenting paths, and so the two ways, depend on it).
    """
    ends = set(walk.ends())
    banned = set(banned)
    # the search only comes to sites a walkway path reaches from a group's site, so it needs
    # no walk of its own over them first
    def usable(group: Collection[Site]) -> list[Site]:
        return [c for c in group if c not in banned and walk.is_fixed(c)]

    net = _Network(walk, banned, ends, (usable(down_from), usable(feeders)))
    for _ in range(2):
        if not net.augment():
            return None
    down, up = net.path(_GROUPS[0]), net.path(_GROUPS[1])[::-1]
    # the flow runs from the feeders to the ends, so the way up is found against the way
    # robots walk it: where ``allow`` makes steps one-way, it may not be walkable
    if walk.allow is not None and not all(
            b in walk.steps(a) for a, b in itertools.pairwise(up)):
        return None
    return down, up


#: The nodes of :class:`_Network` that are not sites: a site ``c`` is split into ``(c, 0)``
#: (its way in) and ``(c, 1)`` (its way out), with one unit of capacity between them.
_SOURCE, _SINK = "source", "sink"
_GROUPS = ("down", "up")
_Node = Site | tuple[Site, int] | str


class _Network:
    """The flow network of :func:`disjoint_pair`, its arcs found as the search reaches them:
    source -> each group -> its sites; a site's way in -> its way out -> the way in of each
    site it steps to, and to the sink at an end. Every arc carries one unit; ``flow`` holds
    the arcs that carry it. A node's arcs come in the order in which a network built site by
    site (in row-major order) would list them, residual arcs included."""

    def __init__(self, walk: Walkway, banned: set[Site], ends: set[Site],
                 groups: tuple[list[Site], list[Site]]) -> None:
        self.walk, self.banned, self.ends = walk, banned, ends
        self.groups = dict(zip(_GROUPS, groups, strict=True))
        self.members = {g: set(m) for g, m in self.groups.items()}
        self.flow: set[tuple[_Node, _Node]] = set()

    def _steps(self, c: Site) -> Iterable[Site]:
        return self.walk.steps(c, self.banned)

    def arcs(self, u: _Node) -> list[tuple[_Node, bool]]:
        """``(head, whether it is an arc of the network)`` for each arc out of ``u``; an arc
        that is not is the residual reverse of the network's arc from ``head`` to ``u``."""
        if u == _SOURCE:
            return [(g, True) for g in _GROUPS]
        if isinstance(u, str):
            return [(_SOURCE, False), *(((c, 0), True) for c in self.groups[u])]
        site, side = u
        assert isinstance(site, tuple)
        if side == 1:
            out: list[tuple[_Node, bool]] = [((site, 0), False)]
            out += [((d, 0), True) for d in self._steps(site)]
            return out + [(_SINK, True)] * (site in self.ends)
        # at most one arc out of a way in has room: its own arc to the way out, or (once a unit
        # passes) the reverse of the arc the unit came in by; so their order does not matter
        x, y = site
        into: list[tuple[_Node, bool]] = [((site, 1), True)]
        tails: list[_Node] = [*_GROUPS]
        tails += [(d, 1) for d in ((x, y - 1), (x - 1, y), (x + 1, y), (x, y + 1))]
        for tail in tails:
            if (tail, u) in self.flow:
                into.append((tail, False))
        return into

    def augment(self) -> bool:
        """One more unit along a shortest augmenting path; False where there is none."""
        flow = self.flow
        came: dict[_Node, tuple[_Node, bool] | None] = {_SOURCE: None}
        queue: deque[_Node] = deque([_SOURCE])
        while queue and _SINK not in came:
            u = queue.popleft()
            for v, forward in self.arcs(u):
                if v not in came and (((u, v) not in flow) if forward else ((v, u) in flow)):
                    came[v] = (u, forward)
                    queue.append(v)
        if _SINK not in came:
            return False
        node: _Node = _SINK
        while (back := came[node]) is not None:
            tail, forward = back
            if forward:
                flow.add((tail, node))
            else:
                flow.discard((node, tail))
            node = tail
        return True

    def path(self, group: str) -> list[Site]:
        """The sites of the unit through ``group``, from the group to the sink."""
        path: list[Site] = []
        node: _Node = group
        while node != _SINK:
            # one arc out of each node on the unit's way carries it (a node carries one unit)
            here = node
            node = next(v for v, forward in self.arcs(here) if forward and (here, v) in self.flow)
            if isinstance(node, tuple) and node[1] == 0:
                site = node[0]
                assert isinstance(site, tuple)
                path.append(site)
        return path
