"""Fill and carve, the last resort (termesc/search/stages/fill.py, docs/helped.md).

The plans are checked the way every plan is: the verifier (inside ``compile_filled``'s caller,
here called directly on the staged document) and the plan simulator, with every robot off and
the design standing at the end.
"""

from __future__ import annotations

import json
import time
from typing import Any

import numpy as np
import pytest
from click.testing import CliRunner

from termesc.cli import main
from termesc.plans.staged import dumps_staged
from termesc.search.options import CompileOptions, CompileResult
from termesc.search.stages import fill as fill_module
from termesc.search.stages import helped
from termesc.search.stages.fill import FILL_HELP, carve, compile_filled, fill, lowered_rims
from termesc.simulate import simulate
from termesc.structure import Structure
from termesc.verify import verify

#: A mound of 12 sites the helped planner gives up on (no route at its fourth level), from
#: the level-reach benchmark (docs/helped.md).
MOUND = [[4, 2, 4], [6, 6, 3], [4, 5, 3], [5, 6, 6]]


def _filled(rows: list[list[int]], seconds: float = 60.0) -> CompileResult:
    return compile_filled(Structure(heights=np.array(rows, dtype=np.int64)),
                          CompileOptions(time_limit_s=seconds))


def _document(result: CompileResult) -> dict[str, Any]:
    assert result.staged is not None
    data: dict[str, Any] = json.loads(dumps_staged(result.staged))
    return data


def test_a_mound_the_helped_planner_gives_up_on_is_filled_built_and_carved() -> None:
    result = _filled(MOUND)
    assert result.status == "found", result.reason
    assert result.stats["help"] == FILL_HELP
    staged = result.staged
    assert staged is not None
    assert verify(staged.structure, _document(result)).is_safe
    removals = [s for s in staged.stages if not s.is_build]
    # every temporary block taken, by runs along the removal paths: several in most stages
    assert sum(len(s.heights) for s in removals) == result.stats["temporary_blocks"]
    assert len(removals) < result.stats["temporary_blocks"]
    assert all(len(s.routes) == 1 for s in removals)
    for robots in (5, 10):
        run = simulate(_document(result), robots=robots, seed=0)
        assert run.is_clean, run.summary()
        assert run.stages is not None and run.stages["ends_at_design"]


def test_the_fill_stands_on_the_footprint_and_a_ring_with_two_lanes() -> None:
    heights = np.array(MOUND, dtype=np.int64)
    made = fill(heights)
    assert made is not None
    x0, y0 = made.offset
    perm, full = made.permanent, made.permanent + made.temporary
    # the design itself, unchanged, at the offset
    assert (perm[y0:y0 + 4, x0:x0 + 3] == heights).all()
    assert int(perm.sum()) == int(heights.sum())
    top = int(heights.max())
    # the ring round the footprint: ground cells filled to the top
    assert (full[y0 - 1, x0 - 1:x0 + 4] == top).all()
    assert (full[y0 + 4, x0 - 1:x0 + 4] == top).all()
    # two lanes, each rising one block a cell from a foot of height 1
    lanes = [(c, int(full[c[1], c[0]])) for c in zip(*np.nonzero(full)[::-1], strict=True)
             if not (y0 - 1 <= c[1] <= y0 + 4)]
    assert sorted(h for _, h in lanes) == sorted([*range(1, top)] * 2)


def test_a_site_with_one_way_down_holds_no_temporary_block() -> None:
    """The site 2 high between 4 and 4 across, 6 behind and the ring in front: its last
    temporary block would have one neighbour within a block of it, so none stands on it."""
    rows = [[4, 2, 4], [6, 6, 6], [6, 6, 6]]
    made = fill(np.array(rows, dtype=np.int64))
    assert made is not None
    x0, y0 = made.offset
    assert made.temporary[y0, x0 + 1] == 0
    assert made.temporary[y0 + 2, x0 + 1] == 0  # already at the top
    assert made.temporary[y0, x0] == 2


