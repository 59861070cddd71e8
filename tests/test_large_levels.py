"""Large designs: a level skips what failed at a level below.

On a design of ``LARGE_SITES`` sites or more the run planner does not try again, level after
level, what failed at a level below: its runs, and the layer planner keeping to linked steps.
On Vittoria (3,980 sites, 38 levels) those failures took most of each level's time. Here the
threshold is lowered so that a small pyramid counts as large, and the first failures are
forced, so that what is tried afterwards can be watched; the levels are still planned for real
and the plan is checked by the verifier.
"""

from __future__ import annotations

import json
from typing import Any

import numpy as np
import pytest

from termesc.plans.staged import dumps_staged
from termesc.search.stages import marker_candidates, to_staged
from termesc.search.stages import runs as runs_module
from termesc.search.stages.layer import Attempt, LayerPlanner, NoLayerStage
from termesc.search.stages.runs import RunPlanner
from termesc.structure import Structure
from termesc.verify import verify

#: a stepped pyramid (rings of 1 to 4), its rim of height 1 for the marker
PYRAMID = np.array([[min(x + 1, y + 1, 7 - x, 7 - y) for x in range(7)] for y in range(7)])


def _watched(patched: pytest.MonkeyPatch, fail_runs_at: int, fail_links_at: int
             ) -> tuple[list[int], list[tuple[int, bool]]]:
    """Records the levels whose runs are tried and the layer planners made (level, links);
    the runs fail at ``fail_runs_at``, the layer planner keeping to links at ``fail_links_at``."""
    runs_tried: list[int] = []
    layers_made: list[tuple[int, bool]] = []
    by_runs = RunPlanner._by_runs
    layer_plan = LayerPlanner.plan

    def watched_runs(self: RunPlanner, level: int, whole: bool = False,
                     wait: bool = True) -> Any:
        if not wait:
            runs_tried.append(level)
            if level == fail_runs_at:
                raise NoLayerStage(Attempt(level, 0, self.marker), "forced")
        return by_runs(self, level, whole, wait)

    def watched_layers(self: LayerPlanner) -> Any:
        layers_made.append((self.level, self.links))
        if self.links and self.level == fail_links_at:
            raise NoLayerStage(Attempt(self.level, 0, self.marker), "forced")
        return layer_plan(self)

    patched.setattr(RunPlanner, "_by_runs", watched_runs)
    patched.setattr(LayerPlanner, "plan", watched_layers)
    return runs_tried, layers_made


def _plan(large: bool, fail_runs_at: int = 2
          ) -> tuple[list[int], list[tuple[int, bool]], Any]:
    structure = Structure(heights=PYRAMID)
    target = np.asarray(structure.target, dtype=np.int64)
    marker = marker_candidates(structure)[0]
    with pytest.MonkeyPatch.context() as patched:
        patched.setattr(runs_module, "LARGE_SITES", 1 if large else 10**9)
        runs_tried, layers_made = _watched(patched, fail_runs_at=fail_runs_at, fail_links_at=3)
        planner = RunPlanner(target, marker, structure.outer_perimeter, "east", lambda: False)
        layers = planner.plan()
    return runs_tried, layers_made, to_staged(structure, layers)


def test_a_large_design_skips_above_a_level_what_failed_there() -> None:
    runs_tried, layers_made, staged = _plan(large=True)
    # the runs fail at level 2 and are not tried above; the layer planner keeping to links
    # fails at 3 (after it built level 2) and is not asked above either
    assert runs_tried == [1, 2]
    assert layers_made == [(2, True), (3, True), (3, False), (4, False)]
    report = verify(None, json.loads(dumps_staged(staged)))
    assert report.is_safe, report.violations


def test_a_smaller_design_tries_everything_at_every_level() -> None:
    runs_tried, layers_made, staged = _plan(large=False)
    # the runs are tried again at 3 and 4, and get through there: no layer planner is asked
    assert runs_tried == [1, 2, 3, 4]
    assert layers_made == [(2, True)]
    report = verify(None, json.loads(dumps_staged(staged)))
    assert report.is_safe, report.violations


def test_the_first_levels_failures_do_not_count() -> None:
    """Level 1 keeps rules of its own (runs end beside the ground): its runs failing says
    nothing of the levels above, which try them again."""
    runs_tried, layers_made, staged = _plan(large=True, fail_runs_at=1)
    assert runs_tried == [1, 2, 3, 4]
    assert layers_made[0] == (1, True)
    report = verify(None, json.loads(dumps_staged(staged)))
    assert report.is_safe, report.violations
