"""Build stages entering away from the marker under the sensed hand-over (docs/handover.md,
"Entries away from the marker"): allowed once the plan's whole footprint stands, found by
robots walking the ring from the station; the verifier's E654, the compiler's own check of the
same rule, the run planner's last resort, and a design that only such entries build sensed. A
removal path's start is found the same way (E655)."""

from __future__ import annotations

import itertools
import json
from typing import Any

import numpy as np
import pytest
from click.testing import CliRunner

import termesc.search.stages as stages_module
from termesc.cli import main
from termesc.designs import FAMILY, spire_on_pyramid, towers
from termesc.errors import REMEDIES
from termesc.plans.staged import Stage, dumps_staged
from termesc.search import compile_structure
from termesc.search.stages import _barrier_note, _layer_level, plan_levels
from termesc.search.stages.switches import entries_found
from termesc.simulate import simulate
from termesc.structure import Structure
from termesc.verify import verify
from tests.data.verify.random_stage_pairs import PairCase, build_stage, removal_stage

GROUND = {(x, y): int((x, y) == (0, 0)) for y in range(2) for x in range(3)}
ONE = dict.fromkeys(GROUND, 1)
# stage 1 lays the 3 x 2 strip from the marker (0,0) along a U; stage 2 raises (1,1) entering at
# (2,1), the U's far end, once the whole footprint stands
LATE = PairCase(3, 2, [build_stage(GROUND, ONE, [(0, 0), (1, 0), (2, 0), (2, 1), (1, 1), (0, 1)]),
                       build_stage(ONE, {**ONE, (1, 1): 2}, [(2, 1), (1, 1), (0, 1)])], "sweep")
# stage 1 lays only row 0; stage 2 enters at (2,0) and lays row 1, which is still on the ground
ROW = {**GROUND, (1, 0): 1, (2, 0): 1}
EARLY = PairCase(3, 2, [build_stage(GROUND, ROW, [(0, 0), (1, 0), (2, 0)]),
                        build_stage(ROW, ONE, [(2, 0), (2, 1), (1, 1), (0, 1)])], "sweep")


def codes(report: Any) -> list[str]:
    return [v.code for v in report.violations]


def _stages(case: PairCase) -> list[Stage]:
    out = []
    for st in case.stages:
        changed = tuple(sorted(((s, h) for s, h in st["end"].items() if h != st["start"][s]),
                               key=lambda p: (p[0][1], p[0][0])))
        path = tuple(st["path"])
        out.append(Stage("path", changed, path[0], (path[-1],),
                         tuple(itertools.pairwise(path)), path))
    return out


def test_an_entry_away_from_the_marker_once_the_footprint_stands_is_safe() -> None:
    report = verify(None, LATE.document())
    assert report.is_safe, report.violations
    explored = verify(None, LATE.document(), exhaustive=True, robots=3)
    assert explored.is_safe, explored.violations
    assert explored.stages is not None
    [pair] = explored.stages["pairs"]
    assert pair["explored"] == "yes" and set(pair["states"]) == {"1", "2", "3"}


def test_an_entry_away_from_the_marker_before_the_footprint_stands_is_e654() -> None:
    report = verify(None, EARLY.document())
    assert "E654" in codes(report)
    [found] = [v for v in report.violations if v.code == "E654"]
    assert "stage 2 enters at (2,0)" in found.message
    assert "(0,1), (1,1), (2,1)" in found.message  # the sites still on the ground
    # the same stage entering at the marker is no E654
    at_marker = PairCase(3, 2, [EARLY.stages[0],
                                build_stage(ROW, ONE, [(0, 0), (0, 1), (1, 1), (2, 1)])], "sweep")
    assert "E654" not in codes(verify(None, at_marker.document()))


def test_verify_prints_the_remedy_of_e654(tmp_path: Any) -> None:
    plan = tmp_path / "early.json"
    plan.write_text(json.dumps(EARLY.document()))
    run = CliRunner().invoke(main, ["verify", str(plan)])
    assert run.exit_code == 1
    assert f"remedy: {REMEDIES['E654']}" in run.output
    run = CliRunner().invoke(main, ["verify", str(plan), "--json"])
    [found] = [v for v in json.loads(run.output)["violations"] if v["code"] == "E654"]
    assert found["remedy"].startswith("start that stage at the marker")


# a strip of five from the marker (0,0), the other four temporary and taken one a stage
STRIP = {(x, 0): int(x == 0) for x in range(5)}
LAID = dict.fromkeys(STRIP, 1)


def _taken_one_by_one(order: list[int]) -> PairCase:
    stages = [build_stage(STRIP, LAID, [(x, 0) for x in range(5)])]
    heights = dict(LAID)
    for x in order:
        after = {**heights, (x, 0): 0}
        stages.append(removal_stage(heights, after, [[(x, 0)]]))
        heights = after
    return PairCase(5, 1, stages, "sweep")