def test_ground_closed_in_by_the_design_stays_empty() -> None:
    """A courtyard's floor cell is ground no door is beside: a temporary block on it could
    never be carried off, so it stays empty."""
    rows = [[3, 3, 3], [3, 0, 3], [3, 3, 3]]
    made = fill(np.array(rows, dtype=np.int64))
    assert made is not None
    x0, y0 = made.offset
    assert made.temporary[y0 + 1, x0 + 1] == 0


def test_the_carving_takes_blocks_from_the_top_down_the_marker_last() -> None:
    result = _filled([[3, 3], [3, 1]])
    assert result.status == "found", result.reason
    staged = result.staged
    assert staged is not None
    removals = [s for s in staged.stages if not s.is_build]
    heights = [h for s in removals for _, h in s.heights]
    assert heights == sorted(heights, reverse=True)
    marker = staged.stages[0].entry
    assert removals[-1].heights[0][0] == marker


def test_a_basins_rims_are_lowered_for_the_first_phase() -> None:
    """The pillar's courtyard holds water the envelope would fill: its wall (corners too) is
    lowered to the floor, the pillar and the floor stay; a mound holds none."""
    from termesc.designs import pillar_in_courtyard

    design = np.pad(pillar_in_courtyard(4, 5), 1)
    low = lowered_rims(design)
    assert low is not None
    inner = low[1:-1, 1:-1]
    assert (inner[4, 4] == 5) and int(inner.max()) == 5
    assert (np.delete(inner.ravel(), 4 * 9 + 4) == 1).all()
    assert lowered_rims(np.pad(np.array(MOUND, dtype=np.int64), 1)) is None


def test_a_pillar_in_a_courtyard_is_built_in_phases() -> None:
    """The pillar's help cannot leave the courtyard once the wall stands (docs/helped.md,
    "Phases"): the pillar is built and its help taken away with the wall still at the
    floor's height, then the wall rises; verified, and built by 5 and 10 robots to the
    design."""
    from termesc.designs import FAMILY

    rows = FAMILY["pillar in courtyard"]().tolist()
    result = _filled(rows, seconds=20.0)
    assert result.status == "found", result.reason
    assert result.stats["fill"] == "phases"
    staged = result.staged
    assert staged is not None
    assert verify(staged.structure, _document(result)).is_safe
    kinds = [s.is_build for s in staged.stages]
    # build, carve, build again, carve: a build stage after the first removal
    first_removal = kinds.index(False)
    assert True in kinds[first_removal:]
    x0, y0 = staged.offset
    between = staged.heights_after()[kinds.index(True, first_removal) - 1]
    wall = between[y0, x0:x0 + 9]
    assert (wall == 1).all() and between[y0 + 4, x0 + 4] == 5
    removed = sum(len(s.heights) for s in staged.stages if not s.is_build)
    assert removed == result.stats["temporary_blocks"] == staged.temporary_blocks
    for robots in (5, 10):
        run = simulate(_document(result), robots=robots, seed=0)
        assert run.is_clean, run.summary()
        assert run.stages is not None and run.stages["ends_at_design"]


def test_compile_says_when_the_plan_fills_and_carves(monkeypatch: pytest.MonkeyPatch,
                                                     tmp_path: Any) -> None:
    """Where the helped planner gives up, compile falls back on fill and carve and says so.
    The helped planner is made to give up at once, to keep the test short."""
    def gives_up(structure: Structure, options: CompileOptions, *,
                 fill_follows: bool = False) -> CompileResult:
        assert fill_follows  # a small design: fill and carve comes next
        return CompileResult("gave_up", None, "made to give up", "helped", [], 0.0, {})

    monkeypatch.setattr(helped, "compile_helped", gives_up)
    design = tmp_path / "mound.hmap"
    design.write_text("\n".join(" ".join(map(str, row)) for row in MOUND) + "\n")
    out = tmp_path / "mound.json"
    run = CliRunner().invoke(main, ["compile", str(design), "-o", str(out)])
    assert run.exit_code == 0, run.output
    assert "the last resort, fill and carve" in run.output
    assert "found by fill and carve in" in run.output
    data = json.loads(out.read_text())
    assert data["compiler"]["options"]["help"] == FILL_HELP
    assert fill_module.FILL_HELP == FILL_HELP


