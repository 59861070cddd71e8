"""Temporary staircases in the compiler: marked ones made removable, new ones placed."""

from __future__ import annotations

import json
import random
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from termesc.plans.structpath import dumps
from termesc.search import compile_structure
from termesc.search.scaffold.placement import lower_bound, reach
from termesc.search.scaffold.removal import first_problem
from termesc.structure import Structure
from termesc.verify import verify
from termesc.verify.removal import removal_violations

ROOT = Path(__file__).resolve().parent.parent


def tower_on_base(size: int = 6, height: int = 6) -> Structure:
    rows = np.ones((size, size), dtype=np.int64)
    middle = size // 2 - 1
    rows[middle:middle + 2, middle:middle + 2] = height
    return Structure(heights=rows, name="base_tower")


def test_marked_fig1g_compiles_to_a_build_path_and_a_removal_path() -> None:
    from termesc.formats import load

    structure = load(str(ROOT / "samples" / "fig1g.hmap"))
    result = compile_structure(structure)
    assert result.status == "found" and result.structpath is not None
    sp = result.structpath
    assert sp.kind == "path" and sp.removal is not None
    (route,) = sp.removal.paths
    assert route.path == ((0, 0), (1, 0), (2, 0), (3, 0), (3, 1), (2, 1), (1, 1), (0, 1))
    assert route.leaves_from == (3, 0)
    assert result.verification is not None and result.verification["is_safe"]
    # the compiler's own check takes 1 and 2 explicit robots (verify --exhaustive: 3)
    assert result.verification["removal"]["robots"] == 2


def test_a_marked_staircase_that_cannot_come_down_is_refused_with_its_place() -> None:
    structure = Structure(heights=[[1, 0, 0, 4, 4], [1, 0, 0, 4, 4]],
                          temporary=[[0, 2, 3, 0, 0], [0, 2, 3, 0, 0]])
    result = compile_structure(structure)
    assert result.status == "infeasible" and result.code == "E506"
    assert "cannot be removed" in result.reason and "R3" in result.reason
    assert "(1," in result.reason


def test_the_unremovable_step_names_the_rule_and_the_neighbour() -> None:
    # 1 1+1 3 1+1 1: a step of one temporary block beside a tower of 3 (R2 at (2,0))
    structure = Structure(heights=[[1, 1, 3, 1, 1]], temporary=[[0, 1, 0, 1, 0]])
    result = compile_structure(structure)
    assert result.code == "E506"
    assert "(1,0)" in result.reason and "(2,0) is 2 away at permanent height (R2)" \
        in result.reason


@pytest.mark.parametrize(("rows", "blocks"), [
    ([[1, 1, 1, 1, 5, 5], [1, 1, 1, 1, 5, 5]], 12),  # Fig. 1G without its staircase
    ([[6, 6], [6, 6]], 30),                          # a tower on bare ground
    ([[4] * 4] * 4, 12),                             # a plateau with no ramp
])
def test_auto_places_a_staircase_of_the_lower_bound(rows: list[list[int]], blocks: int) -> None:
    structure = Structure.from_rows(rows)
    assert lower_bound(structure)[0] == blocks
    result = compile_structure(structure, staircase="auto")
    assert result.status == "found" and result.structpath is not None
    assert result.stats["temporary_blocks"] == blocks and result.stats["gap"] == 0
    sp = result.structpath
    grown = sp.structure
    # the staircase stands beside the structure: the grid grew, the permanent blocks are kept
    assert grown.block_count == Structure.from_rows(rows).block_count
    assert grown.temporary_count == blocks
    report = verify(grown, json.loads(dumps(sp)))
    assert report.is_safe


def test_auto_on_a_base_of_height_1() -> None:
    result = compile_structure(tower_on_base(), staircase="auto")
    assert result.status == "found"
    assert result.stats["temporary_blocks"] == 20 == result.stats["lower_bound"]


def test_auto_adds_nothing_where_nothing_is_needed() -> None:
    result = compile_structure(Structure.from_rows([[1, 2, 1]]), staircase="auto")
    assert result.status == "found" and result.stats["temporary_blocks"] == 0
    assert result.structpath is not None and result.structpath.removal is None


