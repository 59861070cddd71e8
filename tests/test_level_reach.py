"""Reach asked level by level, and the first level raised along whole lines.

A plan built level by level raises level ``k`` from the heights ``min(full, k - 1)``: a site out
of reach at the end (a low site on a mound's edge, between a cliff and tall neighbours) may have
been within reach on every level it was raised on. The run planner's levels: a run with no
route yet waits for the others of its level, and the flat first level is raised along whole
lines where runs cut at steps of the target lose the ground beside their ends.
"""

from __future__ import annotations

import json
from typing import Any

import numpy as np
import pytest

from termesc.plans.staged import dumps_staged
from termesc.search import compile_structure
from termesc.search.scaffold.placement import reach
from termesc.search.stages import reach as reach_module
from termesc.search.stages.layer import Attempt, NoLayerStage
from termesc.search.stages.reach import ReachPlan, level_parts, peel_left, plan_reach
from termesc.search.stages.runs import RunPlanner
from termesc.simulate import simulate
from termesc.structure import Structure


def test_a_low_site_on_the_rim_is_a_ramp_while_the_levels_rise() -> None:
    # out of reach at the end (1 -> 3), within reach on every level: at level 3 the height-1
    # site leads up to the others at 2
    heights = np.array([[3, 3, 3], [3, 3, 3], [3, 1, 3]])
    assert reach(Structure(heights=heights)).parts
    assert level_parts(np.pad(heights, 1)) is None


def test_a_plateau_two_high_is_out_of_reach_on_its_third_level() -> None:
    heights = np.pad(np.full((2, 2), 3), 1)
    met = level_parts(heights)
    assert met is not None
    level, groups, _ = met
    assert level == 3
    assert [sorted(g) for g in groups] == [[(1, 1), (1, 2), (2, 1), (2, 2)]]


def test_a_tip_two_high_with_one_neighbour_is_a_dead_end_on_the_second_level() -> None:
    # (1,1) goes from 1 to 2 with only (1,0) beside it within a block: a route could enter it
    # only to leave the same way
    assert level_parts(np.pad(np.array([[1, 2, 1], [0, 2, 0]]), 1)) == (2, [[(2, 2)]], {(2, 2)})


#: A mound found by benchmarks/bench_level_reach.py: the orders on the final heights find no
#: staircases, the level order does.
MOUND = np.array([[6, 6, 3, 3], [6, 6, 3, 4], [6, 4, 4, 6], [4, 4, 5, 5]])


def test_the_level_order_is_tried_only_where_the_others_find_nothing() -> None:
    structure = Structure(heights=MOUND)
    with pytest.MonkeyPatch.context() as patched:
        patched.setattr(reach_module, "ORDERS", reach_module.ORDERS[:3])
        assert isinstance(plan_reach(structure), str)
    plan = plan_reach(structure)
    assert not isinstance(plan, str), plan
    assert level_parts(plan.permanent + plan.temporary) is None
    # where an older order serves, its staircases are kept
    tower = Structure(heights=np.full((2, 2), 6))
    with pytest.MonkeyPatch.context() as patched:
        patched.setattr(reach_module, "ORDERS", reach_module.ORDERS[:3])
        older = plan_reach(tower)
    assert not isinstance(older, str)
    assert np.array_equal(plan_reach(tower).temporary, older.temporary)


@pytest.mark.slow
def test_a_mound_only_the_level_order_reaches_compiles_and_builds() -> None:
    result = compile_structure(Structure(heights=MOUND), time_limit_s=60)
    assert result.status == "found", result.reason
    assert result.staged is not None
    report = simulate(json.loads(dumps_staged(result.staged)), robots=10,
                      cache_distance_steps=10, seed=0)
    assert report.is_clean and report.stages is not None and report.stages["ends_at_design"]


def _by_level(heights: np.ndarray) -> ReachPlan:
    with pytest.MonkeyPatch.context() as patched:
        patched.setattr(reach_module, "ORDERS", (reach_module.BY_LEVEL,))
        plan = plan_reach(Structure(heights=heights))
    assert not isinstance(plan, str), plan
    return plan