def test_water_stands_in_a_bowl_and_runs_off_a_slope() -> None:
    bowl = np.array([[3, 3, 3, 0], [3, 0, 2, 0], [3, 3, 3, 0]], dtype=np.int64)
    level = fill_module.spill(bowl)
    # the middle fills to the rim's lowest way out (2, then the ground beyond)
    assert level[1, 1] == 2 and level[1, 2] == 2
    assert (level[bowl > 0][[0, 1, 2, 3]] == 3).all()
    slope = np.array([[1, 2, 3], [0, 1, 2]], dtype=np.int64)
    assert (fill_module.spill(slope) == slope).all()


def test_the_envelope_has_no_step_of_two_and_leaves_wet_cells_unfilled() -> None:
    """A single tower is wrapped in its diamond of slopes; a cell that holds water (the pit
    in the middle of a ring) keeps its own height, where a temporary block could never leave
    (docs/helped.md, "The envelope")."""
    tower = np.array([[4]], dtype=np.int64)
    made = fill(tower, "envelope")
    assert made is not None
    full = made.permanent + made.temporary
    x0, y0 = made.offset
    assert full[y0, x0] == 4 and made.temporary[y0, x0] == 0
    ys, xs = np.nonzero(full)
    # the cells at height k are those at k - 4 steps (across and along) from the tower
    assert all(int(full[y, x]) == 4 - abs(x - x0) - abs(y - y0) for y, x in zip(ys, xs,
                                                                                 strict=True))
    assert int(made.temporary.sum()) == sum(4 * d * (4 - d) for d in range(1, 4))
    ring = np.array([[3, 3, 3], [3, 1, 3], [3, 3, 3]], dtype=np.int64)
    made = fill(ring, "envelope")
    assert made is not None
    x0, y0 = made.offset
    assert made.temporary[y0 + 1, x0 + 1] == 0
    full = made.permanent + made.temporary
    dry = fill_module.spill(made.permanent) == made.permanent
    steps = [abs(int(full[y, x]) - int(full[y + dy, x + dx]))
             for y, x in zip(*np.nonzero(dry[:-1, :-1]), strict=True)
             for dx, dy in ((1, 0), (0, 1)) if dry[y + dy, x + dx]]
    assert max(steps) <= 1


def test_the_envelope_builds_what_the_plateau_cannot() -> None:
    """This three-site mound's plateau leaves a block no robot can take (the plateau's carving
    stops at its second layer); its envelope is built and carved, verified and simulated to
    the design."""
    rows = [[4, 2, 1], [0, 0, 1]]
    structure = Structure(heights=np.array(rows, dtype=np.int64))
    made = fill(np.array(rows, dtype=np.int64))
    assert made is not None
    result = _filled(rows)
    assert result.status == "found", result.reason
    assert result.stats["fill"] == "envelope"
    assert "plateau" not in result.reason
    staged = result.staged
    assert staged is not None
    assert verify(staged.structure, _document(result)).is_safe
    assert (staged.structure.heights[staged.offset[1]:, staged.offset[0]:][:2, :3]
            == structure.heights).all()
    # the skirt's ground goes from the outside in: some removal paths end beside ground that
    # earlier stages cleared, inside the ring round everything the plan ever stands on
    peak = np.maximum.reduce(staged.heights_after())
    ever = Structure(heights=peak).outside[1:-1, 1:-1]
    ends = [route[k] for s in staged.stages if not s.is_build for route in s.routes
            for k in (0, -1)]
    assert any(not helped.beside_outside(ever, c) for c in ends)
    run = simulate(_document(result), robots=5, seed=0)
    assert run.is_clean, run.summary()
    assert run.stages is not None and run.stages["ends_at_design"]