@pytest.mark.parametrize(("rows", "words"), [
    ([[1, 5, 1, 5, 1], [1, 5, 1, 5, 1]], "trench"),
    ([[2, 1, 2]], "not reach"),
])
def test_auto_says_when_a_staircase_cannot_help(rows: list[list[int]], words: str) -> None:
    result = compile_structure(Structure.from_rows(rows), staircase="auto")
    assert result.status == "infeasible" and result.code == "E508"
    assert "cannot help" in result.reason and words in result.reason


def test_reach_and_bound() -> None:
    found = reach(tower_on_base())
    assert found.base == 1 and [len(p.sites) for p in found.parts] == [4]
    assert lower_bound(tower_on_base())[0] == 20


def test_cli_refuses_an_unremovable_staircase_with_its_code(tmp_path: Path) -> None:
    src = tmp_path / "steps.hmap"
    src.write_text("1 1+1 3 1+1 1\n", encoding="utf-8")
    run = subprocess.run([sys.executable, "-m", "termesc", "compile", str(src)],
                         capture_output=True, text=True, check=False)
    assert run.returncode == 1
    assert "error[E506]" in run.stderr and "(R2)" in run.stderr


def test_cli_compile_staircase_auto(tmp_path: Path) -> None:
    src = tmp_path / "tower.hmap"
    src.write_text("6 6\n6 6\n", encoding="utf-8")
    out = tmp_path / "tower.structpath.json"
    run = subprocess.run([sys.executable, "-m", "termesc", "compile", str(src), "--staircase",
                          "auto", "-o", str(out), "--json"], capture_output=True, text=True,
                         check=False)
    assert run.returncode == 0, run.stderr
    summary = json.loads(run.stdout)
    assert summary["stats"]["temporary_blocks"] == 30
    doc = json.loads(out.read_text(encoding="utf-8"))
    # a single build path: removal is handed over by the sensed rule (format 1.3)
    assert doc["format_version"] == "1.3" and doc["removal"]["handover"] == "sensed"
    assert doc["structure"]["depth"] == 7  # the grid grew to hold the staircase
    assert "hand-over to removal sensed by the robots" in run.stderr
    barrier = subprocess.run([sys.executable, "-m", "termesc", "compile", str(src),
                              "--staircase", "auto", "--handover", "barrier", "-o", str(out)],
                             capture_output=True, text=True, check=False)
    assert barrier.returncode == 0, barrier.stderr
    doc = json.loads(out.read_text(encoding="utf-8"))
    # the grid grew, so the document records where the design lies (format 1.3 either way)
    assert doc["format_version"] == "1.3" and doc["removal"]["handover"] == "barrier"
    assert doc["structure"]["offset"] == [0, 5]
    assert "robots must count one another" in barrier.stderr


def test_first_problem_agrees_with_the_verifiers_removal_rules() -> None:
    """The compiler's own check of one removal path (R0-R3) and the verifier's, on random
    heights, temporary blocks on the path's sites only, and paths that may leave the grid,
    jump or come back."""
    rng = random.Random(11)
    outcomes = {True: 0, False: 0}
    for _ in range(4000):
        depth, width = rng.randint(1, 5), rng.randint(1, 5)
        perm = np.array([[rng.choice((0, 1, 1, 1, 2)) for _ in range(width)]
                         for _ in range(depth)], dtype=np.int64)
        route = [(rng.randint(-1, width - 1), rng.randint(-1, depth - 1))]
        for _ in range(rng.randint(0, 4)):
            x, y = route[-1]
            dx, dy = rng.choice(((1, 0), (-1, 0), (0, 1), (0, -1), (1, 0), (0, 1), (1, 1)))
            route.append((x + dx, y + dy))
        temp = np.zeros_like(perm)
        for x, y in route:
            if 0 <= x < width and 0 <= y < depth and rng.random() < 0.6:
                temp[y, x] = rng.randint(1, 2)
        structure = Structure(heights=perm, temporary=temp)
        clean = first_problem(structure, route) is None
        assert clean == (not removal_violations(perm.tolist(), temp.tolist(), [route],
                                                structure.outer_perimeter)), (perm, temp, route)
        outcomes[clean] += 1
    assert min(outcomes.values()) > 100
