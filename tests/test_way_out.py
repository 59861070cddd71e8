"""Where a remover steps off a removal path's end holding its block (E623), and the cell a
remover only ever stands on empty-handed (a removal path's first cell, kept out of E608)."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from termesc.search.scaffold.removal import first_problem
from termesc.structure import Structure
from termesc.verify.removal import removal_violations, way_out
from termesc.verify.stage_rules import outer_perimeter, removal_stage_violations
from termesc.verify.stages import StageSpec

# a slot one cell wide between walls of 3, open to the north; (1,1) holds one temporary block
SLOT = [[0, 0, 0],
        [3, 1, 3],
        [3, 0, 3],
        [3, 3, 3]]


def _removal(start: list[list[int]], end: list[list[int]],
             routes: tuple[tuple[tuple[int, int], ...], ...]) -> list[str]:
    stage = StageSpec(1, "removal", np.asarray(start, dtype=np.int64),
                      np.asarray(end, dtype=np.int64), routes=routes)
    return [v.code for v in removal_stage_violations(stage)]


def test_a_one_cell_path_in_a_slot_that_steps_off_onto_open_ground_is_safe() -> None:
    # the remover climbs onto (1,1) empty-handed from (1,0), steps back down and takes the
    # block from the ground at (1,0): it never stands in the slot holding a block
    end = [row[:] for row in SLOT]
    end[1][1] = 0
    assert _removal(SLOT, end, (((1, 1),),)) == []


def test_stepping_off_into_a_corridor_is_e623() -> None:
    # the same slot, the open side walled too: the ground at (1,0) lies between two cells of 3
    walled = [[3, 0, 3], *SLOT[1:]]
    end = [row[:] for row in walled]
    end[1][1] = 0
    codes = _removal(walled, end, (((1, 1),),))
    assert codes == ["E623"]
    assert not way_out(walled, (1, 1))
    assert way_out(SLOT, (1, 1))


def test_the_way_out_may_not_pass_a_corridor_further_on() -> None:
    # open ground beside the end, but the only way from it to the grid's edge is a corridor
    heights = [[3, 0, 3, 3],
               [3, 0, 0, 3],
               [3, 3, 1, 3],
               [3, 3, 3, 3]]
    assert not way_out(heights, (2, 2))
    widened = [[0, 0, 3, 3], *heights[1:]]
    assert way_out(widened, (2, 2))


def test_an_end_on_the_grids_edge_steps_off_the_grid() -> None:
    assert way_out([[3, 1, 3]], (1, 0))


def test_the_first_cell_of_a_longer_path_is_walked_empty_handed() -> None:
    # a path (1,1) -> (1,0) -> (2,0): robots climb onto (1,1) empty-handed; once its block is
    # gone it is ground in a trench, but no robot holding a block stands there
    start = [[0, 1, 1, 0],
             [3, 1, 3, 0],
             [3, 0, 3, 0]]
    end = [[0, 0, 0, 0],
           [3, 0, 3, 0],
           [3, 0, 3, 0]]
    assert _removal(start, end, (((1, 1), (1, 0), (2, 0)),)) == []
    # the other way round, robots carry the blocks of (2,0) and (1,0) over (1,1) at 0 (E608)
    # and step off into the corridor at (1,2) (E623)
    assert sorted(_removal(start, end, (((2, 0), (1, 0), (1, 1)),))) == ["E608", "E623"]


def test_a_single_structpath_removal_is_checked_the_same() -> None:
    walled = [[3, 0, 3], *SLOT[1:]]
    temporary = [[0] * 3 for _ in walled]
    temporary[1][1] = 1
    permanent = [[h - t for h, t in zip(hr, tr, strict=True)]
                 for hr, tr in zip(walled, temporary, strict=True)]
    codes = [v.code for v in removal_violations(
        permanent, temporary, [[(1, 1)]], outer_perimeter(np.asarray(walled)))]
    assert codes == ["E623"]


@pytest.mark.parametrize(("heights", "safe"), [(SLOT, True), ([[3, 0, 3], *SLOT[1:]], False)])
def test_the_compiler_checks_the_same_rule_with_its_own_code(heights: list[list[int]],
                                                              safe: bool) -> None:
    full = np.asarray(heights, dtype=np.int64)
    temporary = np.zeros_like(full)
    temporary[1, 1] = 1
    structure = Structure(heights=full - temporary, temporary=temporary)
    why = first_problem(structure, [(1, 1)])
    assert (why is None) == safe
    if not safe:
        assert why is not None and "(E623)" in why


# a notch one cell wide between walls of 3; its foot (1,1) stands 1 high
NOTCH = [[3, 0, 3, 1],
         [3, 1, 1, 1],
         [3, 3, 3, 3]]


def test_an_entry_robots_reach_only_through_a_corridor_is_no_candidate() -> None:
    notch = Structure(heights=np.asarray(NOTCH, dtype=np.int64))
    assert (1, 1) not in notch.entry_candidates
    assert (3, 0) in notch.entry_candidates
    opened = Structure(heights=np.asarray([[0, 0, 3, 1], *NOTCH[1:]], dtype=np.int64))
    assert (1, 1) in opened.entry_candidates


def test_a_plain_structpath_entered_in_a_corridor_is_e624() -> None:
    from termesc.verify import verify

    walled: dict[str, Any] = {"format": "termesc.structpath", "format_version": "1.0",
              "structure": {"name": "notch", "width": 3, "depth": 3,
                            "heights": [[3, 0, 3], [3, 1, 3], [3, 2, 3]]},
              "kind": "path", "entry": [1, 1], "exits": [[1, 1]], "edges": [],
              "path": [[1, 1]]}
    codes = [v.code for v in verify(None, walled).violations]
    assert "E624" in codes
    opened = {**walled, "structure": {**walled["structure"],
                                      "heights": [[3, 0, 2], [3, 1, 3], [3, 2, 3]]}}
    assert "E624" not in [v.code for v in verify(None, opened).violations]


def test_a_stage_entered_in_a_corridor_it_walls_in_is_e624() -> None:
    from termesc.verify.stage_rules import build_stage_violations

    # the stage raises (0,0) and (2,0) to 3 round the entry's ground (1,0)
    start = np.asarray([[2, 0, 2], [3, 1, 3], [3, 3, 3]], dtype=np.int64)
    end = np.asarray([[3, 0, 3], [3, 1, 3], [3, 3, 3]], dtype=np.int64)
    stage = StageSpec(1, "path", start, end, (1, 1), ((1, 1),), (), ((1, 1),))
    assert "E624" in [v.code for v in build_stage_violations(stage)]
    end[0, 2] = 2  # one side stays lower: no corridor
    stage = StageSpec(1, "path", start, end, (1, 1), ((1, 1),), (), ((1, 1),))
    assert "E624" not in [v.code for v in build_stage_violations(stage)]


def test_an_entry_given_in_a_corridor_is_refused_with_the_reason(tmp_path: Any) -> None:
    from click.testing import CliRunner

    from termesc.cli import main

    design = tmp_path / "notch.hmap"
    design.write_text("\n".join(" ".join(str(v) if v else "." for v in row) for row in NOTCH)
                      + "\n", encoding="utf-8")
    result = CliRunner().invoke(main, ["compile", str(design), "--entry", "1,1",
                                       "-o", str(tmp_path / "out.json")])
    assert result.exit_code == 2
    assert "--entry 1,1 stands where robots reach it only through a trench" in result.output
    assert "the entry can be: (3,0) (3,1)" in result.output


def test_a_later_stage_that_walls_in_the_station_is_e624() -> None:
    """Under the sensed hand-over builders of every stage come back to the station at the
    marker's foot holding a block; a stage entering elsewhere that raises the cells round the
    marker's ground to 3 walls that ground into a corridor."""
    from termesc.verify import verify
    from tests.data.verify.random_stage_pairs import build_stage, staged_document

    rows = [[2, 3, 0, 3, 2],
            [2, 3, 1, 3, 2],
            [1, 3, 3, 3, 1]]
    final = {(x, y): rows[y][x] for y in range(3) for x in range(5) if rows[y][x]}
    marker = (2, 1)
    ground = {s: int(s == marker) for s in final}
    right = [marker, (2, 2), (3, 2), (3, 1), (3, 0), (4, 0), (4, 1), (4, 2)]
    left = [marker, (2, 2), (1, 2), (1, 1), (1, 0), (0, 0), (0, 1), (0, 2)]
    one = {**ground, **dict.fromkeys(right, 1)}
    both = {**one, **dict.fromkeys(left, 1)}
    last = [(0, 2), (0, 1), (0, 0), (1, 0), (1, 1), (1, 2), (2, 2), (3, 2), (3, 1), (3, 0),
            (4, 0), (4, 1), (4, 2)]

    def codes(top: dict[tuple[int, int], int]) -> list[str]:
        stages = [build_stage(ground, one, right), build_stage(one, both, left),
                  build_stage(both, top, last)]
        return [v.code for v in verify(None, staged_document(5, 3, stages,
                                                             ["sweep", "sweep"])).violations]

    assert codes(final) == ["E624"]
    assert codes({**final, (3, 0): 2, (3, 1): 2}) == []  # one side stays at 2: no corridor


