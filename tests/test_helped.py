"""Plans with help: staircases for reach, bridges, level stages, removal stages, switches.

Every plan here has passed the verifier inside the compiler; the tests check what the plan
costs against the lower bound, that it builds in the plan simulator with every robot off,
and the planner's parts one by one.
"""

from __future__ import annotations

import itertools
import json
import random
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from click.testing import CliRunner

from termesc.cli import main
from termesc.designs import FAMILY, scattered_slabs, separate_parts, tower_on_base
from termesc.plans.staged import Stage, dumps_staged
from termesc.plans.structpath import dumps
from termesc.search import compile_structure
from termesc.search.stages.helped import (
    _bridge_stages,
    _crop,
    ground_outside,
    lower_bound,
    take_down,
)
from termesc.search.stages.join import bridges
from termesc.search.stages.reach import behind_trenches, plan_reach
from termesc.search.stages.switches import (
    carried_in_trench,
    choose_switches,
    trench_walked,
    walked_in_trench,
)
from termesc.simulate import simulate
from termesc.structure import Structure
from tests.data.low_high import low_and_high

SAMPLES = Path(__file__).resolve().parent.parent / "samples"


def _compiled(heights: Any, **options: Any) -> Any:
    result = compile_structure(Structure(heights=np.asarray(heights, dtype=np.int64)),
                               time_limit_s=60, **options)
    assert result.status == "found", result.reason
    return result


def _builds(document: dict[str, Any], robots: int = 4) -> None:
    report = simulate(document, robots=robots, cache_distance_steps=6, seed=1)
    assert report.is_finished and not report.violations_total, report.summary()
    assert report.stages is not None and report.stages["ends_at_design"]


# -- the lower bound --------------------------------------------------------------------------
@pytest.mark.parametrize(("heights", "bound"), [
    (np.full((2, 2), 6), 30),            # a tower on bare ground: H(H - 1)
    (tower_on_base(6, 1), 20),           # on a base of 1: 2 * (4 + 3 + 2 + 1)
    (tower_on_base(5, 1, size=1), 12),   # a single site on the base
])
def test_the_lower_bound_of_a_tower(heights: Any, bound: int) -> None:
    assert lower_bound(Structure(heights=np.asarray(heights)))[0] == bound


def test_far_apart_parts_add_their_bounds_and_near_ones_do_not() -> None:
    far = np.zeros((2, 22), dtype=np.int64)
    far[:, 0:2] = far[:, 20:22] = 5
    total, each = lower_bound(Structure(heights=far))
    assert each == [20, 20] and total == 40
    near = np.zeros((2, 6), dtype=np.int64)
    near[:, 0:2] = near[:, 4:6] = 5
    total, each = lower_bound(Structure(heights=near))
    # each tower stands within reach of the other: one staircase can serve both
    assert total == max(each) < sum(each)


@pytest.mark.parametrize("name", ["tower on base 6/1", "single site on base", "ring wall",
                                  "separate parts"])
def test_the_plan_never_places_fewer_blocks_than_the_bound(name: str) -> None:
    result = _compiled(FAMILY[name]())
    stats = result.stats
    assert stats["temporary_blocks"] >= stats["lower_bound"]
    if result.staged is not None:
        assert stats["handover"] == "sensed"
        document = json.loads(dumps_staged(result.staged))
    else:  # parts joined by bridges under one build path, handed over to removal by sensing
        assert result.structpath.removal.handover == "sensed"
        document = json.loads(dumps(result.structpath))
    _builds(document)


# -- staircases for reach -----------------------------------------------------------------------
def _lanes(margin: int) -> tuple[np.ndarray, np.ndarray]:
    """A single site 5 high on a base of 1 reaching ``margin`` cells beyond it: the
    permanent and temporary heights of its staircases, checked to step by one block along
    each staircase's route (up one lane, down the other)."""
    plan = plan_reach(Structure(heights=tower_on_base(5, 1, size=1, margin=margin)))
    assert not isinstance(plan, str)
    perm, temp, _, (x0, y0) = _crop(plan)
    full = perm + temp
    for stair in plan.stairs:
        route = [(x - x0, y - y0) for x, y in stair.route]
        steps = [abs(int(full[b[1], b[0]]) - int(full[a[1], a[0]]))
                 for a, b in itertools.pairwise(route)]
        assert len(route) >= 4 and max(steps) <= 1
    return perm, temp


