"""--optimize build-time: split chances, the estimate, and the search for a fast structpath."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from termesc.cli import main
from termesc.plans.structpath import dumps
from termesc.search import compile_structure
from termesc.search.grid_rules import SiteGrid, orient_by_potential
from termesc.search.optimize.chances import (
    Dag,
    balanced_chances,
    fitted_chances,
    good_chances,
    objective,
)
from termesc.search.optimize.estimate import estimated_steps
from termesc.simulate import build_world, simulate
from termesc.simulate.bounds import structpath_bound
from termesc.simulate.examples import line_document
from termesc.structure import Structure
from termesc.verify import verify


def corner_wavefront(width: int, depth: int) -> Dag:
    """Every edge of a flat field pointing away from the corner (0, 0)."""
    grid = SiteGrid.from_structure(Structure(np.ones((depth, width), dtype=np.int64)))
    out = orient_by_potential(grid, grid.xs + grid.ys)
    src = np.concatenate([np.flatnonzero(out[d]) for d in range(4)])
    dst = np.concatenate([grid.nbr[d, np.flatnonzero(out[d])] for d in range(4)])
    return Dag.from_edges(grid.size, np.stack([src, dst], axis=1), 0)


def test_visits_add_up_along_every_cut() -> None:
    """Every route from the corner crosses each anti-diagonal once, whatever the chances."""
    dag = corner_wavefront(5, 4)
    rng = np.random.default_rng(1)
    chances = dag.normalised(rng.normal(size=len(dag.src)))
    pi = dag.visits(chances)
    for layer in range(int(dag.layer.max()) + 1):
        assert pi[dag.layer == layer].sum() == pytest.approx(1.0)


@pytest.mark.parametrize("finder", [balanced_chances, fitted_chances, good_chances])
def test_chances_spread_routes_evenly_over_a_wavefront(finder: object) -> None:
    """On a corner wavefront the objective's optimum visits every site of an anti-diagonal
    equally; uniform choices leave the far ends of the long diagonals almost unvisited."""
    dag = corner_wavefront(8, 8)
    weights = np.ones(dag.n)
    weights[0] = 0
    chances = finder(dag, weights)  # type: ignore[operator]
    pi = dag.visits(chances)
    uniform = dag.visits(dag.uniform())
    for layer in range(1, int(dag.layer.max())):
        share = pi[dag.layer == layer]
        assert share.max() / share.min() < 1.6
    assert uniform.min() < 0.01 < pi.min()
    assert objective(dag, chances, weights) < objective(dag, dag.uniform(), weights) / 2
    total = np.zeros(dag.n)
    np.add.at(total, dag.src, chances)
    assert np.allclose(total[dag.out_degree > 0], 1.0)
    assert chances.min() > 0


def test_fitted_chances_reach_the_far_ends_of_a_large_field() -> None:
    """Spreading a layer evenly on a 100x100 wavefront takes pulls hundreds of orders of
    magnitude apart: fitted chances must still visit every site (once they gave the ends of
    the long diagonals a chance of 1e-19, so robots would never build there)."""
    dag = corner_wavefront(100, 100)
    weights = np.ones(dag.n)
    weights[0] = 0
    pi = dag.visits(fitted_chances(dag, weights))
    assert pi.min() > 0.005
    # the growing half of the field is spread exactly; the shrinking half within a factor 4
    for layer in range(1, int(dag.layer.max())):
        share = pi[dag.layer == layer]
        assert share.max() / share.min() < (1.01 if layer < 100 else 4)


def test_balanced_chances_never_make_the_objective_worse() -> None:
    dag = corner_wavefront(6, 5)
    weights = np.arange(dag.n, dtype=float) % 3
    start = fitted_chances(dag, weights)
    polished = balanced_chances(dag, weights, start=start)
    assert objective(dag, polished, weights) <= objective(dag, start, weights) + 1e-9


@pytest.mark.parametrize("n", [4, 8, 16])
def test_the_estimate_is_close_on_a_single_path(n: int) -> None:
    doc = line_document(n)
    world = build_world(doc)
    dag = Dag.from_edges(world.sites, [(i, i + 1) for i in range(n - 1)], 0)
    weights = np.ones(n)
    weights[0] = 0
    ring = np.zeros(n)
    ring[n - 1] = (world.entry_ground_pos - world.exit_ground_pos[n - 1]) % len(world.tour)
    bound = structpath_bound(world, robots=1, cache_distance_steps=10)
    estimate = estimated_steps(dag, dag.uniform(), weights, ring, robots=1,
                               cache_distance_steps=10, entry_bound_steps=bound.entry_steps)
    simulated = simulate(doc, robots=1, cache_distance_steps=10).completion_time_steps
    assert simulated is not None
    # the estimate charges every block a whole trip, the last one's way out included
    assert abs(estimate - simulated) / simulated < 0.15


def test_optimized_build_is_verified_faster_and_reported() -> None:
    field = Structure(np.ones((12, 12), dtype=np.int64), name="field")
    result = compile_structure(field, optimize="build-time", robots=3, time_limit_s=60)
    assert result.status == "found" and result.structpath is not None
    assert result.verification is not None and result.verification["is_safe"]
    found = result.stats["optimize"]
    assert found["simulated_steps"] <= found["baseline"]["simulated_steps"]
    # the baseline is what compile writes by default: the fastest cheap design, a wavefront
    assert found["baseline"]["kind"] == "graph" and found["speedup_over_baseline"] >= 1.0
    # which beats the paper's single path by far
    path = compile_structure(field, mode="path").structpath
    assert path is not None
    single = [simulate(json.loads(dumps(path)), robots=3, cache_distance_steps=10,
                       seed=s).completion_time_steps or 0 for s in range(3)]
    assert sorted(single)[1] > 1.5 * found["simulated_steps"]
    assert result.structpath.probabilities is not None
    # the reported time is what the simulator gives for the written file, seed by seed
    doc = json.loads(dumps(result.structpath))
    runs = [simulate(doc, robots=3, cache_distance_steps=10, seed=s).completion_time_steps
            for s in range(3)]
    assert sorted(runs)[1] == found["simulated_steps"]
    assert found["lower_bound_steps"] <= found["simulated_steps"]
    assert found["structure_lower_bound_steps"] <= found["lower_bound_steps"]
    names = [d["design"] for d in found["designs"]]
    assert found["design"] in names and len(names) == len(set(names))


def test_optimize_is_deterministic_and_keeps_a_fixed_entry() -> None:
    rows = [[1, 1, 1, 1, 1, 1], [1, 2, 2, 2, 2, 1], [1, 2, 3, 3, 2, 1], [1, 2, 2, 2, 2, 1],
            [1, 1, 1, 1, 1, 1]]
    s = Structure.from_rows(rows)
    a = compile_structure(s, optimize="build-time", robots=2, entry=(0, 2))
    b = compile_structure(s, optimize="build-time", robots=2, entry=(0, 2))
    assert a.structpath is not None and b.structpath is not None
    assert dumps(a.structpath) == dumps(b.structpath)
    assert a.structpath.entry == (0, 2)


def test_unknown_objective_is_a_usage_error() -> None:
    from termesc.errors import UsageError

    with pytest.raises(UsageError):
        compile_structure(Structure.from_rows([[1, 1]]), optimize="beauty")


def test_cli_optimize_json(tmp_path: Path) -> None:
    src = tmp_path / "field.hmap"
    src.write_text("\n".join(["1 1 1 1 1 1 1 1"] * 8) + "\n", encoding="utf-8")
    out = tmp_path / "field.structpath.json"
    result = CliRunner().invoke(main, ["compile", str(src), "--optimize", "build-time",
                                       "--robots", "4", "--cache-distance", "6", "--json",
                                       "-o", str(out)])
    assert result.exit_code == 0, result.output
    summary = json.loads(result.stdout)
    found = summary["stats"]["optimize"]
    assert found["robots"] == 4 and found["cache_distance_steps"] == 6
    for key in ("simulated_steps", "lower_bound_steps", "ratio", "baseline", "designs"):
        assert key in found
    doc = json.loads(out.read_text(encoding="utf-8"))
    assert doc["compiler"]["engine"] == "optimize"
    assert doc["compiler"]["options"]["robots"] == 4
    check = CliRunner().invoke(main, ["verify", str(src), str(out), "--exhaustive"])
    assert check.exit_code == 0, check.output


def stepped_pyramid(n: int, step: int) -> Structure:
    grid = [[1 + min(x, y, n - 1 - x, n - 1 - y) // step for x in range(n)] for y in range(n)]
    return Structure(np.array(grid, dtype=np.int64))


def test_chances_let_robots_finish_a_full_orientation() -> None:
    """Regression: on a 16x16 stepped pyramid oriented away from a corner (every walkable
    edge, a split at nearly every site) uniform choices do not finish within the simulator's
    step limit with 5 robots; with the chances graph mode writes they finish well inside it."""
    from dataclasses import replace

    from termesc.search.optimize.designs import graph_structpath, orientations, with_chances

    structure = stepped_pyramid(16, 3)
    grid = SiteGrid.from_structure(structure)
    entry = grid.index_of((0, 0))
    name, out = next(orientations(grid, entry, deadline=None))
    assert name.startswith("wavefront")
    plain = graph_structpath(structure, grid, out, entry, "test")
    chosen = with_chances(structure, grid, plain)
    assert chosen.probabilities is not None
    assert len(chosen.probabilities) == len(chosen.edges)
    doc = json.loads(dumps(chosen))
    assert doc["format_version"] == "1.1"
    assert verify(structure, doc).is_safe
    fast = simulate(doc, robots=5, cache_distance_steps=10, seed=0)
    assert fast.is_clean and fast.completion_time_steps is not None
    assert fast.completion_time_steps < fast.parameters["max_steps"] / 10
    uniform = simulate(json.loads(dumps(replace(chosen, probabilities=None))), robots=5,
                       cache_distance_steps=10, seed=0)
    assert not uniform.is_finished and uniform.stop_reason == "step_limit"


def test_graph_mode_writes_chances() -> None:
    result = compile_structure(stepped_pyramid(12, 2), mode="graph")
    assert result.structpath is not None and result.structpath.kind == "graph"
    assert result.structpath.probabilities is not None


def test_a_search_cut_short_by_the_time_limit_says_so_and_keeps_what_it_ran(
        monkeypatch: pytest.MonkeyPatch) -> None:
    # the search's share of the limit made tiny, so that its deadline has passed once the
    # default is built, however fast or loaded the machine (with a limit of 0.5 s, whether
    # the search was cut depended on the load: the whole suite once saw it finish uncut)
    from termesc.search import optimize

    monkeypatch.setattr(optimize, "OPTIMIZE_SHARE", 1e-6)
    field = Structure(np.ones((24, 24), dtype=np.int64))
    result = compile_structure(field, optimize="build-time", robots=2, time_limit_s=30)
    assert result.status == "found" and result.structpath is not None
    found = result.stats["optimize"]
    assert found["stopped_by_time_limit"] is True
    assert found["simulated_steps"] is not None
    ran = [d for d in found["designs"] if d["design"] == found["design"]]
    assert ran and ran[0]["runs"] and ran[0]["runs"][0] is not None
