"""The simulator's world: the ground ring round any footprint, doors, bad documents."""

from __future__ import annotations

import itertools
import json

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from termesc.errors import InputError
from termesc.plans.staged import dumps_staged
from termesc.search import compile_structure
from termesc.simulate import build_world, simulate
from termesc.simulate.examples import band_document, graph_document, path_document
from termesc.simulate.removal_plan import _route_door
from termesc.simulate.world import _erase_loops, ring_places, ring_tour
from termesc.structure import Structure


@st.composite
def footprints(draw: st.DrawFn) -> list[list[int]]:
    """A random 4-connected footprint grown cell by cell in a small box."""
    width, depth = draw(st.integers(1, 7)), draw(st.integers(1, 7))
    cells = {(draw(st.integers(0, width - 1)), draw(st.integers(0, depth - 1)))}
    for _ in range(draw(st.integers(0, width * depth))):
        x, y = draw(st.sampled_from(sorted(cells)))
        dx, dy = draw(st.sampled_from([(1, 0), (-1, 0), (0, 1), (0, -1)]))
        if 0 <= x + dx < width and 0 <= y + dy < depth:
            cells.add((x + dx, y + dy))
    return [[1 if (x, y) in cells else 0 for x in range(width)] for y in range(depth)]


def _outside_neighbours(grid: list[list[int]]) -> set[tuple[int, int]]:
    """Empty cells 4-adjacent to a site and connected to the outside (by flood fill)."""
    depth, width = len(grid), len(grid[0])

    def empty(x: int, y: int) -> bool:
        return not (0 <= x < width and 0 <= y < depth) or grid[y][x] == 0

    seen = {(-1, -1)}
    todo = [(-1, -1)]
    while todo:
        x, y = todo.pop()
        for nx, ny in ((x + 1, y), (x - 1, y), (x, y + 1), (x, y - 1)):
            if -1 <= nx <= width and -1 <= ny <= depth and (nx, ny) not in seen and empty(nx, ny):
                seen.add((nx, ny))
                todo.append((nx, ny))
    return {(x, y) for x, y in seen
            if any(0 <= x + dx < width and 0 <= y + dy < depth and grid[y + dy][x + dx]
                   for dx, dy in ((1, 0), (-1, 0), (0, 1), (0, -1)))}


@given(grid=footprints())
def test_ring_is_a_closed_clockwise_walk_round_the_outside(grid: list[list[int]]) -> None:
    tour = ring_tour(grid, len(grid[0]), len(grid))
    for (ax, ay), (bx, by) in itertools.pairwise([*tour, tour[0]]):
        assert abs(ax - bx) + abs(ay - by) == 1
    assert _outside_neighbours(grid) <= set(tour)
    for x, y in tour:
        assert not (0 <= x < len(grid[0]) and 0 <= y < len(grid)) or grid[y][x] == 0
    # Clockwise on the page: the signed area of the walk (y downwards) is positive.
    area = sum(ax * by - bx * ay for (ax, ay), (bx, by) in itertools.pairwise([*tour, tour[0]]))
    assert area > 0


def test_notch_is_not_walked_into() -> None:
    # A one-cell notch at (1, 1): robots walking in and out of it would meet head on.
    world = build_world(path_document("u", [[1, 1, 1], [1, 0, 1], [1, 0, 1]],
                                      [(0, 2), (0, 1), (0, 0), (1, 0), (2, 0), (2, 1), (2, 2)]))
    assert (1, 1) not in world.tour
    assert (1, 2) not in world.tour
    report = simulate(path_document("u", [[1, 1, 1], [1, 0, 1], [1, 0, 1]],
                                    [(0, 2), (0, 1), (0, 0), (1, 0), (2, 0), (2, 1), (2, 2)]),
                      robots=6)
    assert report.is_clean


NOTCHED = [[1, 1, 1], [1, 1, 1], [1, 0, 1]]  # a one-cell notch at (1, 2) below (1, 1)