def test_a_single_site_on_a_small_base_gets_lanes_over_the_base_and_the_ground() -> None:
    perm, temp = _lanes(margin=1)
    assert ((temp > 0) & (perm == 0)).any() and ((temp > 0) & (perm > 0)).any()


def test_a_single_site_two_from_the_base_edge_gets_corner_lanes_along_the_base() -> None:
    """Lanes pointing out from the site would run off the base after two cells; turned along
    the site's sides, away from the corner cell, both fit on it: 3 + 2 + 1 blocks a lane and 3
    on the corner, 15 (the bound is 12), where the lanes over the ground beyond took 19."""
    perm, temp = _lanes(margin=2)
    assert int(temp.sum()) == 15
    assert not ((temp > 0) & (perm == 0)).any()


def test_a_courtyard_is_entered_down_from_its_wall() -> None:
    structure = Structure(heights=FAMILY["pillar in courtyard"]())
    plan = plan_reach(structure)
    assert not isinstance(plan, str)
    # the wall's staircase stands outside on the ground; one stands on the floor below the
    # wall, falling from it to the floor
    floors = [st for st in plan.stairs
              if all(plan.permanent[y, x] == 1 for (x, y), _ in st.blocks)]
    assert floors
    full = plan.permanent + plan.temporary
    beside_wall = [c for st in floors for c, _ in st.blocks if any(
        plan.permanent[c[1] + dy, c[0] + dx] == 4 for dx, dy in ((1, 0), (-1, 0), (0, 1),
                                                                (0, -1)))]
    assert any(full[y, x] == 3 for x, y in beside_wall)


def test_no_staircase_stands_behind_a_doorway_between_high_walls() -> None:
    cottage = np.ones((7, 9), dtype=np.int64)
    cottage[0, :] = cottage[-1, :] = cottage[:, 0] = cottage[:, -1] = 4
    cottage[-1, 4] = 1
    behind = behind_trenches(cottage)
    assert (4, 3) in behind and (4, 6) not in behind and (0, 0) not in behind
    plan = plan_reach(Structure(heights=cottage))
    assert not isinstance(plan, str)
    margin = plan.margin
    inside = {(x + margin, y + margin) for x, y in behind}
    assert not any(c in inside for st in plan.stairs for c, _ in st.blocks)


def test_a_part_left_one_way_in_gets_its_staircase_before_the_others_take_the_ground(
        monkeypatch: pytest.MonkeyPatch) -> None:
    """Found by a random search over 4 x 4 designs: lowest first and tallest first both give
    another part the ground that (3,2)'s only staircases need; fewest ways first serves it."""
    from termesc.search.stages import reach as reach_module

    heights = [[2, 2, 2, 2], [2, 4, 2, 2], [3, 4, 2, 4], [4, 3, 2, 3]]
    structure = Structure(heights=np.asarray(heights, dtype=np.int64))
    with monkeypatch.context() as patched:
        patched.setattr(reach_module, "ORDERS", reach_module.ORDERS[:2])
        refused = plan_reach(structure)
    assert isinstance(refused, str) and "the part at (3,2)" in refused
    assert not isinstance(plan_reach(structure), str)
    result = _compiled(heights, seed=0, workers=1)
    assert result.staged is not None and result.verification["verdict"] == "safe"
    _builds(json.loads(dumps_staged(result.staged)))


# -- removal ------------------------------------------------------------------------------------
def test_a_lane_from_the_ground_onto_a_base_comes_down_in_two_stages() -> None:
    plan = plan_reach(Structure(heights=tower_on_base(5, 1, size=1, margin=1)))
    assert not isinstance(plan, str)
    perm, temp, _, corner = _crop(plan)
    x0, y0 = corner
    stair = plan.stairs[0]
    cells = [(x - x0, y - y0) for (x, y), _ in stair.blocks]
    lanes = [(x - x0, y - y0) for x, y in stair.route]
    taken = take_down(perm, temp, cells, lanes)
    assert not isinstance(taken, str) and len(taken) == 2
    assert int(sum(m.sum() for m, _ in taken)) == int(temp.sum())