def test_a_removal_starting_on_a_part_cut_off_from_the_marker_is_e655() -> None:
    # taken from the marker's end, (1,0) goes first and cuts (2,0)-(4,0) off from the marker
    report = verify(None, _taken_one_by_one([1, 2, 3, 4]).document())
    found = [v for v in report.violations if v.code == "E655"]
    assert [v.sites[0] for v in found] == [(2, 0), (3, 0), (4, 0)]
    assert found[0].message.startswith("stage 3 has a removal path starting at (2,0)")
    assert "cut off from the marker's (0,0)" in found[0].message
    # taken from the far end, every start is joined to the marker as its stage begins
    far_first = _taken_one_by_one([4, 3, 2, 1]).document()
    assert verify(None, far_first).is_safe
    explored = verify(None, far_first, exhaustive=True, robots=2)
    assert explored.is_safe, explored.violations


def test_a_start_another_path_of_its_stage_cuts_off_is_e655() -> None:
    # one stage takes (1,0) by a path of its own and (4,0)-(2,0) by another: (1,0) may go
    # first, and robots still coming for (4,0) then find no way round to it
    both = PairCase(5, 1, [build_stage(STRIP, LAID, [(x, 0) for x in range(5)]),
                           removal_stage(LAID, STRIP, [[(1, 0)], [(4, 0), (3, 0), (2, 0)]])],
                    "sweep")
    found = [v for v in verify(None, both.document()).violations if v.code == "E655"]
    assert [v.sites[0] for v in found] == [(4, 0)]


def test_a_start_joined_to_the_marker_only_by_its_own_path_is_no_e655() -> None:
    # one path takes the strip from its far end: that start is the last cell to go and stands
    # alone at the end (a staircase's foot, as in the seed's Sec. VI), but as the stage begins
    # it is joined to the marker through the path
    plan = PairCase(5, 1, [build_stage(STRIP, LAID, [(x, 0) for x in range(5)]),
                           removal_stage(LAID, STRIP, [[(4, 0), (3, 0), (2, 0), (1, 0)]])],
                    "sweep")
    report = verify(None, plan.document())
    assert report.is_safe, report.violations


def test_the_compiler_checks_the_same_rule_with_its_own_code() -> None:
    first = np.zeros((2, 3), dtype=np.int64)
    first[0, 0] = 1
    assert entries_found(first, _stages(LATE)) == ""
    why = entries_found(first, _stages(EARLY))
    assert why.startswith("stage 2 enters at (2,0), away from the marker")
    structure = Structure(heights=np.ones((2, 3), dtype=np.int64))
    assert _barrier_note(structure, _stages(LATE), (0, 0), "x") == ""
    assert "the barrier" in _barrier_note(structure, _stages(EARLY), (0, 0), "x")


def test_two_towers_cutting_a_strip_build_sensed_from_its_other_end() -> None:
    """Each tower fills the strip's width, so once the second tower's level stands 2 above the
    strip nothing beyond it is reached from the marker's end: that level enters from the far
    end (a barrier plan before)."""
    result = compile_structure(Structure(heights=towers((3, 4))))
    assert result.status == "found" and result.staged is not None
    staged = result.staged
    assert staged.handover.rule == "sensed"
    marker = staged.stages[0].entry
    away = [s for s in staged.stages if s.is_build and s.entry != marker]
    assert away and all(s.label.split(":")[0] != "level 1" for s in away)
    assert result.stats["entries_away"] == len(away)
    doc = dumps_staged(staged)
    report = verify(None, json.loads(doc))
    assert report.is_safe, report.violations
    run = simulate(json.loads(doc), robots=10, seed=0)
    assert run.is_clean, run.summary()
    assert run.stages is not None and run.stages["ends_at_design"]
    assert run.stages["entries_off_marker"] == len(away)
    assert run.stages["robots_off"] == 10


def test_entries_elsewhere_come_only_where_no_marker_serves(monkeypatch: Any) -> None:
    """A single site on a base has plans entering at the marker (from another marker than the
    first): entries elsewhere, tried on the first marker before the others, gave 6 stages
    entering away from it and 7 sweeps where the marker's plan has none and 3. (The run
    planner's stages alone: the layer planner's levels weighed against them may enter
    elsewhere.)"""
    monkeypatch.setattr(stages_module, "WEIGH_LAYERS", False)
    result = compile_structure(Structure(heights=FAMILY["single site on base"]()))
    assert result.staged is not None and result.staged.handover.rule == "sensed"
    marker = result.staged.stages[0].entry
    assert all(s.entry == marker for s in result.staged.stages if s.is_build)


def test_compile_says_how_many_stages_enter_elsewhere(tmp_path: Any) -> None:
    design = tmp_path / "towers.csv"
    design.write_text("\n".join(",".join(map(str, row)) for row in towers((3, 4))) + "\n")
    out = tmp_path / "towers.json"
    run = CliRunner().invoke(main, ["compile", str(design), "-o", str(out)])
    assert run.exit_code == 0, run.output
    doc = json.loads(out.read_text())
    marker = doc["stages"][0]["entry"]
    away = sum(1 for s in doc["stages"] if s["kind"] != "removal" and s["entry"] != marker)
    assert away and f"{away} build stages entered away from the marker" in run.output