def test_robots_leaving_into_a_notch_come_back_to_its_mouth() -> None:
    # The exit (1, 1) can only be left into the notch. Robots coming back there and robots
    # walking past would meet head on inside it, so they come back to its mouth (1, 3).
    edges = [((0, 2), (0, 1)), ((0, 1), (0, 0)), ((0, 0), (1, 0)), ((1, 0), (2, 0)),
             ((2, 0), (2, 1)), ((2, 1), (1, 1)), ((2, 1), (2, 2))]
    doc = graph_document("notch-exit", NOTCHED, (0, 2), edges)
    world = build_world(doc)
    assert (1, 2) not in world.tour
    assert world.tour[world.exit_ground_pos[world.index[(1, 1)]]] == (1, 3)
    for seed in range(5):
        report = simulate(doc, robots=6, seed=seed)
        assert report.is_finished  # (these little graphs are not all sandwich-free)
        assert {v.kind for v in report.violations} <= {"sandwich"}


def test_entry_climbed_from_a_notch_is_reached_by_the_way_in() -> None:
    # The entry (1, 1) can only be climbed from the notch: the walk ends with the way in.
    edges = [((1, 1), (0, 1)), ((0, 1), (0, 0)), ((0, 1), (0, 2)), ((1, 1), (2, 1)),
             ((2, 1), (2, 0)), ((2, 0), (1, 0)), ((2, 1), (2, 2))]
    doc = graph_document("notch-entry", NOTCHED, (1, 1), edges)
    world = build_world(doc)
    assert world.tour[world.entry_ground_pos] == (1, 2)
    assert world.entry_ground_pos == len(world.tour) - 1
    assert world.tour[-2] == (1, 3)
    for seed in range(5):
        report = simulate(doc, robots=6, seed=seed)
        assert report.is_finished  # (these little graphs are not all sandwich-free)
        assert {v.kind for v in report.violations} <= {"sandwich"}


def test_exit_facing_only_a_courtyard_is_refused() -> None:
    # A thick ring round a one-cell courtyard; the path ends beside the courtyard, where no
    # cell of the outside touches it.
    heights = [[1, 1, 1, 1, 1], [1, 1, 1, 1, 1], [1, 1, 0, 1, 1], [1, 1, 1, 1, 1],
               [1, 1, 1, 1, 1]]
    sites = [(x, y) for y in range(5) for x in range(5) if heights[y][x]]
    # A DAG: everything flows from (0, 0) along a spanning tree whose only leaf is (2, 1).
    edges = _path_edges(sites, (0, 0), (2, 1))
    doc = graph_document("thick", heights, (0, 0), edges)
    with pytest.raises(InputError) as info:
        build_world(doc)
    assert info.value.details["pointer"] == "/exits"
    assert "exit (2,1) is not on the outer perimeter" in info.value.message


def _path_edges(sites: list[tuple[int, int]], start: tuple[int, int],
                end: tuple[int, int]) -> list[tuple[tuple[int, int], tuple[int, int]]]:
    """A Hamiltonian path from start to end over ``sites`` by depth-first search."""
    todo = set(sites)

    def search(path: list[tuple[int, int]]) -> list[tuple[int, int]] | None:
        if len(path) == len(sites):
            return path if path[-1] == end else None
        x, y = path[-1]
        for n in ((x + 1, y), (x, y + 1), (x - 1, y), (x, y - 1)):
            if n in todo and n not in path and (n != end or len(path) == len(sites) - 1):
                found = search([*path, n])
                if found:
                    return found
        return None

    found = search([start])
    assert found is not None
    return list(itertools.pairwise(found))


def test_band_world_has_merges_and_one_exit() -> None:
    world = build_world(band_document(4, 3))
    assert world.has_merges
    assert [world.coords[e] for e in world.exits] == [(3, 2)]


