"""Multi-stage construction and scaffolds for ordering: compile, verify, simulate, end to end."""

from __future__ import annotations

import itertools
import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from click.testing import CliRunner

from termesc.cli import main
from termesc.plans.staged import dumps_staged
from termesc.search import compile_structure
from termesc.search.scaffold.ordering import Obstacle, bridge, obstacles, proof_sites
from termesc.search.stages.examples import FAMILIES, generated, wall_cell
from termesc.simulate import simulate
from termesc.structure import Structure
from termesc.verify import verify
from tests.data.low_high import low_and_high


def _csv(tmp_path: Path, heights: np.ndarray, name: str = "s.csv") -> str:
    path = tmp_path / name
    path.write_text("\n".join(",".join(str(int(v)) for v in row) for row in heights) + "\n",
                    encoding="utf-8")
    return str(path)


def _cli(*args: str) -> Any:
    return CliRunner().invoke(main, list(args))


@pytest.mark.parametrize("family", sorted(FAMILIES))
def test_each_family_has_no_structpath_and_the_proof_names_its_corner(family: str) -> None:
    structure = Structure(heights=generated(family, (1, 1)))
    result = compile_structure(structure, time_limit_s=20, strict=True)
    assert result.status == "infeasible"
    assert "no-sandwich" in result.reason
    named = proof_sites(structure)
    assert named is not None and (2, 1 if family != "arch" else 2) in named[0]


@pytest.mark.parametrize("family", sorted(FAMILIES))
def test_stages_build_each_family_and_robots_end_at_the_design(family: str) -> None:
    structure = Structure(heights=generated(family, (1, 1)))
    result = compile_structure(structure, time_limit_s=30, stages="auto")
    assert result.status == "found" and result.staged is not None
    assert result.verification is not None and result.verification["is_safe"]
    document = json.loads(dumps_staged(result.staged))
    assert document["format_version"] == "1.3" and document["kind"] == "stages"
    assert document["handover"]["rule"] == "sensed"
    assert verify(None, document).is_safe
    report = simulate(document, robots=4, cache_distance_steps=5, seed=1)
    assert report.is_clean
    assert report.stages is not None and report.stages["ends_at_design"]
    assert report.stages["premature_switches"] == 0


def test_a_broken_stage_is_refused_by_the_verifier() -> None:
    structure = Structure(heights=generated("spire", (1, 1)))
    result = compile_structure(structure, time_limit_s=30, stages="auto")
    document = json.loads(dumps_staged(result.staged))
    document["stages"][0], document["stages"][1] = document["stages"][1], document["stages"][0]
    report = verify(None, document)
    assert not report.is_safe and report.violations


def test_bridge_is_the_cheapest_ramp_across_a_cliff() -> None:
    # a 3-high plateau beside a 1-high strip: joining (1,0) to (2,0) at level 1 needs a ramp
    target = np.array([[1, 1, 3, 3], [1, 1, 3, 3], [1, 1, 1, 1]], dtype=np.int64)
    extra = bridge(target, Obstacle((1, 0), (2, 0), 1))
    assert extra is not None
    assert int(extra.sum()) == 1  # one block makes a 2 between the 1s and the 3s
    raised = target + extra
    y, x = map(int, np.argwhere(extra)[0])
    assert raised[y, x] == 2


def test_obstacles_are_the_cut_off_ridge_sites_at_the_corner() -> None:
    heights = wall_cell(4, 4, 4)
    found = obstacles(heights, [(2, 3)])
    assert {o.cut_off for o in found} == {(1, 3), (2, 4)}
    assert all(o.level == 2 for o in found)


def test_scaffold_auto_reports_every_candidate_and_why_it_failed() -> None:
    structure = Structure(heights=generated("wall", (1, 1)))
    result = compile_structure(structure, time_limit_s=30, scaffold="auto")
    assert result.status == "found"
    scaffold = result.stats["account"]["scaffold"]
    assert scaffold["candidates"], "the proven obstacle gives at least one candidate"
    for candidate in scaffold["candidates"]:
        assert candidate["blocks"] > 0 and candidate["outcome"] in ("infeasible", "gave_up")
        assert candidate["reason"]
    if result.staged is None:  # a scaffold worked: a single build path and its removal
        assert result.structpath is not None and result.structpath.removal is not None