def test_a_tower_on_a_base_with_no_entry_keeps_its_way_out_until_the_tower_is_cleared() -> None:
    result = _compiled(FAMILY["tower on base 7/2"]())
    labels = [s.label for s in result.staged.stages if s.kind == "removal"]
    assert len(labels) >= 3  # the tower's staircase, the way out, the marker's pads (last)
    assert labels[-1].startswith("removal of staircase 1")


# -- bridges --------------------------------------------------------------------------------------
def test_bridges_join_every_part_over_empty_ground() -> None:
    design = Structure(heights=separate_parts())
    extra, rows = bridges(design)
    assert len(rows) == len(design.component_sizes) - 1
    assert all(design.heights[y, x] == 0 and extra[y, x] == 1 for row in rows for x, y in row)
    joined = Structure(heights=design.heights + extra)
    assert len(joined.component_sizes) == 1


@pytest.mark.parametrize("parts", [3, 5])
def test_slabs_whose_bridges_leave_teeth_are_joined_two_wide_under_one_build_path(
        parts: int, monkeypatch: pytest.MonkeyPatch) -> None:
    from termesc.search.stages import join

    design = scattered_slabs(parts)
    result = _compiled(design)
    stats = result.stats
    assert stats["help"] == "bridges" and stats["widened"] is True
    sp = result.structpath
    assert sp.kind == "path" and sp.removal.handover == "sensed"
    # every temporary block stands on empty ground and comes down
    temporary = sp.structure.temporary
    assert temporary is not None and int(temporary.sum()) == stats["temporary_blocks"]
    assert not (temporary.astype(bool) & (design > 0)).any()
    _builds(json.loads(dumps(sp)), robots=10)
    # over the bridges alone no single build path runs, and nothing else builds the design
    monkeypatch.setattr(join, "widened", lambda *_: None)
    plain = compile_structure(Structure(heights=design), time_limit_s=20)
    assert plain.structpath is None or plain.stats.get("help") != "bridges"


def test_verify_takes_a_design_in_parts_with_the_plan_that_joins_them(tmp_path: Path) -> None:
    design = tmp_path / "slabs.hmap"
    design.write_text("\n".join(" ".join(map(str, row)) for row in scattered_slabs(3).tolist())
                      + "\n", encoding="utf-8")
    plan = tmp_path / "slabs.structpath.json"
    runner = CliRunner()
    done = runner.invoke(main, ["compile", str(design), "-o", str(plan)])
    assert done.exit_code == 0, done.output
    assert "8 temporary blocks placed and taken away: 4 bridges joining the 5 parts" \
        in done.output
    checked = runner.invoke(main, ["verify", str(design), str(plan)])
    assert checked.exit_code == 0, checked.output
    assert "temporary blocks the design does not mark, checked to come down" in checked.output


# -- switches -------------------------------------------------------------------------------------
def test_an_exit_a_later_stage_raises_needs_a_sweep() -> None:
    """Stage 1 leaves from (1,0); stage 2 raises (1,0) to 2: a straggler of stage 1 walking to
    its exit would be stuck 2 high. The compiler's C3 counts the step off the exit."""
    first = np.zeros((1, 3), dtype=np.int64)
    first[0, 0] = 1
    one = Stage("path", (((1, 0), 1),), entry=(0, 0), exits=((1, 0),),
                edges=(((0, 0), (1, 0)),), path=((0, 0), (1, 0)))
    two = Stage("path", (((1, 0), 2), ((2, 0), 1)), entry=(0, 0), exits=((2, 0),),
                edges=(((0, 0), (1, 0)), ((1, 0), (2, 0))), path=((0, 0), (1, 0), (2, 0)))
    chosen = choose_switches(first, [one, two])
    assert chosen.switches == ("sweep",) and chosen.causes == ("walkable",)


