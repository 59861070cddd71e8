"""The plan by construction (termesc/search/stages/sure.py, docs/helped.md "A plan by
construction"): the fallback that cannot fail on the designs of its class.

Its plans are judged as every plan is: by the verifier, which never imports the compiler, and
by the plan simulator with robots that switch stages by what they sense, ending at the design
with every robot off.
"""

from __future__ import annotations

import json
import random
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from termesc.cli.compile import _help_line, _planner_words
from termesc.plans.staged import dumps_staged
from termesc.search import verify_staged_result
from termesc.search.options import CompileOptions
from termesc.search.stages import fill as fill_module
from termesc.search.stages.fill import compile_filled
from termesc.search.stages.sure import (
    SURE_HELP,
    compile_sure,
    grown,
    outside_class,
    sure_plan,
    two_ways,
)
from termesc.simulate import simulate
from termesc.structure import Structure

ROOT = Path(__file__).resolve().parent.parent


def _built(rows: Any, robots: int = 10) -> dict[str, Any]:
    """The plan by construction of ``rows``, verified and simulated with ``robots``; its
    statistics."""
    structure = Structure(heights=np.asarray(rows, dtype=np.int64))
    result = compile_sure(structure, CompileOptions())
    assert result.status == "found", result.reason
    assert result.staged is not None
    verify_staged_result(result.staged, CompileOptions())  # raises where it is refused
    assert result.staged.handover.rule == "sensed"
    run = simulate(json.loads(dumps_staged(result.staged)), robots=robots, seed=0)
    assert run.is_clean, run.summary()
    assert run.stages is not None and run.stages["ends_at_design"]
    return result.stats


@pytest.mark.parametrize("rows", [
    [[6]],                                       # a tower on bare ground
    [[5, 1, 1, 1, 7]],                           # two towers on a strip
    [[1, 1, 1, 1, 1], [1, 2, 2, 2, 1], [1, 2, 8, 2, 1], [1, 2, 2, 2, 1], [1, 1, 1, 1, 1]],
    [[3, 0, 0, 4]],                              # two parts, not joined
    [[1, 3, 5], [0, 0, 4]],                      # a cliff of 2 beside the ground
])
def test_designs_of_the_class_get_plans_that_build(rows: Any) -> None:
    stats = _built(rows)
    assert stats["help"] == SURE_HELP
    # every temporary block is counted: the fill less the design
    perm, full, _ = grown(np.asarray(rows, dtype=np.int64))
    assert stats["temporary_blocks"] == int((full - perm).sum())


def _random_class(seed: int, count: int, size: int, top: int) -> int:
    """Random height maps (boxes up to ``size`` across, heights 0 to ``top``) of the class:
    each that keeps (T) and (W) either breaks (C), and is told so, or gets a plan the
    verifier accepts and robots build; how many broke (C)."""
    rng = random.Random(seed)
    built = broke = 0
    while built < count:
        depth, width = rng.randint(1, size), rng.randint(1, size)
        rows = [[rng.randint(0, top) for _ in range(width)] for _ in range(depth)]
        if outside_class(np.asarray(rows, dtype=np.int64)):
            continue
        made = sure_plan(np.asarray(rows, dtype=np.int64))
        if isinstance(made, str):
            assert made.startswith("no two ways that share no cell"), (rows, made)
            broke += 1
            continue
        built += 1
        _built(rows, robots=rng.choice((3, 10)))
    return broke


def test_random_designs_of_the_class_get_plans_that_build() -> None:
    _random_class(3, 8, 4, 4)


@pytest.mark.slow
def test_many_random_designs_of_the_class_get_plans_that_build() -> None:
    _random_class(11, 60, 6, 6)


def test_the_class_names_a_trench_and_water_in_the_designs_coordinates() -> None:
    # a gap one cell wide between parts of 3 is a trench on the ground: the robot taking a
    # neighbour's last block may stand in it once it is cleared
    assert "(1,0) lies in a trench" in outside_class(np.array([[3, 0, 3]]))
    assert "(1,0) lies in a trench" in outside_class(np.array([[4, 1, 4]]))  # a site
    assert "(1,1) holds water" in outside_class(np.array([[2, 2, 2], [2, 0, 2], [2, 2, 2]]))
    assert outside_class(np.array([[2, 2, 2], [2, 0, 2], [2, 0, 2]])) == ""  # an open notch
    assert sure_plan(np.array([[3, 0, 3]])) == outside_class(np.array([[3, 0, 3]]))