#: A plateau of 3 with four holes one cell wide (ground the plateau closes in, so they hold
#: no temporary block): on the row and the column between two of them, no first-level run
#: can end beside the ground, whatever the flow.
HOLES = [[3, 3, 3, 3, 3, 3, 3], [3, 3, 3, 0, 3, 3, 3], [3, 3, 3, 3, 3, 3, 3],
         [3, 0, 3, 3, 3, 0, 3], [3, 3, 3, 3, 3, 3, 3], [3, 3, 3, 0, 3, 3, 3],
         [3, 3, 3, 3, 3, 3, 3]]


def test_first_level_runs_between_holes_turn_to_the_ground() -> None:
    """The run between two holes goes on over sites still at the ground to one beside it
    (the robot walks on to step off there): the plan is found, verified and built by
    robots to the design."""
    result = _filled(HOLES, seconds=20.0)
    assert result.status == "found", result.reason
    staged = result.staged
    assert staged is not None
    assert verify(staged.structure, _document(result)).is_safe
    first = [s for s in staged.stages if s.is_build and all(h == 1 for _, h in s.heights)]
    # a turn: a first-level stage whose sites lie on no single row or column
    assert any(len({x for (x, _), _ in s.heights}) > 1 and len({y for (_, y), _ in s.heights}) > 1
               for s in first)
    for robots in (5, 10):
        run = simulate(_document(result), robots=robots, seed=0)
        assert run.is_clean, run.summary()
        assert run.stages is not None and run.stages["ends_at_design"]


def test_without_the_turn_the_envelope_of_the_holes_gives_up(
        monkeypatch: pytest.MonkeyPatch) -> None:
    """The same design's envelope with the turn taken away: every flow strands a run at the
    first level (the turn is what builds it; the plateau, whose ring is raised first, gets
    through without it)."""
    from termesc.search.stages import runs

    structure = Structure(heights=np.array(HOLES, dtype=np.int64))
    stats: dict[str, Any] = {"lower_bound": 0, "part_bounds": []}

    def envelope_within(seconds: float) -> object:
        start = time.perf_counter()
        return fill_module._filled(structure, CompileOptions(time_limit_s=seconds), "envelope",
                         start + seconds, stats, start)

    built = envelope_within(20.0)
    assert not isinstance(built, str) and built.status == "found"
    monkeypatch.setattr(runs.RunPlanner, "_to_ground", lambda self, order, final, allow: None)
    failed = envelope_within(20.0)
    assert isinstance(failed, str)
    assert "level 1: no route from the marker" in failed


#: Two parts one cell apart: the gap lies between sites 6 and 3 high.
GAP = [[0, 6, 0], [6, 6, 6], [0, 6, 0], [0, 0, 0], [0, 3, 0], [3, 3, 3]]
#: A house: walls 3 high round a floor of 1, and a door one cell wide at the floor's height.
HOUSE = [[3, 3, 3, 3, 3, 3], [3, 1, 1, 1, 1, 3], [3, 1, 1, 1, 1, 3], [3, 1, 1, 1, 1, 3],
         [3, 3, 1, 3, 3, 3]]


def _built_by_fill_and_carve(rows: list[list[int]]) -> None:
    result = _filled(rows, seconds=30.0)
    assert result.status == "found", result.reason
    staged = result.staged
    assert staged is not None
    assert verify(staged.structure, _document(result)).is_safe
    run = simulate(_document(result), robots=10, seed=0)
    assert run.is_clean, run.summary()
    assert run.stages is not None and run.stages["ends_at_design"]


def test_a_cell_in_a_trench_of_the_design_holds_no_temporary_block() -> None:
    """The stage taking the gap's last temporary block walks it and leaves it between a 6 and
    a 3 on the ground (E608): the fill leaves it empty, and the two parts are built."""
    made = fill(np.array(GAP, dtype=np.int64), "envelope")
    assert made is not None
    x0, y0 = made.offset
    assert made.temporary[y0 + 3, x0 + 1] == 0
    assert made.temporary[y0 + 3, x0] > 0  # beside the gap, the envelope stands
    _built_by_fill_and_carve(GAP)


