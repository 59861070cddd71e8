"""The simulator as a judge: unsafe structpaths show their violations, safe ones never do, and
right of way at merges never deadlocks."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest
from hypothesis import example, given
from hypothesis import strategies as st

from termesc.simulate import simulate
from termesc.simulate.examples import band_document, graph_document, path_document

Cell = tuple[int, int]


def folded_sandwich_document() -> dict[str, Any]:
    """A flat 3 x 3 ring walked so that (1, 0) comes last, after both its east and west
    neighbours: its block must be pushed in between them (Fig. 2B)."""
    heights = [[1, 1, 1], [1, 0, 1], [1, 1, 1]]
    path = [(0, 0), (0, 1), (0, 2), (1, 2), (2, 2), (2, 1), (2, 0), (1, 0)]
    return path_document("folded-sandwich", heights, path)


def parallel_branches_document() -> dict[str, Any]:
    """Three adjacent parallel columns fed from the entry at (1, 0) (the hazard of Fig. 6C):
    the middle column can be filled after both of its neighbours."""
    edges: list[tuple[Cell, Cell]] = [((1, 0), (0, 0)), ((1, 0), (2, 0)), ((1, 0), (1, 1)),
                                      ((1, 1), (1, 2))]
    for x in (0, 2):
        edges += [((x, 0), (x, 1)), ((x, 1), (x, 2))]
    return graph_document("parallel-branches", [[1, 1, 1]] * 3, (1, 0), edges)


def test_folded_path_breaking_the_no_sandwich_rule_always_shows_it() -> None:
    for robots in (1, 3):
        report = simulate(folded_sandwich_document(), robots=robots, seed=0)
        kinds = [v.kind for v in report.violations]
        assert "sandwich" in kinds
        sandwich = next(v for v in report.violations if v.kind == "sandwich")
        assert sandwich.sites == ((0, 0), (1, 0), (2, 0))


def test_parallel_branches_sandwich_under_some_seed() -> None:
    doc = parallel_branches_document()
    seen = []
    for seed in range(30):
        report = simulate(doc, robots=3, cache_distance_steps=5, seed=seed)
        assert report.is_finished
        seen.append(any(v.kind == "sandwich" for v in report.violations))
    assert any(seen), "no seed showed the sandwich"
    assert not all(seen), "the hazard depends on the choices at the split"


def test_sample_structpaths_behave_as_labelled(samples_dir: Path) -> None:
    folder = samples_dir / "structpaths"
    if not folder.is_dir():
        pytest.skip("no hand-written structpath samples")
    for path in sorted(folder.glob("*.structpath.json")):
        doc = json.loads(path.read_text(encoding="utf-8"))
        reports = [simulate(doc, robots=4, cache_distance_steps=5, seed=s) for s in range(12)]
        if "handover" in path.name:  # a hand-over that strands robots: no run can finish
            assert not any(r.is_clean for r in reports), path.name
            continue
        assert all(r.is_finished for r in reports), path.name
        has_sandwich = any(v.kind == "sandwich" for r in reports for v in r.violations)
        if "unsafe" not in path.name:
            assert not has_sandwich, path.name
            assert all(r.violations_total == 0 for r in reports), path.name


@given(seed=st.integers(0, 2**32 - 1), robots=st.integers(1, 40),
       cache=st.integers(1, 12), width=st.integers(2, 5), rows=st.integers(2, 3))
@example(seed=28, robots=19, cache=1, width=5, rows=3)
def test_merges_never_deadlock(seed: int, robots: int, cache: int, width: int,
                               rows: int) -> None:
    # Random routing can need many trips to reach a far corner: a generous step limit.
    report = simulate(band_document(width, rows), robots=robots, cache_distance_steps=cache,
                      seed=seed, max_steps=300_000)
    assert report.is_finished, report.summary()
    assert report.violations_total == 0, report.summary()
    # a merge that deadlocks leaves robots waiting on the structure; many robots on a small
    # band may also queue on the ground at the entry for long (a warning in a finished run,
    # docs/simulation.md: with 19 robots, L = 1 and 15 sites one waited there for the whole
    # 172-step build)
    assert [s for s in report.stuck if s.is_on_structure] == [], report.stuck


@given(seed=st.integers(0, 2**32 - 1), robots=st.integers(2, 30))
def test_merges_with_heights_never_deadlock(seed: int, robots: int) -> None:
    # The band's middle rises to 2: merges happen at two levels.
    heights = [[1, 1, 1, 1], [1, 2, 2, 1], [1, 1, 1, 1]]
    report = simulate(band_document(4, 3, heights), robots=robots, cache_distance_steps=4,
                      seed=seed, max_steps=300_000)
    assert report.is_finished, report.summary()
    assert report.violations_total == 0, report.summary()


def test_unbuildable_target_is_reported_not_hung() -> None:
    # A tower of 3 between two height-1 sites: the rule never lets its top go on.
    doc = path_document("tower", [[1, 3, 1]], [(0, 0), (1, 0), (2, 0)])
    report = simulate(doc, robots=2, cache_distance_steps=3)
    assert not report.is_finished
    assert report.stop_reason == "stalled"
    assert report.blocks_placed == 3
    assert [v.kind for v in report.violations] == ["stalled"]


def test_rare_routes_are_slow_not_stalled() -> None:
    # On a 2 x 7 band a block for the top row's far end needs a robot to choose east at every
    # split (1 in 64 trips): long stretches without an attachment, but never a stall.
    report = simulate(band_document(7, 2), robots=1, cache_distance_steps=2, seed=0,
                      max_steps=500_000)
    assert report.is_clean, report.summary()
    assert report.completion_time_steps is not None
    assert report.completion_time_steps > 10 * report.parameters["stuck_after_steps"]


@st.composite
def straight_lines(draw: st.DrawFn) -> list[int]:
    """Heights of a straight line: ends at 1, every step between neighbours at most 1."""
    length = draw(st.integers(2, 14))
    heights = [1]
    for _ in range(length - 2):
        heights.append(max(1, heights[-1] + draw(st.integers(-1, 1))))
    while heights[-1] > 2:  # come back down so that the exit can be of height 1
        heights.append(heights[-1] - 1)
    heights.append(1)
    return heights


@given(heights=straight_lines(), robots=st.integers(1, 25), cache=st.integers(1, 15),
       seed=st.integers(0, 2**16))
def test_straight_lines_of_any_profile_are_built_exactly(heights: list[int], robots: int,
                                                         cache: int, seed: int) -> None:
    doc = path_document("profile", [heights], [(x, 0) for x in range(len(heights))])
    report = simulate(doc, robots=robots, cache_distance_steps=cache, seed=seed,
                      frame_every=10_000)
    assert report.is_clean, report.summary()
    assert report.blocks_placed == sum(heights) - 1
    assert report.frames[-1].heights.tolist() == [heights]
    assert sum(r.blocks_placed for r in report.robots) == report.blocks_placed


def test_a_block_being_attached_next_door_is_no_step_of_two() -> None:
    """Regression: robot A decides at n (its block pending) while robot B, at the split s just
    before it, decides on the other branch; B acts first in the next step (its site is later in
    the topological order than A's), and its block at s was compared with n's placed height, not
    with the pending block the rule had counted: a false "step of two". The structpath is
    verified safe; seed 39 with 3 robots and L = 1 showed it."""
    from termesc.structure import Structure
    from termesc.verify import verify

    rows = [[1, 1, 0, 0], [1, 2, 1, 1], [1, 1, 0, 0]]
    edges = [((1, 0), (1, 1)), ((1, 0), (0, 0)), ((0, 0), (0, 1)), ((0, 1), (0, 2)),
             ((0, 2), (1, 2)), ((1, 1), (1, 2)), ((1, 1), (2, 1)), ((2, 1), (3, 1))]
    doc = graph_document("pending-neighbour", rows, (1, 0), edges)
    assert verify(Structure.from_rows(rows), doc, exhaustive=True).is_safe
    for cache in (1, 2, 3):
        for seed in range(40):
            report = simulate(doc, robots=3, cache_distance_steps=cache, seed=seed)
            assert report.is_finished
            assert report.violations == (), (cache, seed, report.violations)