def test_cli_compile_verify_simulate_a_staged_structpath(tmp_path: Path) -> None:
    source = _csv(tmp_path, generated("arch", (1, 1)))
    out = str(tmp_path / "arch.structpath.json")
    compiled = _cli("compile", source, "--scaffold", "auto", "-o", out, "--json")
    assert compiled.exit_code == 0, compiled.output
    summary = json.loads(compiled.stdout)
    assert summary["kind"] == "stages" and summary["stats"]["account"]["one_stage"]
    checked = _cli("verify", source, out)
    assert checked.exit_code == 0, checked.output
    assert "stages" in checked.output
    run = _cli("simulate", out, "--robots", "3", "--json")
    assert run.exit_code == 0, run.output
    report = json.loads(run.stdout)
    assert report["is_finished"] and report["stages"]["ends_at_design"]


def test_cli_simulate_animates_the_stages(tmp_path: Path) -> None:
    """The film across the stages (tests/test_render_views.py looks at its frames)."""
    result = compile_structure(Structure(heights=generated("spire", (1, 1))), stages="auto")
    path = tmp_path / "s.json"
    path.write_text(dumps_staged(result.staged), encoding="utf-8")
    run = _cli("simulate", str(path), "--animate", str(tmp_path / "a.gif"))
    assert run.exit_code == 0 and "Traceback" not in run.output
    assert (tmp_path / "a.gif").read_bytes().startswith(b"GIF89a")


def test_cli_render_and_info_on_a_staged_structpath_do_not_crash(tmp_path: Path) -> None:
    result = compile_structure(Structure(heights=generated("spire", (1, 1))), stages="auto")
    path = tmp_path / "s.json"
    path.write_text(dumps_staged(result.staged), encoding="utf-8")
    for args in (["render", str(path), "-o", str(tmp_path / "s.svg")], ["info", str(path)]):
        run = _cli(*args)
        assert run.exception is None or isinstance(run.exception, SystemExit), run.output
        assert "Traceback" not in run.output
        if run.exit_code != 0:
            assert "error[" in run.output


def test_strict_keeps_the_one_stage_answer() -> None:
    structure = Structure(heights=generated("wall", (1, 1)))
    assert compile_structure(structure, time_limit_s=20, strict=True).staged is None
    # without --strict the same design is built in stages
    assert compile_structure(structure, time_limit_s=20).staged is not None


@pytest.mark.slow
def test_samurai_staged_end_to_end(peer_dir: Path, tmp_path: Path) -> None:
    out = str(tmp_path / "samurai.structpath.json")
    compiled = _cli("compile", str(peer_dir / "samurai_small_structure.csv"), "--scaffold",
                    "auto", "-o", out)
    assert compiled.exit_code == 0, compiled.output
    assert _cli("verify", str(peer_dir / "samurai_small_structure.csv"), out).exit_code == 0
    run = _cli("simulate", out, "--robots", "20", "--json")
    assert run.exit_code == 0, run.output
    assert json.loads(run.stdout)["stages"]["ends_at_design"]


def test_a_scaffold_inside_the_structure_is_reached_over_permanent_sites() -> None:
    from termesc.search.scaffold.removal import search_routes
    from termesc.verify.removal import removal_violations

    heights = np.ones((5, 5), dtype=np.int64)
    temporary = np.zeros_like(heights)
    temporary[2, 2] = 1  # no neighbour of (2,2) is beside the ground
    structure = Structure(heights=heights, temporary=temporary)
    found = search_routes(structure)
    assert found.routes is not None
    routes = [r.sites for r in found.routes]
    assert any((2, 2) in r for r in routes)
    assert removal_violations(heights.tolist(), temporary.tolist(), routes,
                              structure.outer_perimeter) == []


def test_where_neither_helps_the_json_report_gives_the_account(tmp_path: Path) -> None:
    heights = np.full((2, 10), 3, dtype=np.int64)  # a wall with towers: out of reach
    heights[:, :2] = 5
    heights[:, 8:] = 5
    out = tmp_path / "never.json"
    run = _cli("compile", _csv(tmp_path, heights), "--scaffold", "auto", "--strict", "--json",
               "-o", str(out))
    assert run.exit_code == 1, run.output
    summary = json.loads(run.stdout)
    assert summary["status"] == "infeasible" and summary["code"] == "E550"
    account = summary["stats"]["account"]
    assert account["one_stage"]
    for candidate in account["scaffold"]["candidates"]:
        assert candidate["outcome"] == "infeasible" and candidate["reason"]
    assert not out.exists()


TRENCH = Path(__file__).parent / "data" / "stages"


