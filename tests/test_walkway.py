"""Walkways: the searches the stage planners make millions of times, against plain versions.

The flow of :func:`disjoint_pair` is found over a network whose arcs are listed as the search
reaches them; here it is compared with the same flow over a network built in full, and the
early stop of :func:`path_between` with a search over the whole walkway.
"""

from __future__ import annotations

import itertools
import random
from collections import deque
from collections.abc import Collection

import numpy as np
import pytest

from termesc.search.stages import walkway
from termesc.search.stages.walkway import Walkway, disjoint_pair, marker_pair, path_between
from termesc.structure import Site


def built_network_pair(walk: Walkway, down_from: Collection[Site], feeders: Collection[Site],
                       banned: Collection[Site] = ()
                       ) -> tuple[list[Site], list[Site]] | None:
    """The two ways over the whole split network, built before the search (node 2i: site i's
    way in, 2i + 1 its way out; sites in row-major order)."""
    ends = set(walk.ends())
    banned = set(banned)
    reached = walk.reach([*down_from, *feeders], banned)
    sites = sorted(reached, key=lambda c: (c[1], c[0]))
    if not ends.intersection(reached):
        return None
    index = {c: i for i, c in enumerate(sites)}
    n = len(sites)
    source, groups, sink = 2 * n, (2 * n + 1, 2 * n + 2), 2 * n + 3
    graph: list[list[list[int]]] = [[] for _ in range(2 * n + 4)]

    def arc(a: int, b: int) -> None:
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
            used = next(a for a in graph[node] if a[3] == 1 and a[1] == 0)
            used[1] = 1
            node = used[0]
            if node < 2 * n and node % 2 == 0:
                path.append(sites[node // 2])
        paths[group] = path
    return paths[0], paths[1][::-1]


def whole_search_path(walk: Walkway, starts: Collection[Site], goals: Collection[Site],
                      banned: Collection[Site] = ()) -> list[Site] | None:
    came = walk.reach(starts, banned)
    found = [s for s in came if s in set(goals)]
    if not found:
        return None
    best = min(found, key=lambda s: (came[s][1], s[1], s[0]))
    path = [best]
    while came[path[-1]][0] != path[-1]:
        path.append(came[path[-1]][0])
    return path[::-1]


def random_walkway(rng: random.Random) -> tuple[Walkway, list[Site]]:
    width, depth = rng.randint(3, 12), rng.randint(3, 12)
    heights = np.array([[rng.choice((1, 1, 1, 2, 2, 3, 0)) for _ in range(width)]
                        for _ in range(depth)], dtype=np.int64)
    sites = [(x, y) for y in range(depth) for x in range(width) if heights[y, x] > 0]
    raised = set(rng.sample(sites, min(len(sites), rng.randint(0, 8))))
    rim = [(x, y) for x, y in sites if x in (0, width - 1) or y in (0, depth - 1)]
    final = None
    if rng.random() < 0.5:
        final = heights + np.array([[rng.randint(0, 1) for _ in range(width)]
                                    for _ in range(depth)], dtype=np.int64)
    allow = None
    if rng.random() < 0.3:
        # one-way steps: never west (an arbitrary street plan)
        def allow(a: Site, b: Site) -> bool:
            return b[0] >= a[0]
    return Walkway(heights, raised, rim, final, allow), sites


def test_disjoint_pair_equals_the_built_network() -> None:
    rng = random.Random(0)
    compared = found = refused = 0
    for _ in range(900):
        walk, sites = random_walkway(rng)
        if len(sites) < 4:
            continue
        down_from = rng.sample(sites, rng.randint(1, 3))
        feeders = rng.sample(sites, rng.randint(1, 3))
        banned = set(rng.sample(sites, rng.randint(0, 2)))
        got = disjoint_pair(walk, down_from, feeders, banned)
        expected = built_network_pair(walk, down_from, feeders, banned)
        if expected is not None and walk.allow is not None and not all(
                b in walk.steps(a) for a, b in itertools.pairwise(expected[1])):
            # the flow found the way up against one-way steps: robots could not walk it
            refused += 1
            expected = None
        assert got == expected
        compared += 1
        if got is not None:
            found += 1
            down, up = got
            assert not set(down) & set(up)
            ends = set(walk.ends())
            assert (not down or down[-1] in ends) and (not up or up[0] in ends)
            for a, b in itertools.pairwise(down):
                assert b in walk.steps(a, banned)
            for a, b in itertools.pairwise(up):
                assert b in walk.steps(a, banned)
    # the comparison covers every outcome
    assert compared > 600 and 0 < found < compared and refused > 0


@pytest.mark.parametrize("seed", range(4))
def test_path_between_stops_early_with_the_same_path(seed: int) -> None:
    rng = random.Random(100 + seed)
    paths = 0
    for _ in range(200):
        walk, sites = random_walkway(rng)
        if len(sites) < 2:
            continue
        starts = rng.sample(sites, rng.randint(1, 2))
        goals = rng.sample(sites, rng.randint(1, 3))
        banned = set(rng.sample(sites, rng.randint(0, 2))) - set(starts)
        got = path_between(walk, starts, goals, banned)
        assert got == whole_search_path(walk, starts, goals, banned)
        paths += got is not None
    assert paths > 50


def test_marker_pair_ways_are_walkable_and_apart() -> None:
    # a 3 x 5 plate, the middle row raised: the way up from the marker at the north-west
    # corner and the way down to another end share no site
    heights = np.ones((3, 5), dtype=np.int64)
    rim = [(x, y) for y in range(3) for x in range(5) if x in (0, 4) or y in (0, 2)]
    walk = Walkway(heights, {(1, 1), (2, 1), (3, 1)}, rim)
    pair = marker_pair(walk, (0, 0), [(4, 1)], [(0, 1)])
    assert pair is not None
    down, up = pair
    assert up[0] == (0, 0) and up[-1] == (0, 1)
    assert down[0] == (4, 1) and down[-1] in set(walk.ends()) - {(0, 0)}
    assert not set(down) & set(up)


def test_marker_pair_skips_only_flows_robots_could_not_walk_up(
        monkeypatch: pytest.MonkeyPatch) -> None:
    """Where one-way steps leave no way both ways from the marker to a feeder, the flow is not
    looked for: the pairs are those found when it always is."""
    rng = random.Random(7)
    cases: list[tuple[Walkway, Site, list[Site], list[Site]]] = []
    for _ in range(700):
        walk, sites = random_walkway(rng)
        if len(sites) >= 4:
            cases.append((walk, rng.choice(sites), rng.sample(sites, rng.randint(1, 3)),
                          rng.sample(sites, rng.randint(1, 3))))
    got = [marker_pair(*case) for case in cases]
    skipped = sum(1 for walk, marker, _, feeders in cases if walk.allow is not None
                  and walkway._two_way(walk, marker, set(feeders)) is False)
    monkeypatch.setattr(walkway, "_two_way", lambda *_: True)
    assert got == [marker_pair(*case) for case in cases]
    assert skipped > 20 and sum(pair is not None for pair in got) > 50


@pytest.mark.parametrize("seed", range(4))
def test_steps_follow_the_walking_rule(seed: int) -> None:
    """A step goes to a neighbour in the grid that is not raised, at height 1 or more, at most
    one block up or down, and so at the final heights where those are given."""
    rng = random.Random(200 + seed)
    checked = 0
    for _ in range(60):
        walk, _sites = random_walkway(rng)
        h, end = walk.heights, walk.final
        for y in range(walk.depth):
            for x in range(walk.width):
                expected = []
                for dx, dy in ((0, -1), (1, 0), (0, 1), (-1, 0)):
                    nx, ny = x + dx, y + dy
                    if not (0 <= nx < walk.width and 0 <= ny < walk.depth):
                        continue
                    if (nx, ny) in walk.raised or h[ny, nx] < 1:
                        continue
                    if abs(int(h[ny, nx]) - int(h[y, x])) > 1:
                        continue
                    if end is not None and abs(int(end[ny, nx]) - int(end[y, x])) > 1:
                        continue
                    if walk.allow is not None and not walk.allow((x, y), (nx, ny)):
                        continue
                    expected.append((nx, ny))
                assert list(walk.steps((x, y))) == expected
                checked += 1
    assert checked > 1000


def test_a_second_unit_that_turns_back_into_a_site_takes_the_first_arc_listed() -> None:
    """A case (found by a random search) where the second augmenting path's choice depends on
    the order of the arcs out of a site's way out: the reverse of its own arc first, as in the
    network built in full; listing it last gives a longer way down."""
    heights = np.array([[1, 2, 2, 2, 2, 1, 0, 1, 1, 3], [0, 2, 1, 3, 1, 1, 1, 1, 1, 0],
                        [1, 1, 1, 2, 3, 3, 1, 1, 2, 2]], dtype=np.int64)
    final = np.array([[1, 2, 3, 2, 3, 1, 1, 2, 1, 4], [1, 3, 2, 3, 1, 2, 2, 2, 2, 0],
                      [1, 2, 2, 3, 4, 3, 1, 2, 2, 3]], dtype=np.int64)
    rim = [(x, y) for y in (0, 2) for x in range(10) if heights[y, x] > 0]
    walk = Walkway(heights, {(3, 1), (5, 1)}, rim, final)
    args = ([(3, 1), (9, 0), (2, 0)], [(3, 0), (4, 2)], {(3, 1), (1, 2)})
    got = disjoint_pair(walk, *args)
    assert got == built_network_pair(walk, *args)
    assert got == ([(2, 0), (1, 0), (0, 0)], [(2, 2), (3, 2), (4, 2)])