def test_a_build_stage_whose_exit_steps_off_into_a_corridor_is_e624() -> None:
    from termesc.verify.stage_rules import build_stage_violations

    start = np.asarray([[3, 0, 3], [3, 0, 3], [3, 3, 3]], dtype=np.int64)
    end = np.asarray([[3, 0, 3], [3, 1, 3], [3, 3, 3]], dtype=np.int64)
    stage = StageSpec(1, "path", start, end, (1, 1), ((1, 1),), (), ((1, 1),))
    found = build_stage_violations(stage)
    assert any(v.code == "E624" and v.message.startswith("exit (1,1)") for v in found)


@pytest.mark.parametrize("rows", [[[3, 0, 3, 3, 2], [1, 1, 2, 0, 0], [0, 1, 0, 0, 0]],
                                  [[3, 0, 3, 3], [3, 1, 2, 3], [3, 3, 3, 3]]])
def test_the_stage_planners_enter_and_leave_only_beside_open_ground(rows: list[list[int]]
                                                                     ) -> None:
    """The first design once raised an internal error: a level's stage entered at a site whose
    ground the stage itself walled in. The planners now step on and off only at sites with
    open ground at the full target, which they keep at every lower height. The second once got
    a plan whose exit stepped off into a corridor."""
    from termesc.search import compile_structure

    result = compile_structure(Structure(heights=np.asarray(rows, dtype=np.int64)),
                               time_limit_s=30)
    assert result.status == "found", result.reason


