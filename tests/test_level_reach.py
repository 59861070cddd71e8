"""Reach asked level by level, and the first level raised along whole lines.

A plan built level by level raises level ``k`` from the heights ``min(full, k - 1)``: a site out
of reach at the end (a low site on a mound's edge, between a cliff and tall neighbours) may have
been within reach on every level it was raised on. The run planner's levels: a run with no
route yet waits for the others of its level, and the flat first level is raised along whole
lines where runs cut at steps of the target lose the ground beside their ends.
"""

from __future__ import annotations

import numpy as np
import pytest

from termesc.search.scaffold.placement import reach
from termesc.search.stages import reach as reach_module
from termesc.search.stages.layer import NoLayerStage
from termesc.search.stages.reach import ReachPlan, level_parts, peel_left, plan_reach
from termesc.search.stages.runs import RunPlanner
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


def test_the_first_level_is_raised_along_whole_lines_where_cut_runs_lose_the_ground() -> None:
    # row 1 cut at the steps of its target: the run (1,1)-(2,1) has no ground beside its ends
    heights = [[3, 3, 3, 3], [1, 3, 3, 1], [1, 1, 1, 1]]
    with pytest.raises(NoLayerStage):
        _planner(heights, (0, 2), 0)._by_runs(1)
    reasons: list[str] = []
    stages = _planner(heights, (0, 2), 0)._waiting(1, reasons)
    assert stages is not None and len(reasons) == 1  # runs cut at the steps: no way
    assert [(0, 1), (1, 1), (2, 1), (3, 1)] in [sorted(stage.sites) for stage in stages]
    raised = sorted(c for stage in stages for c in stage.sites)
    assert raised == sorted((x, y) for y in range(3) for x in range(4) if (x, y) != (0, 2))


def test_the_level_order_leaves_every_level_an_order_of_raising() -> None:
    # a plateau on sheer sides with a low shelf: every level it serves peels from its ways down
    heights = np.full((4, 6), 5)
    heights[0, 2] = 3
    plan = _by_level(heights)
    full = plan.permanent + plan.temporary
    assert level_parts(full) is None
    assert all(not peel_left(full, k) for k in range(2, int(full.max()) + 1))