def test_the_level_order_serves_each_level_with_a_staircase_robots_can_walk() -> None:
    heights = np.full((3, 3), 5)
    heights[2, 1] = 2
    plan = _by_level(heights)
    assert level_parts(plan.permanent + plan.temporary) is None
    assert plan.count > 0


def _planner(heights: list[list[int]], marker: tuple[int, int], parity: int) -> RunPlanner:
    target = np.array(heights)
    beside = Structure(heights=target).outer_perimeter
    return RunPlanner(target, marker, beside, "north", lambda: False, parity)


def test_a_run_with_no_route_yet_waits_for_the_rest_of_its_level() -> None:
    # (0,1)'s only neighbour on the structure is (1,1), later in its line on one parity
    heights = [[0, 0, 0, 0], [1, 3, 3, 0], [0, 1, 1, 0]]
    for parity in (0, 1):
        stages = _planner(heights, (1, 2), parity)._by_runs(1)
        raised = [c for stage in stages for c in stage.sites]
        assert sorted(raised) == [(0, 1), (1, 1), (2, 1), (2, 2)]
        assert raised.index((0, 1)) > raised.index((1, 1))


def test_the_first_level_is_raised_along_whole_lines_where_cut_runs_lose_the_ground(
        monkeypatch: pytest.MonkeyPatch) -> None:
    # row 1 cut at the steps of its target: the run (1,1)-(2,1) has no ground beside its ends;
    # a stage that turns to the ground gets it on (below), so the turn is taken away here
    heights = [[3, 3, 3, 3], [1, 3, 3, 1], [1, 1, 1, 1]]
    every = sorted((x, y) for y in range(3) for x in range(4) if (x, y) != (0, 2))
    turned = _planner(heights, (0, 2), 0)._by_runs(1)
    assert sorted(c for stage in turned for c in stage.sites) == every
    monkeypatch.setattr(RunPlanner, "_to_ground", lambda self, order, final, allow: None)
    with pytest.raises(NoLayerStage):
        _planner(heights, (0, 2), 0)._by_runs(1)
    reasons: list[str] = []
    stages = _planner(heights, (0, 2), 0)._waiting(1, reasons)
    assert stages is not None and len(reasons) == 1  # runs cut at the steps: no way
    assert [(0, 1), (1, 1), (2, 1), (3, 1)] in [sorted(stage.sites) for stage in stages]
    raised = sorted(c for stage in stages for c in stage.sites)
    assert raised == every


def test_the_level_order_leaves_every_level_an_order_of_raising() -> None:
    # a plateau on sheer sides with a low shelf: every level it serves peels from its ways down
    heights = np.full((4, 6), 5)
    heights[0, 2] = 3
    plan = _by_level(heights)
    full = plan.permanent + plan.temporary
    assert level_parts(full) is None
    assert all(not peel_left(full, k) for k in range(2, int(full.max()) + 1))


def test_a_run_that_fails_half_way_leaves_no_trace_before_it_waits() -> None:
    heights = [[0, 0, 0, 0], [1, 3, 3, 0], [0, 1, 1, 0]]
    planner = _planner(heights, (1, 2), 1)
    real = planner._stages_of
    failed: list[list[tuple[int, int]]] = []

    def half_way(level: int, run: list[tuple[int, int]], turn: bool = False) -> list[Any]:
        if not failed:
            # the first run commits a stage for its first site, then finds no route
            failed.append(run)
            x, y = run[0]
            planner.heights[y, x] = level
            planner.planned += 1
            planner.block.add((run[0], run[0]))
            raise NoLayerStage(Attempt(level, 0, run[0]), "no route")
        return real(level, run, turn)

    planner._stages_of = half_way  # type: ignore[method-assign]
    stages = planner._by_runs(1)
    assert failed and planner.planned == len(stages)
    assert (failed[0][0], failed[0][0]) not in planner.block
    assert sorted(c for stage in stages for c in stage.sites) == [(0, 1), (1, 1), (2, 1), (2, 2)]