def test_the_verifier_refuses_that_exit_under_an_immediate_switch(tmp_path: Path) -> None:
    result = _compiled([[1, 1, 3, 3]])
    doc = json.loads(dumps_staged(result.staged))
    assert doc["handover"]["rule"] == "sensed"
    path = tmp_path / "row.json"
    path.write_text(json.dumps(doc), encoding="utf-8")
    assert CliRunner().invoke(main, ["verify", str(path)]).exit_code == 0
    # every switch between two builds immediate: the static rules refuse it (C3, E651)
    kinds = [st["kind"] for st in doc["stages"]]
    switches = ["sweep" if (a == "removal") != (b == "removal") else "immediate"
                for a, b in itertools.pairwise(kinds)]
    doc["handover"]["switches"] = switches
    doc["handover"]["station"]["pads"] = 2 * switches.count("sweep")
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps(doc), encoding="utf-8")
    run = CliRunner().invoke(main, ["verify", str(bad)])
    assert run.exit_code == 1 and "E651" in run.output, run.output


# -- the command line -------------------------------------------------------------------------
@pytest.mark.parametrize("sample", ["castle.stl", "cottage.schem"])
def test_a_mesh_and_a_minecraft_build_go_to_a_plan_that_builds(sample: str,
                                                                tmp_path: Path) -> None:
    out = tmp_path / "plan.json"
    run = CliRunner().invoke(main, ["compile", str(SAMPLES / sample), "-o", str(out)])
    assert run.exit_code == 0, run.output
    assert "temporary blocks placed and taken away (lower bound" in run.stderr
    assert "found by the helped planner in" in run.stderr
    assert "hand-over sensed by the robots" in run.stderr
    doc = json.loads(out.read_text(encoding="utf-8"))
    assert doc["format_version"] == "1.3" and doc["structure"]["offset"]
    _builds(doc, robots=10)
    strict = CliRunner().invoke(main, ["compile", str(SAMPLES / sample), "--strict"])
    assert strict.exit_code == 1 and "without --strict" in strict.stderr


def test_the_marker_staircase_taken_down_in_two_keeps_the_marker_to_its_last_stage(
        monkeypatch: pytest.MonkeyPatch) -> None:
    """A single site 5 high on the edge of a base of 1: the marker stands on the foot of the
    staircase that comes down last, in two stages. Cut with the marker's block in the first
    of them, the plan left the marker at 0 before the last stage, and the verifier refused it
    (an internal error to the user). (The case was first a site off the middle of a 4 x 5
    base, which now gets corner lanes on the base, taken down in one stage. The plan with
    lanes that turn, tried after this one, is cheaper and comes down in one stage too: it
    is left out here.)"""
    from termesc.search.stages import helped

    monkeypatch.setattr(helped, "_turned_if_cheaper", lambda *args: args[6])
    heights = np.ones((3, 4), dtype=np.int64)
    heights[0, 1] = 5
    result = compile_structure(Structure(heights=heights))
    assert result.staged is not None
    staged = result.staged
    marker = staged.stages[0].entry
    removals = [s for s in staged.stages if not s.is_build]
    assert len(removals) >= 2
    assert all(marker not in dict(s.heights) for s in staged.stages[:-1] if not s.is_build)
    run = simulate(json.loads(dumps_staged(staged)), robots=10, seed=0)
    assert run.is_clean, run.summary()
    assert run.stages is not None and run.stages["ends_at_design"]


@pytest.mark.parametrize("rows", [[[3, 0, 0, 3]], [[2, 2, 0, 0, 5]]])
def test_parts_out_of_reach_joined_by_bridges_keep_the_marker_to_the_last_stage(
        rows: list[list[int]]) -> None:
    """Two parts apart, at least one out of reach: the marker stands on a staircase's foot,
    and bridges join the parts. The bridges' removal came after every staircase's, the
    marker's included, and the verifier refused the plan (an internal error to the user):
    the marker's staircase now comes down after the bridges."""
    result = compile_structure(Structure(heights=np.array(rows, dtype=np.int64)))
    assert result.staged is not None
    staged = result.staged
    labels = [s.label for s in staged.stages if not s.is_build]
    assert "removal of the bridges between the parts" in labels
    assert labels[-1].startswith("removal of staircase")
    run = simulate(json.loads(dumps_staged(staged)), robots=10, seed=0)
    assert run.is_clean, run.summary()
    assert run.stages is not None and run.stages["ends_at_design"]