def test_a_courtyard_behind_a_door_one_cell_wide_gets_no_help_inside() -> None:
    """The floor's last temporary blocks could only go by a way in and a way out through the
    one door (a way over the wall opens a drop of 2 behind it, R2): a floor cell has no two
    ways to the ground that share no cell, so none is filled; the walls rise round the
    finished floor."""
    for shape in ("plateau", "envelope"):
        made = fill(np.array(HOUSE, dtype=np.int64), shape)
        assert made is not None
        x0, y0 = made.offset
        floor = made.temporary[y0 + 1:y0 + 4, x0 + 1:x0 + 5]
        assert (floor == 0).all(), shape
        assert made.temporary.sum() > 0
    _built_by_fill_and_carve(HOUSE)


#: Walls 4 high round a courtyard at the ground, its door a gap one cell wide in the east wall.
DOOR_IN_A_TRENCH = [[4, 4, 4, 4, 4], [4, 0, 0, 0, 0], [4, 0, 0, 0, 4], [4, 0, 0, 0, 4],
                    [4, 4, 4, 4, 4]]


def test_a_courtyard_whose_door_is_a_trench_is_left_dry_like_a_basin() -> None:
    """The door stands between two sites 4 high: no robot may walk it once they stand, so the
    courtyard's help could not leave by it, and the envelope leaves the courtyard unfilled
    as it does a basin's inside (before, its carving found no way at layer 3 and the design
    gave up)."""
    made = fill(np.array(DOOR_IN_A_TRENCH, dtype=np.int64), "envelope")
    assert made is not None
    x0, y0 = made.offset
    assert not made.temporary[y0 + 1:y0 + 4, x0 + 1:x0 + 5].any()
    assert made.temporary.sum() > 0
    _built_by_fill_and_carve(DOOR_IN_A_TRENCH)


#: A spike 6 high whose neighbours on three sides are trench cells of the design (1 high,
#: between the spike and a 5 beyond): only the 5 south of it can stand within a block of its
#: upper blocks, and the fill may raise none of the others.
SPIKE = [[0, 0, 0, 5, 0, 0, 0], [0, 0, 0, 1, 0, 0, 0], [0, 5, 1, 6, 1, 5, 0],
         [0, 0, 0, 5, 0, 0, 0], [0, 0, 0, 5, 0, 0, 0]]


def test_a_block_is_attached_only_with_two_neighbours_within_a_block_below_it() -> None:
    """The robot rule: it stands on a successor at the cell's height, having come from a
    predecessor a block higher or finished at that height, two different neighbours."""
    # a 2 beside a 3: each has one neighbour, neither can get its second block
    assert fill_module.unsupported(np.array([[2, 3]])) == ((0, 0), 2)
    assert fill_module.unsupported(np.array([[2, 2], [2, 1]])) is None
    # a later phase: the middle's second block needs a neighbour at 1 to step to, and its
    # neighbours already stand at 4, or at 2; standing at 1, they do for every block
    full = np.array([[4, 4, 4], [4, 3, 4], [4, 4, 4]])
    for around, found in ((4, ((1, 1), 2)), (2, ((1, 1), 2)), (1, None)):
        start = np.full((3, 3), around)
        start[1, 1] = 0
        assert fill_module.unsupported(full, start) == found, around