def test_a_trench_floor_finished_before_its_sides_rise_is_not_walked_in_a_trench() -> None:
    """The seed forbids carrying blocks down narrow corridors. This plan raises the floor of the
    design's trench at (4,0) in stage 1 and never walks it again once its sides stand more than
    2 higher, so no robot is ever in a trench of the heights it meets: the verifier accepts it."""
    out = _cli("verify", str(TRENCH / "trench.csv"), str(TRENCH / "trench.staged.json"))
    assert out.exit_code == 0, out.output


def test_walked_trenches_is_its_definition() -> None:
    """The verifier's trench test on random heights, sites and steps, against its docstring:
    each given site (in the order given; north-south before west-east) whose two neighbours
    on an axis, both on the grid, stand more than 2 above its low height at their high ones,
    neither joined to it by a step."""
    import random

    from termesc.verify.stage_rules import walked_trenches

    rng = random.Random(5)
    found = 0
    for _ in range(2000):
        low, high = low_and_high(rng)
        depth, width = low.shape
        cells = [(x, y) for y in range(depth) for x in range(width)]
        sites = rng.sample(cells, rng.randint(0, len(cells)))
        steps = {frozenset((c, (c[0] + dx, c[1] + dy))) for c in sites
                 for dx, dy in ((1, 0), (0, 1), (-1, 0), (0, -1)) if rng.random() < 0.15}
        expected = []
        for c in sites:
            x, y = c
            for na, nb in (((x, y - 1), (x, y + 1)), ((x - 1, y), (x + 1, y))):
                if all(0 <= n[0] < width and 0 <= n[1] < depth
                       and high[n[1], n[0]] - low[y, x] > 2
                       and frozenset((c, n)) not in steps for n in (na, nb)):
                    expected.append((c, na, nb))
        assert walked_trenches(sites, low=low, high=high, steps=steps) == expected
        found += bool(expected)
    assert found > 100


def test_a_stage_that_walks_a_site_in_a_trench_of_its_heights_is_refused() -> None:
    """A route over (1,1) while its neighbours above and below stand 3 higher: E608, with the
    site and its two neighbours."""
    from termesc.verify.stage_rules import build_stage_violations, walked_trenches
    from termesc.verify.stages import StageSpec

    start = np.array([[4, 4, 4], [1, 1, 1], [4, 4, 4]], dtype=np.int64)
    end = start.copy()
    end[1, 1] = 2
    route = ((0, 1), (1, 1), (2, 1))
    stage = StageSpec(1, "path", start, end, (0, 1), ((2, 1),),
                      tuple(itertools.pairwise(route)), route)
    assert walked_trenches(list(route), low=start, high=end)[0] == ((0, 1), (0, 0), (0, 2))
    found = [v for v in build_stage_violations(stage) if v.code == "E608"]
    assert found and found[0].sites[:3] == [(0, 1), (0, 0), (0, 2)]
    walls_low = start.copy()
    walls_low[0, :] = walls_low[2, :] = 3
    assert walked_trenches(list(route), low=walls_low, high=walls_low) == []


def test_a_stage_whose_edges_jump_or_leave_the_sites_is_refused_edge_by_edge() -> None:
    """E601 for an edge between cells that are not neighbours or not sites, E607 for a step
    of more than one at the start or the end of the stage, each naming its edge; the other
    edges pass."""
    from termesc.verify.stage_rules import build_stage_violations
    from termesc.verify.stages import StageSpec

    start = np.array([[1, 1, 3, 1], [1, 1, 1, 0]], dtype=np.int64)
    end = start.copy()
    end[0, 1] = 2
    edges = (((0, 0), (1, 0)),  # fine: 1 to 1, then 1 to 2
             ((1, 0), (2, 0)),  # 1 to 3 at the start, 2 to 3 at the end: E607 once
             ((0, 1), (2, 1)),  # not neighbours: E601
             ((2, 1), (3, 1)))  # onto no site: E601
    stage = StageSpec(1, "graph", start, end, (0, 0), ((3, 1),), edges)
    found = [(v.code, v.message) for v in build_stage_violations(stage)
             if v.code in ("E601", "E607")]
    assert found == [
        ("E607", "edge (1,0) -> (2,0) has a step of 2 at the heights it starts from (1 to 3)"),
        ("E601", "edge (0,1) -> (2,1) joins sites that are not 4-adjacent"),
        ("E601", "edge (2,1) -> (3,1) joins a cell that is no site at the end of the stage")]