def _bfs_tree_document(grid: list[list[int]]) -> dict[str, object] | None:
    """A flat structpath over ``grid``: a breadth-first tree from the first outer site; None
    when a leaf (an exit) has no outside ground beside it."""
    flat = [[1 if v else 0 for v in row] for row in grid]
    depth, width = len(flat), len(flat[0])
    outside = _outside_neighbours(flat)
    sites = [(x, y) for y in range(depth) for x in range(width) if flat[y][x]]

    def on_perimeter(c: tuple[int, int]) -> bool:
        x, y = c
        return any((x + dx, y + dy) in outside for dx, dy in ((1, 0), (-1, 0), (0, 1), (0, -1)))

    entry = next(c for c in sites if on_perimeter(c))
    seen = {entry}
    order = [entry]
    edges = []
    for x, y in order:
        for n in ((x + 1, y), (x, y + 1), (x - 1, y), (x, y - 1)):
            if n in set(sites) and n not in seen:
                seen.add(n)
                order.append(n)
                edges.append(((x, y), n))
    parents = {a for a, _ in edges}
    if any(not on_perimeter(c) for c in sites if c not in parents and c != entry):
        return None
    return graph_document("blob", flat, entry, edges)


@given(grid=footprints(), robots=st.integers(1, 30), seed=st.integers(0, 1000))
def test_robots_never_jam_on_the_ground_round_any_footprint(grid: list[list[int]], robots: int,
                                                            seed: int) -> None:
    doc = _bfs_tree_document(grid)
    if doc is None or sum(map(sum, grid)) < 2:
        return
    report = simulate(doc, robots=robots, cache_distance_steps=3, seed=seed,
                      max_steps=400_000)
    assert report.stop_reason != "deadlock", report.summary()
    assert report.stop_reason != "stalled", report.summary()


#: Walls 3 high round a floor at the ground, with a door one cell wide in the top wall.
DOOR_HOUSE = [[3, 0, 3, 3, 3, 3, 3, 3]] + [[3] + [0] * 6 + [3] for _ in range(5)] + [[3] * 8]


def test_the_walk_leaves_out_a_courtyard_behind_a_door_one_cell_wide() -> None:
    """The wall follower goes in through the door, round the courtyard and out again, passing
    the door twice; robots walking so would meet head on in it and could fill the loop inside,
    each waiting for the one ahead. The walk robots make leaves the loop out."""
    tour = ring_tour(DOOR_HOUSE, 8, 7)
    inside = {(x, y) for x in range(1, 7) for y in range(1, 6)}
    assert inside & set(tour) and len(set(tour)) < len(tour)
    walk = _erase_loops(tour)
    assert len(set(walk)) == len(walk) and not inside & set(walk)
    assert (1, 0) not in walk and (1, -1) in walk  # the door, and the mouth outside it
    assert all(abs(a[0] - b[0]) + abs(a[1] - b[1]) == 1
               for a, b in zip(walk, walk[1:] + walk[:1], strict=True))


def test_robots_finish_a_house_whose_courtyard_door_is_one_cell_wide() -> None:
    """The compiled plan leaves robots on the courtyard's floor (an exit beside it): with the
    loop in the walk, 10 robots jammed in it after 106 steps; without, every count finishes."""
    result = compile_structure(Structure(heights=np.array(DOOR_HOUSE, dtype=np.int64)),
                               time_limit_s=30)
    assert result.status == "found" and result.staged is not None, result.reason
    document = json.loads(dumps_staged(result.staged))
    for robots in (1, 5, 10, 20):
        run = simulate(document, robots=robots, seed=0)
        assert run.is_clean, run.summary()
        assert run.stages is not None and run.stages["ends_at_design"]


#: A courtyard whose only door is the one-cell gap at (3,3).
BAY = [[1] * 7, [1, 0, 0, 0, 0, 0, 1], [1, 0, 0, 0, 0, 0, 1], [1, 1, 1, 0, 1, 1, 1]]


def test_a_door_in_a_bay_is_served_from_its_mouth_and_the_outside_comes_first() -> None:
    """A site with ring cells both outside and in the courtyard steps to the outside; one whose
    only ring cell beside it is in the courtyard is served from the bay's mouth below the gap,
    not from the walk cell nearest it across the wall."""
    full = ring_tour(BAY, 7, 4)
    walk = _erase_loops(full)
    places = ring_places(full, walk)
    outside = _route_door((0, 1), (0, 0), places, set(walk))
    inside = _route_door((1, 2), (1, 1), places, set(walk))
    assert outside is not None and walk[outside] == (-1, 1)
    assert inside is not None and walk[inside] == (3, 4)
    assert {walk[places[c]] for c in set(full) - set(walk)} == {(3, 4)}