def test_bridges_come_down_one_a_stage_each_starting_on_the_marker_s_part() -> None:
    """Robots find a removal path's start by walking round the marker's part (E655). Two
    bridges along a row from the marker's part to a far one: the far bridge's start is joined
    to the marker only through the near bridge, so taken in one stage the near one may go
    first and cut it off (the verifier refused such a plan, an internal error to the user).
    Each now has a stage of its own, the farthest start first."""
    perm = np.zeros((3, 7), dtype=np.int64)
    perm[1, 0], perm[1, 6] = 1, 2
    temp = np.zeros_like(perm)
    temp[1, 1:6] = 1
    rows = [[(1, 1), (2, 1), (3, 1)], [(4, 1), (5, 1)]]
    made = _bridge_stages(perm, temp, rows, rows, ground_outside(perm + temp), (0, 1))
    assert not isinstance(made, str), made
    stages, left = made
    assert [s.routes for s in stages] == [(((4, 1), (5, 1)),), (((1, 1), (2, 1), (3, 1)),)]
    assert [s.label for s in stages] == [f"removal of the bridges between the parts {k} of 2"
                                         for k in (1, 2)]
    assert not left.any()


def test_a_staircase_s_removal_paths_come_down_in_turn_where_one_cuts_another_off() -> None:
    """Random design 34 (noise, 3 x 3): a part of a staircase's removal had two paths, one
    ending at the marker; taken first, it left the marker standing alone and the other path's
    start cut off from it (E655, an internal error to the user). The paths of such a part now
    come down one a stage, each while its start is joined to the marker."""
    heights = np.array([[1, 5, 1], [2, 1, 4], [1, 3, 2]], dtype=np.int64)
    result = compile_structure(Structure(heights=heights))
    assert result.status == "found", result.reason
    assert result.staged is not None
    assert all(len(s.routes) == 1 for s in result.staged.stages
               if not s.is_build and "staircase" in s.label)
    run = simulate(json.loads(dumps_staged(result.staged)), robots=10, seed=0)
    assert run.is_clean, run.summary()
    assert run.stages is not None and run.stages["ends_at_design"]


@pytest.mark.slow
def test_a_design_whose_bridges_cut_one_another_off_gets_a_plan() -> None:
    """Random design 17 of bench_random_designs.py (towers of 6, 4 and 2 x 2 of 2 apart): its
    two bridges were taken in one stage, which the verifier refused (E655)."""
    rows = [[0] * 6 + [4] + [0] * 3, [0] * 10, [0] * 10, [0, 6, 6] + [0] * 7,
            [0, 6, 6] + [0] * 7, [0] * 10, [0] * 4 + [2, 2] + [0] * 4,
            [0] * 4 + [2, 2] + [0] * 4, [0] * 10, [0] * 10]
    result = compile_structure(Structure(heights=np.array(rows, dtype=np.int64)))
    assert result.status == "found", result.reason
    assert result.staged is not None
    run = simulate(json.loads(dumps_staged(result.staged)), robots=10, seed=0)
    assert run.is_clean, run.summary()
    assert run.stages is not None and run.stages["ends_at_design"]


def test_a_gap_between_high_parts_is_bridged_by_one_cell_taken_from_the_open_side() -> None:
    """A gap one site wide between parts 3 high: a bridge of one block on the gap's first cell
    joins them. Its remover climbs onto it empty-handed and takes its block standing on the
    open ground beyond the design's edge, so no robot holding a block stands in the gap (E608
    leaves out a removal path's first cell, which robots walk empty-handed; E623 asks for open
    ground where they step off). The rest of the gap, a corridor, holds no block."""
    heights = np.array([[3, 3, 0, 3, 3], [3, 3, 0, 3, 3]], dtype=np.int64)
    result = compile_structure(Structure(heights=heights))
    assert result.status == "found", result.reason
    assert result.stats["help"] == "staircases and stages"
    assert result.staged is not None
    x0, y0 = result.staged.offset
    bridge = [st for st in result.staged.stages if "bridges" in st.label]
    assert [st.routes for st in bridge] == [(((x0 + 2, y0),),)]
    assert all(not after[y0 + 1, x0 + 2] for after in result.staged.heights_after())
    _builds(json.loads(dumps_staged(result.staged)), robots=10)


