"""Random small structpaths a user might draw by hand: the verifier and the simulator agree.

Each case is a random height map with a random depth-first tree from a height-1 perimeter
entry, plus random extra forward edges. Whatever the exhaustive verifier proves safe must be
built cleanly by the simulator, for several robot counts and seeds.
"""

from __future__ import annotations

import random

import pytest

from termesc.simulate import simulate
from termesc.structure import Structure
from termesc.verify import document_for, verify

Cell = tuple[int, int]


def _random_graph(rng: random.Random) -> tuple[list[list[int]], list[tuple[Cell, Cell]]] | None:
    width, depth = rng.randint(2, 4), rng.randint(1, 4)
    heights = [[rng.choice([1, 1, 1, 2, 2, 3]) for _ in range(width)] for _ in range(depth)]
    sites = {(x, y) for y in range(depth) for x in range(width)}
    entries = sorted(s for s in sites if (s[0] in (0, width - 1) or s[1] in (0, depth - 1))
                     and heights[s[1]][s[0]] == 1)
    if not entries:
        return None

    def step_ok(a: Cell, b: Cell) -> bool:
        return abs(heights[a[1]][a[0]] - heights[b[1]][b[0]]) <= 1

    entry = rng.choice(entries)
    rank = {entry: 0}
    stack = [entry]
    edges: list[tuple[Cell, Cell]] = []
    while stack:
        cur = stack[-1]
        free = [n for n in ((cur[0] + 1, cur[1]), (cur[0] - 1, cur[1]), (cur[0], cur[1] + 1),
                            (cur[0], cur[1] - 1))
                if n in sites and n not in rank and step_ok(cur, n)]
        if not free:
            stack.pop()
            continue
        nxt = rng.choice(free)
        rank[nxt] = len(rank)
        stack.append(nxt)
        edges.append((cur, nxt))
    if len(rank) != len(sites):
        return None
    for a in sorted(sites):
        for b in ((a[0] + 1, a[1]), (a[0], a[1] + 1)):
            if b in sites and rng.random() < 0.3 and step_ok(a, b):
                edge = (a, b) if rank[a] < rank[b] else (b, a)
                if edge not in edges:
                    edges.append(edge)
    return heights, edges


@pytest.mark.parametrize("seed", range(4))
def test_what_the_verifier_proves_safe_the_simulator_builds(seed: int) -> None:
    rng = random.Random(seed)
    proven = 0
    for _ in range(80):
        drawn = _random_graph(rng)
        if drawn is None:
            continue
        heights, edges = drawn
        doc = document_for(heights, edges, kind="graph", name="drawn")
        report = verify(Structure.from_rows(heights), doc, exhaustive=True, max_states=20_000)
        if report.verdict != "safe":
            continue
        proven += 1
        for robots in (1, 2, 5):
            for run in range(2):
                built = simulate(doc, robots=robots, cache_distance_steps=2, seed=run)
                assert built.is_finished and built.violations_total == 0, (heights, edges,
                                                                           robots, run)
    assert proven >= 3  # the generator does reach safe structpaths