def test_every_design_the_stage_planners_build_has_its_blocks_supported() -> None:
    """The condition is necessary: on random small designs, no design it flags gets a plan
    from the stage planners, and every one that gets a plan passes it."""
    from termesc.search.stages import build_stages

    rng = np.random.default_rng(7)
    built = flagged = 0
    for _ in range(40):
        rows = rng.integers(1, 4, size=(3, 3))
        rows[0, 0] = 1  # a place for the marker
        found = build_stages(Structure(heights=rows.astype(np.int64)),
                             CompileOptions(time_limit_s=5.0))
        flags = fill_module.unsupported(rows) is not None
        assert not (flags and not isinstance(found, str)), rows
        built += not isinstance(found, str)
        flagged += flags
    assert built >= 5 and flagged >= 10  # both kinds were met


def test_a_temporary_block_without_two_neighbours_below_it_is_filled_lower() -> None:
    perm = np.zeros((3, 3), dtype=np.int64)
    full = np.array([[0, 4, 0], [2, 5, 2], [0, 0, 0]])
    assert fill_module._lower_unsupported(perm, full, {(1, 1), (1, 0)})
    # the middle: its neighbours stand at 4, 2, 2, 0, so its top block is 3; the 4 above it
    # then has no neighbour within a block and comes down to one block, on the ground
    assert full[1, 1] == 3 and full[0, 1] == 1  # a first block needs no neighbour
    perm[1, 1] = 5
    full = perm.copy()
    assert not fill_module._lower_unsupported(perm, full, {(1, 1)})  # the design stays


def test_a_spike_among_trench_cells_is_built_in_capped_phases() -> None:
    """No fill of the whole design can be built: each says which block of which cell no robot
    can attach, in the design's coordinates, at once instead of planning until its time runs
    out (soup.stl gave up after 52 s so, then after 10). The plan in capped phases builds it
    (the spike first, while the cells round it stand low)."""
    g = np.array(SPIKE, dtype=np.int64)
    made = fill_module.fill(g, "envelope")
    assert made is not None
    assert fill_module._unattachable(made.permanent + made.temporary, None, made.offset) \
        .startswith("no robot can attach block 3 of the cell at (3,2)")
    clock = time.perf_counter()
    result = _filled(SPIKE)
    assert result.status == "found", result.reason
    assert result.stats["fill"] == "capped phases"
    assert time.perf_counter() - clock < 30


def _disc(radius: float, height: int) -> list[list[int]]:
    n = int(2 * radius) + 1
    ys, xs = np.mgrid[0:n, 0:n]
    middle = (n - 1) / 2
    inside = (xs - middle) ** 2 + (ys - middle) ** 2 <= radius * radius
    return np.where(inside, height, 0).tolist()  # type: ignore[no-any-return]


def _outlets(made: fill_module.Fill) -> frozenset[tuple[int, int]]:
    return Structure(heights=made.permanent, temporary=made.temporary).outer_perimeter


def test_a_round_plateau_has_a_level_with_no_order_and_the_box_builds_it(
        monkeypatch: pytest.MonkeyPatch) -> None:
    """A disc's plateau: each row of a level is longer than the one before it at both ends,
    and the ends have nothing beside them, so no order of raising gets past the row where it
    widens (the peel closure from the ways down leaves it); the box's rows all end at its
    sides. The box is tried because the plateau is shown to be out of reach, and its plan is
    verified and built, with fewer temporary blocks and stages than the envelope's."""
    disc = _disc(3.5, 6)
    plateau = fill(np.array(disc, dtype=np.int64), "plateau")
    box = fill(np.array(disc, dtype=np.int64), "box")
    assert plateau is not None and box is not None
    level = fill_module.unordered(plateau.permanent + plateau.temporary, _outlets(plateau))
    assert level is not None and level[0] == 3
    assert fill_module.unordered(box.permanent + box.temporary, _outlets(box)) is None
    # the box: every open ground cell of the ring's bounding box stands at the top
    top = box.permanent + box.temporary
    rows, cols = np.nonzero(top == 6)
    assert (top[rows.min():rows.max() + 1, cols.min():cols.max() + 1] == 6).all()
    result = _filled(disc, seconds=30.0)
    assert result.status == "found", result.reason
    assert result.stats["fill"] == "box"
    _built_by_fill_and_carve(disc)
    monkeypatch.setattr(fill_module, "SHAPES", ("plateau", "envelope"))
    envelope_only = _filled(disc, seconds=30.0)
    assert envelope_only.status == "found", envelope_only.reason
    assert result.stats["temporary_blocks"] < envelope_only.stats["temporary_blocks"]
    assert result.stats["stages"] < envelope_only.stats["stages"]