def test_a_staircase_whose_removal_would_leave_a_trench_falls_to_fill_and_carve() -> None:
    """A tower 5 high on the edge of a base beside a block 4 high: the plan found had a removal
    stage whose removers walk a site in a trench (E608), which the verifier refused (an
    internal error to the user). The removal search now looks for trenches as the verifier
    does, so the helped planner's staircase cannot come down; fill and carve, which leaves the
    trench at (2,1) without temporary blocks, builds it."""
    heights = np.array([[1, 1, 5, 1, 1], [1, 1, 1, 1, 1], [1, 4, 4, 1, 1], [1, 4, 4, 1, 1],
                        [1, 1, 1, 1, 1]], dtype=np.int64)
    result = compile_structure(Structure(heights=heights), time_limit_s=30)
    assert result.status == "found", result.reason
    assert result.stats["help"] == "fill and carve"
    assert result.staged is not None
    _builds(json.loads(dumps_staged(result.staged)), robots=10)


def test_trench_walked_finds_a_build_stage_walking_a_trench() -> None:
    """The check build_stages makes of a plan before taking it (the level planners' walkways
    do not look at trenches): a stage walking (1,1) at height 1 between (1,0) and (1,2) 4 high
    walks a trench; with them 3 high it does not."""
    stage = Stage("path", (((2, 1), 1),), (0, 1), ((2, 1),),
                  (((0, 1), (1, 1)), ((1, 1), (2, 1))), ((0, 1), (1, 1), (2, 1)))
    deep = np.array([[0, 4, 0], [1, 1, 0], [0, 4, 0]], dtype=np.int64)
    assert trench_walked(deep, [stage]) == "stage 1 walks a site in a trench (E608)"
    assert trench_walked(np.where(deep == 4, 3, deep), [stage]) == ""


def _in_trench(c: tuple[int, int], low: Any, high: Any,
               steps: set[tuple[tuple[int, int], tuple[int, int]]]) -> bool:
    depth, width = low.shape
    x, y = c
    for a, b in (((x, y - 1), (x, y + 1)), ((x - 1, y), (x + 1, y))):
        if all(0 <= n[0] < width and 0 <= n[1] < depth and high[n[1], n[0]] > low[y, x] + 2
               for n in (a, b)) and not any((c, n) in steps or (n, c) in steps
                                            for n in (a, b)):
            return True
    return False


def test_walked_in_trench_is_its_definition() -> None:
    """On random heights and routes: a route's site lies in a trench exactly where, at its
    ``low`` height, both neighbours on one axis stand more than 2 above it at their ``high``
    ones and the route steps between it and neither."""
    rng = random.Random(3)
    seen = {True: 0, False: 0}
    kept = {True: 0, False: 0}
    for _ in range(3000):
        low, high = low_and_high(rng)
        depth, width = low.shape
        route = [(rng.randrange(width), rng.randrange(depth))]
        for _ in range(rng.randint(0, 6)):
            x, y = route[-1]
            dx, dy = rng.choice(((1, 0), (-1, 0), (0, 1), (0, -1)))
            if 0 <= x + dx < width and 0 <= y + dy < depth:
                route.append((x + dx, y + dy))
        expected = any(_in_trench(c, low, high, set(itertools.pairwise(route)))
                       for c in route)
        assert walked_in_trench(route, low, high) is expected
        seen[expected] += 1
        # removers hold a block on every cell but the first
        carried = any(_in_trench(c, low, high, set(itertools.pairwise(route)))
                      for c in route[1:])
        assert carried_in_trench(route, low, high) is carried
        kept[carried] += 1
    assert min(seen.values()) > 100
    assert min(kept.values()) > 100


def test_removal_paths_end_beside_the_ground_round_the_whole_footprint() -> None:
    """Two towers on a base: a removal path ended beside ground that an earlier removal had
    cleared but that the plan's footprint encloses. The verifier's R1 (beside the ground, on
    the outer perimeter of the stage's start) accepted it; robots walking round the whole
    footprint (the simulator's doors) could not get there, and the simulator refused the plan.
    Every removal path now starts and ends beside the ground round the whole footprint."""
    heights = np.ones((5, 6), dtype=np.int64)
    heights[1, 3] = heights[3, 3] = 3
    heights[3, 4] = 5
    result = compile_structure(Structure(heights=heights), time_limit_s=30)
    assert result.staged is not None
    run = simulate(json.loads(dumps_staged(result.staged)), robots=8, seed=0)
    assert run.is_clean, run.summary()
    assert run.stages is not None and run.stages["ends_at_design"]