@pytest.mark.slow
def test_three_towers_get_a_sensed_plan_with_no_more_blocks_than_the_barrier_had() -> None:
    """Three towers on a strip of 1: a barrier plan of 48 temporary blocks before stages could
    enter elsewhere; with outlets their sensed plan takes 66, so the plan without them is
    looked for after it, and kept."""
    result = compile_structure(Structure(heights=FAMILY["three towers"]()))
    assert result.staged is not None and result.staged.handover.rule == "sensed"
    assert result.stats["temporary_blocks"] <= 48
    doc = json.loads(dumps_staged(result.staged))
    assert verify(None, doc).is_safe
    run = simulate(doc, robots=10, seed=0)
    assert run.is_clean, run.summary()
    assert run.stages is not None and run.stages["ends_at_design"]


def _built(heights: Any) -> tuple[int, int, int]:
    """(stages, sweeps, simulated steps with 10 robots) of the default plan, verified and
    simulated to the design."""
    result = compile_structure(Structure(heights=heights))
    assert result.staged is not None and result.staged.handover.rule == "sensed"
    doc = json.loads(dumps_staged(result.staged))
    assert verify(None, doc).is_safe
    run = simulate(doc, robots=10, seed=0)
    assert run.is_clean, run.summary()
    assert run.stages is not None and run.stages["ends_at_design"]
    marker = result.staged.stages[0].entry
    # entries elsewhere only once the first level stands
    assert all(not s.label.startswith("level 1") for s in result.staged.stages
               if s.is_build and s.entry != marker)
    return len(result.staged.stages), result.staged.handover.switches.count("sweep"), \
        run.completion_time_steps


def test_the_layer_planners_levels_replace_the_runs_where_they_promise_a_quicker_build(
        monkeypatch: Any) -> None:
    """A tower on a base: the run planner makes one stage per run (19 stages, 3 sweeps); the
    layer planner's levels from the same marker, which robots can run by the sensed hand-over
    once the first level stands, make fewer. The weighed plan has fewer stages and sweeps and
    builds in fewer simulated steps."""
    design = FAMILY["tower on base 6/1"]()
    monkeypatch.setattr(stages_module, "WEIGH_LAYERS", False)
    alone = _built(design)
    monkeypatch.setattr(stages_module, "WEIGH_LAYERS", True)
    weighed = _built(design)
    assert weighed[0] + weighed[1] < alone[0] + alone[1]
    assert weighed[2] < alone[2]


def test_a_level_planned_alone_is_the_level_of_the_whole_plan() -> None:
    """The weighing plans the layer planner's levels one at a time, from the target cut at
    the level below: the premise that levels of two level-by-level plans mix is that every
    level starts from those heights, so each level planned alone is that level of the plan
    planned in one go."""
    structure = Structure(heights=spire_on_pyramid(3, 0))
    marker = min(structure.entry_candidates)
    whole = plan_levels(structure, marker)
    alone = [stage for level in range(1, int(structure.target.max()) + 1)
             for stage in (_layer_level(structure, marker, level, 0, float("inf")) or [])]
    assert len({s.level for s in whole}) == int(structure.target.max())
    assert [(s.level, s.sites, s.entry, s.exit, s.edges) for s in alone] == [
        (s.level, s.sites, s.entry, s.exit, s.edges) for s in whole]


@pytest.mark.parametrize("name", ["three towers", "tower on base 7/2"])
def test_the_run_planners_levels_start_from_the_target_cut_below(name: str,
                                                                 monkeypatch: Any) -> None:
    """The other half of that premise: in the run planner's plan (what the weighing starts
    from; here without it), the stages of each level start from the heights the plan ends at,
    cut at the level below (the marker at 1), and raise each of their sites by one block."""
    monkeypatch.setattr(stages_module, "WEIGH_LAYERS", False)
    result = compile_structure(Structure(heights=FAMILY[name]()))
    assert result.staged is not None
    builds = [s for s in result.staged.stages if s.is_build]
    marker = builds[0].entry
    end: dict[tuple[int, int], int] = {}
    for stage in builds:
        for site, level in stage.heights:
            end[site] = max(end.get(site, 0), level)
    heights = {site: int(site == marker) for site in end}
    levels = [stage.heights[0][1] for stage in builds]
    assert levels == sorted(levels) and levels[-1] == max(end.values())
    for k, stage in enumerate(builds):
        level = levels[k]
        assert {site for site, h in stage.heights} <= set(end)
        assert all(h == level for _, h in stage.heights)
        if k == 0 or levels[k - 1] != level:
            below = {site: max(min(h, level - 1), int(site == marker)) for site, h in end.items()}
            assert heights == below, f"level {level} starts elsewhere"
        for site, h in stage.heights:
            assert heights[site] == h - 1
            heights[site] = h
    assert heights == end