def test_the_box_leaves_a_closed_courtyard_empty() -> None:
    walls = [[3, 3, 3, 3, 3], [3, 0, 0, 0, 3], [3, 0, 0, 0, 3], [3, 3, 3, 3, 3]]
    made = fill(np.array(walls, dtype=np.int64), "box")
    assert made is not None
    x0, y0 = made.offset
    assert not made.temporary[y0 + 1:y0 + 3, x0 + 1:x0 + 4].any()
    assert made.temporary.sum() > 0


def test_the_box_comes_before_the_envelope_only_where_it_needs_few_more_blocks() -> None:
    """A disc: its box needs fewer blocks than its envelope, so it is tried first; a diagonal
    line of blocks leaves most of its bounding box to be filled, far more than the envelope's
    skirt, so its box comes after the envelope; and where the plateau was not shown out of
    reach, no box."""
    disc = np.array(_disc(3.5, 6), dtype=np.int64)
    wall = np.zeros((9, 9), dtype=np.int64)
    wall[np.arange(9), np.arange(9)] = 3  # a diagonal: its bounding box is nearly all ground
    made: dict[str, fill_module.Fill | None] = {}
    last = ["phases", "capped"]
    for heights, doomed, order in ((disc, True, ["plateau", "box", "envelope", *last]),
                                   (wall, True, ["plateau", "envelope", "box", *last]),
                                   (disc, False, ["plateau", "envelope", *last])):
        shapes = list(fill_module.SHAPES)
        fill_module._box_or_envelope(shapes, heights, doomed, made)
        assert shapes == order


def test_every_removal_starts_in_the_marker_s_part() -> None:
    """Robots find a removal path's start by walking round the part of the structure the
    marker stands in: fill and carve's ground is taken so that every removal stage starts
    and ends there (taken from the outside in, the mound's plan had starts on parts cut off
    from the marker's)."""
    from termesc.search.stages.switches import marker_only, stage_heights
    from termesc.structure import steps_within

    result = _filled(MOUND)
    assert result.status == "found", result.reason
    staged = result.staged
    assert staged is not None and staged.entry is not None
    first = marker_only(np.asarray(staged.structure.heights), staged.entry)
    removals = 0
    for stage, (start, _) in zip(staged.stages, stage_heights(first, staged.stages),
                                 strict=True):
        if stage.is_build:
            continue
        removals += 1
        standing = {(int(x), int(y)) for y, x in np.argwhere(start >= 1)}
        part = steps_within(standing, staged.entry)
        assert all(r[0] in part and r[-1] in part for r in stage.routes), stage.label
    assert removals > 20


def test_carving_gives_up_where_a_ground_block_could_only_go_from_a_part_cut_off() -> None:
    """A ring 1 high with a door: the door's temporary block (3,5) and one inside on the
    courtyard's ground (3,4), the marker outside. The inner block touches the open ground only
    once the door's is gone, and then it stands alone, cut off from the marker's part where
    robots look for a removal path's start (E655). Carving once took it all the same (a plan
    the verifier refuses, an internal error to the user); it gives up now."""
    perm = np.zeros((8, 7), dtype=np.int64)
    perm[1, 1:6] = perm[5, 1:6] = perm[1:6, 1] = perm[1:6, 5] = 1
    perm[5, 3] = 0
    temp = np.zeros_like(perm)
    for x, y in ((3, 5), (3, 4), (1, 6)):
        temp[y, x] = 1
    made = carve(perm, temp, (1, 6), time.perf_counter() + 20)
    assert isinstance(made, str)
    assert "(3,4) at layer 1" in made