def test_two_ways_share_no_cell_and_are_none_where_one_cell_cuts_them_off() -> None:
    cells = {(x, y) for x in range(4) for y in range(3)}
    doors = {(0, y) for y in range(3)} | {(3, y) for y in range(3)}
    ways = two_ways(cells, doors, (1, 1), (2, 1))
    assert ways is not None
    into, out = ways
    assert into[-1] == (1, 1) and out[-1] == (2, 1)
    assert into[0] in doors and out[0] in doors
    assert not set(into) & set(out)
    # a pendant: (1, 0) reaches the rest only through (1, 1)
    pendant = {(1, 0), (1, 1), (0, 1), (2, 1)}
    assert two_ways(pendant, {(0, 1), (2, 1)}, (1, 0), (1, 1)) is None


def test_a_notch_whose_last_block_has_one_way_is_named() -> None:
    """The third condition: a cell 2 high between two 4 high, with a 6 behind it, has at its
    last temporary block one neighbour within a block (the ground side), so no removal path
    can go in and out; the plan says which cell and layer."""
    found = sure_plan(np.array([[4, 2, 4], [6, 6, 3], [4, 5, 3], [5, 6, 6]]))
    assert found == "no two ways that share no cell to take the temporary block at (1,0) of layer 3"


def test_a_way_round_a_cut_is_found_by_the_flow_where_shortest_ways_block_each_other() -> None:
    """The shortest way from ``y`` takes the only corridor ``c``'s way needs; the flow of two
    reroutes it."""
    # a ring of cells round a hole, doors at two ends of a bar
    cells = {(x, 0) for x in range(5)} | {(0, 1), (4, 1)} | {(x, 2) for x in range(5)}
    doors = {(0, 0), (4, 2)}
    ways = two_ways(cells, doors, (2, 0), (3, 0))
    assert ways is not None
    into, out = ways
    assert not set(into) & set(out)
    assert {into[0], out[0]} == doors


def test_fill_and_carve_falls_back_to_the_plan_by_construction(monkeypatch: Any) -> None:
    """Where every fill shape gives up, a design of the class still gets a plan, and one
    outside the class gives up with the reason of both."""
    monkeypatch.setattr(fill_module, "SHAPES", ())
    rows = [[1, 1, 1, 1, 1], [1, 2, 2, 2, 1], [1, 2, 8, 2, 1], [1, 2, 2, 2, 1]]
    result = compile_filled(Structure(heights=np.array(rows, dtype=np.int64)),
                            CompileOptions(time_limit_s=20))
    assert result.status == "found", result.reason
    assert result.stats["help"] == SURE_HELP
    assert result.staged is not None
    verify_staged_result(result.staged, CompileOptions())
    # the compile line names it, and its pointer to the docs leads to the section
    assert _planner_words(result) == "construction"
    line = _help_line(result.stats, result.staged)
    assert "a plan by construction" in line
    anchor = line.split("docs/helped.md#")[1].split(")")[0]
    headings = [h[3:].strip().lower().replace(" ", "-")
                for h in (ROOT / "docs" / "helped.md").read_text(encoding="utf-8").splitlines()
                if h.startswith("## ")]
    assert anchor in headings
    refused = compile_filled(Structure(heights=np.array([[3, 0, 3]], dtype=np.int64)),
                             CompileOptions(time_limit_s=20))
    assert refused.status == "gave_up"
    assert f"{SURE_HELP}: the cell at (1,0) lies in a trench" in refused.reason


@pytest.mark.parametrize("rows", [[[6]], [[3, 0, 0, 4]], [[2, 2, 2], [2, 0, 2], [2, 0, 2]]])
def test_the_ground_goes_with_every_block_left_joined_to_the_marker(rows: Any) -> None:
    """Robots find a removal path's start by walking round the part of the structure the
    marker stands in: after each stage of layer 1, every ground block still to go stands in
    that part (taken from the outside in, the corner's marker was cut off after a dozen)."""
    made = sure_plan(np.asarray(rows, dtype=np.int64))
    assert not isinstance(made, str)
    heights = made.permanent + made.temporary
    ground = [s for s in made.removal if s.label.startswith("carving layer 1")]
    assert ground
    first = made.removal.index(ground[0])
    for stage in made.removal[:first]:
        for (x, y), h in stage.heights:
            heights[y, x] = h
    for stage in ground:
        for (x, y), h in stage.heights:
            heights[y, x] = h
        standing = {(int(x), int(y)) for y, x in np.argwhere(heights >= 1)}
        joined = {made.marker}
        todo = [made.marker]
        while todo:
            x, y = todo.pop()
            for z in ((x + 1, y), (x - 1, y), (x, y + 1), (x, y - 1)):
                if z in standing and z not in joined:
                    joined.add(z)
                    todo.append(z)
        left = {(int(x), int(y)) for y, x in np.argwhere((heights >= 1) & (made.permanent == 0))}
        assert left <= joined, stage.label