def test_the_compilers_open_ground_needs_the_whole_way_out() -> None:
    # the site (2,2) has open ground beside it, but that ground reaches the grid's edge only
    # through the corridor at (1,0)
    heights = [[3, 0, 3, 3],
               [3, 0, 0, 3],
               [3, 3, 1, 3],
               [3, 3, 3, 3]]
    assert (2, 2) not in Structure(heights=np.asarray(heights, dtype=np.int64)).entry_candidates
    widened = [[0, 0, 3, 3], *heights[1:]]
    assert (2, 2) in Structure(heights=np.asarray(widened, dtype=np.int64)).entry_candidates


def test_strict_says_why_no_height_1_site_can_be_the_entry(tmp_path: Any) -> None:
    """Parts 4 high with a gap between them whose only height-1 sites stand in the gap: the
    proof and the hint name the corridor, not a missing height-1 site."""
    from click.testing import CliRunner

    from termesc.cli import main

    rows = [[4, 4, 4, 4, 0, 4, 4, 4, 4]] + [[4, 4, 4, 4, 1, 4, 4, 4, 4]] * 3 \
        + [[4, 4, 4, 4, 0, 4, 4, 4, 4]]
    design = tmp_path / "gaps.hmap"
    design.write_text("\n".join(" ".join(str(v) if v else "." for v in row) for row in rows)
                      + "\n", encoding="utf-8")
    result = CliRunner().invoke(main, ["compile", str(design), "--strict",
                                       "-o", str(tmp_path / "out.json")])
    assert result.exit_code == 1
    assert "no height-1 site on the outer perimeter that robots reach over ground in no " \
           "trench" in result.output
    assert "hint: open the ground beside a height-1 site on the outer perimeter" in result.output