def test_a_plan_the_time_limit_cuts_off_while_verifying_gives_up_with_a_hint(
        monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    """A staged plan found but not verified within the limit: gave up (exit 4), the plan's
    size in the reason, and a hint to give it five times the limit (each share grows with
    it); nothing written."""
    import termesc.search as search
    from termesc.search.limits import TimeLimitReached

    def slow(*_: Any) -> dict[str, Any]:
        raise TimeLimitReached

    monkeypatch.setattr(search, "verify_staged_result", slow)
    result = compile_structure(Structure(heights=tower_on_base(6, 1)), time_limit_s=30)
    assert result.status == "gave_up"
    assert result.reason.startswith("time limit of 30 s reached while verifying the staged "
                                    "structpath found (a plan of ")
    assert result.remedy.endswith("--time-limit 150 gives every step 5 times as long")
    design = tmp_path / "tower.npy"
    np.save(design, tower_on_base(6, 1))
    out = tmp_path / "plan.json"
    run = CliRunner().invoke(main, ["compile", str(design), "-o", str(out),
                                    "--time-limit", "30"])
    assert run.exit_code == 4
    assert "hint: the plan was found but not verified in time: --time-limit 150" in run.output
    assert not out.exists()


# -- the second attempt -------------------------------------------------------------------------
def test_staircases_not_found_without_the_way_out_are_not_found_with_it() -> None:
    """The way out across from the marker is added to staircases found, so where the search
    finds none without it, the search with it fails the same (compile_helped then skips it)."""
    rng = np.random.default_rng(5)
    refused = 0
    for _ in range(80):
        shape = (int(rng.integers(3, 6)), int(rng.integers(3, 6)))
        structure = Structure(heights=rng.integers(1, 6, size=shape).astype(np.int64))
        plain = plan_reach(structure)
        if isinstance(plain, str):
            refused += 1
            assert plan_reach(structure, far_exit=True) == plain
    assert refused > 5


@pytest.mark.parametrize(("fill_follows", "attempts"), [(True, 1), (False, 2)])
def test_after_the_way_out_failed_in_its_stages_fill_and_carve_gets_the_time(
        fill_follows: bool, attempts: int, monkeypatch: pytest.MonkeyPatch) -> None:
    from termesc.search.options import CompileOptions
    from termesc.search.stages import helped

    calls: list[bool] = []

    def failing(*args: Any, **_: Any) -> str:
        calls.append(args[5])
        return "no staged build of the design with its 8 temporary blocks: level 2: no route"

    monkeypatch.setattr(helped, "_plan_with", failing)
    # no height-1 site: the plan with the way out is tried first
    structure = Structure(heights=np.full((3, 3), 3, dtype=np.int64))
    result = helped.compile_helped(structure, CompileOptions(time_limit_s=30),
                                   fill_follows=fill_follows)
    assert result.status == "gave_up"
    assert calls == [True, False][:attempts]


def test_the_paths_of_one_removal_stage_share_no_site() -> None:
    """A tower 7 high on a small uneven base (found in review): a staircase came down in one
    stage with a path per group of its blocks, each found on its own, and two of them crossed
    the same site beside the lanes. The verifier refused the plan (E614), an internal error
    to the user; such a stage is no removal now, and the design gets a plan that builds."""
    heights = np.array([[1, 1, 1, 0, 2], [1, 2, 1, 1, 7], [1, 1, 0, 0, 1]], dtype=np.int64)
    result = compile_structure(Structure(heights=heights))
    assert result.status == "found" and result.staged is not None
    for stage in result.staged.stages:
        if not stage.is_build:
            held = [c for route in stage.routes for c in route]
            assert len(held) == len(set(held)), stage.label
    run = simulate(json.loads(dumps_staged(result.staged)), robots=10, seed=0)
    assert run.is_clean, run.summary()
    assert run.stages is not None and run.stages["ends_at_design"]
