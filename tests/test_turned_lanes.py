"""Staircase lanes that turn to keep to higher ground.

A straight lane falls one block a cell away from the part it serves; over a stepped base (a
spire on a pyramid) the base falls as fast, so every cell of the lane carries as many blocks as
the first. A lane that turns along a step of the base keeps to the higher ground and needs
fewer. The helped planner tries such lanes after its plan with straight ones, and keeps the
plan they give where it has fewer temporary blocks.
"""

from __future__ import annotations

import json
from itertools import pairwise
from typing import Any

import numpy as np
import pytest

from termesc.designs import FAMILY, tower_on_base
from termesc.plans.staged import dumps_staged
from termesc.search import compile_structure
from termesc.search.scaffold.placement import Grid, reach
from termesc.search.stages.reach import ReachPlan, general_stairs, plan_reach
from termesc.simulate import simulate
from termesc.structure import OFFSETS, Site, Structure


def _site_on_an_edge() -> Structure:
    heights = np.ones((3, 4), dtype=np.int64)
    heights[0, 1] = 5
    return Structure(heights=heights)


def _turns(route: tuple[Site, ...]) -> int:
    steps = [(b[0] - a[0], b[1] - a[1]) for a, b in pairwise(route)]
    return sum(1 for s, t in pairwise(steps) if s != t)


def _check_stairs(plan: ReachPlan) -> None:
    """Each staircase's route: steps between neighbours a block apart at most, up one lane
    and down the other, every cell of it above its permanent height, and (on the designs
    here, whose lanes land on the ground) both its ends beside the ground."""
    full = plan.permanent + plan.temporary
    depth, width = full.shape
    for stair in plan.stairs:
        route = stair.route
        for a, b in pairwise(route):
            assert abs(a[0] - b[0]) + abs(a[1] - b[1]) == 1
            assert abs(int(full[a[1], a[0]]) - int(full[b[1], b[0]])) <= 1
        heights = [int(full[y, x]) for x, y in route]
        rises = [b - a for a, b in pairwise(heights)]
        # up by one a cell, level across the tops (and the corner between them), down by one
        assert rises == sorted(rises, reverse=True) and rises.count(0) <= 2, heights
        for x, y in route:
            assert plan.temporary[y, x] > 0
        for x, y in (route[0], route[-1]):
            beside = [(x + dx, y + dy) for dx, dy in OFFSETS]
            assert any(0 <= a < width and 0 <= b < depth and full[b, a] == 0
                       for a, b in beside), (x, y)


def test_lanes_up_a_stepped_pyramid_turn_and_need_fewer_blocks() -> None:
    spire = Structure(heights=FAMILY["spire on pyramid"]())
    straight = plan_reach(spire)
    turned = plan_reach(spire, turns=True)
    assert isinstance(straight, ReachPlan) and isinstance(turned, ReachPlan)
    assert turned.count < straight.count
    assert any(_turns(st.route) > 2 for st in turned.stairs)
    _check_stairs(straight)
    _check_stairs(turned)


def test_no_lane_that_turns_stands_beside_the_part_but_at_its_top() -> None:
    spire = Structure(heights=FAMILY["spire on pyramid"]())
    found = reach(spire)
    grid = Grid(spire, max(p.height for p in found.parts) + 1, found)
    m = grid.margin
    part = {(x + m, y + m) for p in found.parts for x, y in p.sites}
    stairs = general_stairs(grid, sorted(part), grid.p, set(), turns=True)
    assert stairs
    for blocks, route in stairs:
        beside = [c for c in route
                  if any((c[0] + dx, c[1] + dy) in part for dx, dy in OFFSETS)]
        # the two lane tops, and the corner cell between them where the lanes meet at right
        # angles (diagonal to the part, so never beside it)
        assert len(beside) == 2, route
        assert len({c for c, _ in blocks}) == len(blocks)


def test_on_flat_ground_no_lane_turns() -> None:
    # every lane from a top falls to the ground in the same blocks: a turn saves none
    heights = np.zeros((6, 6), dtype=np.int64)
    heights[2:4, 2:4] = 5
    tower = Structure(heights=heights)
    a, b = plan_reach(tower), plan_reach(tower, turns=True)
    assert isinstance(a, ReachPlan) and isinstance(b, ReachPlan)
    assert np.array_equal(a.temporary, b.temporary)


def test_a_site_on_the_edge_of_a_base_gets_the_cheaper_plan_and_it_builds() -> None:
    design = _site_on_an_edge()
    straight = plan_reach(design)
    turned = plan_reach(design, turns=True)
    assert isinstance(straight, ReachPlan) and isinstance(turned, ReachPlan)
    assert turned.count < straight.count
    result = compile_structure(design)
    assert result.staged is not None
    assert result.stats["temporary_blocks"] < straight.count
    run = simulate(json.loads(dumps_staged(result.staged)), robots=10, seed=0)
    assert run.is_clean, run.summary()
    assert run.stages is not None and run.stages["ends_at_design"]


def test_a_tower_between_two_others_gets_lanes_that_turn_off_the_strip_in_a_gap() -> None:
    # three towers 4, 6 and 5 on a strip of 1, four cells apart: the lanes of the tallest fit
    # a gap only by turning off the strip onto the ground at its far end (the next tower
    # stands where a straight lane would land), which only the cheapest-first order reaches
    towers = Structure(heights=FAMILY["three towers"]())
    straight = plan_reach(towers)
    turned = plan_reach(towers, turns=True, cheapest=True)
    assert isinstance(straight, ReachPlan) and isinstance(turned, ReachPlan)
    assert turned.count < straight.count
    _check_stairs(turned)
    tallest = max(turned.stairs, key=lambda st: st.count)
    assert _turns(tallest.route) > 2


def test_where_turned_lanes_save_nothing_no_staged_build_is_tried_with_them(
        monkeypatch: pytest.MonkeyPatch) -> None:
    # a tower on a flat base: every lane costs the same, so the plan with turned lanes stops
    # at its staircases, before any build is planned
    from termesc.search.stages import helped

    seen: list[Any] = []
    original = helped._plan_with

    def spy(*args: Any, **kwargs: Any) -> Any:
        outcome = original(*args, **kwargs)
        if kwargs.get("turns"):
            seen.append(outcome)
        return outcome

    monkeypatch.setattr(helped, "_plan_with", spy)
    result = compile_structure(Structure(heights=tower_on_base(7, 2)))
    assert result.staged is not None
    assert seen and all(isinstance(o, str) and o.startswith(helped.NO_STAIRCASES)
                        and "none with fewer than" in o for o in seen)


@pytest.mark.parametrize("rows", [
    [[1, 1, 1, 1], [6, 2, 0, 0], [1, 1, 2, 1], [1, 1, 1, 1]],
    [[2, 1, 0], [0, 1, 0], [1, 1, 1], [1, 2, 4], [1, 0, 2]],
])
def test_a_cheaper_plan_with_turned_lanes_is_kept_only_once_it_verifies(
        rows: list[list[int]]) -> None:
    """Two random towers whose plan with turned lanes (26 and fewer blocks) the verifier
    refused: a lane zig-zagging over the base gave two removal paths of one stage the same
    cell beside it. Kept unchecked, it turned a design that compiled into an internal error;
    now the plan with straight lanes is written, and it builds."""
    result = compile_structure(Structure(heights=np.array(rows, dtype=np.int64)))
    assert result.status == "found" and result.staged is not None
    run = simulate(json.loads(dumps_staged(result.staged)), robots=10, seed=0)
    assert run.is_clean, run.summary()
    assert run.stages is not None and run.stages["ends_at_design"]
