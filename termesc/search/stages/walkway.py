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

    def height(self, site: Site) -> int:
        x, y = site
        if 0 <= x < self.width and 0 <= y < self.depth:
            return self._rows[y][x]
        return 0

    def is_fixed(self, site: Site) -> bool:
        return site not in self._raised and self.height(site) >= 1

    def steps(self, site: Site, banned: Collection[Site] = ()) -> Iterable[Site]:
        x, y = site
        rows, raised, width, depth = self._rows, self._raised, self.width, self.depth
        final = self._final
        allow = self.allow
        inside = 0 <= x < width and 0 <= y < depth
        here = rows[y][x] if inside else 0
        end = final[y][x] if final is not None and inside else 0
        for dx, dy in OFFSETS:
            nx, ny = x + dx, y + dy
            if not (0 <= nx < width and 0 <= ny < depth):
                continue
            h = rows[ny][nx]
            n = (nx, ny)
            if h >= 1 and -1 <= h - here <= 1 and n not in raised and n not in banned and (
                    final is None or -1 <= final[ny][nx] - end <= 1) and (
                    allow is None or allow(site, n)):
                yield n

    def linked(self, a: Site, b: Site) -> bool:
        """Whether neighbours ``a`` and ``b`` stay within a step of each other at the end."""
        if self._final is None:
            return True
        return abs(self._final[a[1]][a[0]] - self._final[b[1]][b[0]]) <= 1

    def ends(self) -> list[Site]:
        """Fixed height-1 sites beside the ground: where robots climb on and step off."""
        return sorted((s for s in self.beside_ground if self.is_fixed(s) and self.height(s) == 1),
                      key=lambda s: (s[1], s[0]))

    def reach(self, starts: Iterable[Site], banned: Collection[Site] = ()
              ) -> dict[Site, tuple[Site, int]]:
        """Breadth-first tree from ``starts`` over the walkway: site -> (the site before it,
        its distance); a start comes from itself."""
        came: dict[Site, tuple[Site, int]] = {}
        queue: deque[Site] = deque()
        for s in starts:
            if s not in banned and self.is_fixed(s) and s not in came:
                came[s] = (s, 0)
                queue.append(s)
        while queue:
            s = queue.popleft()
            d = came[s][1] + 1
            for n in self.steps(s, banned):
                if n not in came:
                    came[n] = (s, d)
                    queue.append(n)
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
    came = walk.reach(starts, banned)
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
    # way up comes out at the marker and the way down elsewhere
    flow = disjoint_pair(walk, down_from, feeders)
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
    augmenting paths over sites split in two (each site carries at most one path).
    """
    ends = set(walk.ends())
    banned = set(banned)
    reached = walk.reach([s for s in (*down_from, *feeders)], banned)
    sites = sorted(reached, key=lambda c: (c[1], c[0]))
    if not ends.intersection(reached):
        return None
    index = {c: i for i, c in enumerate(sites)}
    n = len(sites)
    source, groups, sink = 2 * n, (2 * n + 1, 2 * n + 2), 2 * n + 3
    # arcs: to, capacity, index of the reverse arc in the head's list
    graph: list[list[list[int]]] = [[] for _ in range(2 * n + 4)]

    def arc(a: int, b: int) -> None:
        # [head, residual capacity, index of the reverse arc, 1 for an arc of the network]
        graph[a].append([b, 1, len(graph[b]), 1])
        graph[b].append([a, 0, len(graph[a]) - 1, 0])

    arc(source, groups[0])
    arc(source, groups[1])
    for group, members in ((0, down_from), (1, feeders)):
        for c in members:
            if c in index:
                arc(groups[group], 2 * index[c])
    for c, i in index.items():
        arc(2 * i, 2 * i + 1)
        for d in walk.steps(c, banned):
            if d in index:
                arc(2 * i + 1, 2 * index[d])
        if c in ends:
            arc(2 * i + 1, sink)
    for _ in range(2):
        came: dict[int, tuple[int, int]] = {source: (-1, -1)}
        queue = deque([source])
        while queue and sink not in came:
            u = queue.popleft()
            for k, (v, cap, _rev, _fwd) in enumerate(graph[u]):
                if cap > 0 and v not in came:
                    came[v] = (u, k)
                    queue.append(v)
        if sink not in came:
            return None
        v = sink
        while v != source:
            u, k = came[v]
            graph[u][k][1] -= 1
            graph[v][graph[u][k][2]][1] += 1
            v = u
    paths: dict[int, list[Site]] = {}
    for group in (0, 1):
        path: list[Site] = []
        node = groups[group]
        while node != sink:
            # follow the network arc that carries this unit (each node carries at most one)
            nxt = next(a for a in graph[node] if a[3] == 1 and a[1] == 0)
            a_flow = nxt
            a_flow[1] = 1  # used up: a site on both paths cannot happen, but never walk twice
            node = a_flow[0]
            if node < 2 * n and node % 2 == 0:
                path.append(sites[node // 2])
        paths[group] = path
    return paths[0], paths[1][::-1]
