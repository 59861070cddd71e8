"""Property tests: random small structures get a verified graph or a proof, never a wrong one."""

from __future__ import annotations

import itertools

import numpy as np
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from termesc.errors import InputError
from termesc.search import CompileOptions, compile_structure
from termesc.search.graph import compile_graph
from termesc.search.grid_rules import SiteGrid, check_orientation
from termesc.structure import Structure

#: brute force tries 3**pairs orientations (none, one way, the other) per entry candidate
BRUTE_FORCE_MAX_PAIRS = 7


def brute_force_exists(structure: Structure) -> bool | None:
    """Whether any graph structpath exists, by enumeration (None when too many pairs)."""
    grid = SiteGrid.from_structure(structure)
    pairs = [(i, d) for d in (1, 2) for i in np.flatnonzero(grid.walkable[d]).tolist()]
    if len(pairs) > BRUTE_FORCE_MAX_PAIRS:
        return None
    entries = np.flatnonzero(grid.is_candidate).tolist()
    for choice in itertools.product((0, 1, 2), repeat=len(pairs)):
        out = np.zeros((4, grid.size), dtype=bool)
        for (i, d), c in zip(pairs, choice, strict=True):
            if c == 1:
                out[d, i] = True
            elif c == 2:
                out[(d + 2) % 4, int(grid.nbr[d, i])] = True
        for entry in entries:
            if not check_orientation(grid, out, entry, max_violations=1):
                return True
    return False


@st.composite
def small_structures(draw: st.DrawFn) -> Structure:
    width = draw(st.integers(1, 4))
    depth = draw(st.integers(1, 3))
    rows = draw(st.lists(st.lists(st.integers(0, 3), min_size=width, max_size=width),
                         min_size=depth, max_size=depth))
    structure = Structure.from_rows(rows)
    try:
        structure.validate()
    except InputError:
        assume(False)
    return structure


@settings(suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much],
          deadline=None)
@given(small_structures())
def test_a_verified_graph_or_a_proof(structure: Structure) -> None:
    result = compile_structure(structure, mode="graph", time_limit_s=20)
    assert result.status in ("found", "infeasible"), result.reason
    truth = brute_force_exists(structure)
    if result.status == "found":
        # compile_structure ran the independent verifier (exhaustively at this size)
        assert result.verification is not None and result.verification["is_safe"]
        assert truth is not False
    else:
        assert result.reason
        assert truth is not True, f"claimed infeasible: {result.reason}"


@settings(suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much],
          deadline=None)
@given(small_structures())
def test_constructive_and_cpsat_agree_on_existence(structure: Structure) -> None:
    constructive = compile_graph(structure, CompileOptions(mode="graph", solver="constructive"))
    exact = compile_graph(structure, CompileOptions(mode="graph", solver="cpsat",
                                                    time_limit_s=20))
    assert exact.status in ("found", "infeasible"), exact.reason
    if constructive.status == "found":
        assert exact.status == "found"
    if constructive.status == "infeasible":
        assert exact.status == "infeasible"
    for result in (constructive, exact):
        if result.structpath is not None:
            grid = SiteGrid.from_structure(structure)
            out = np.zeros((4, grid.size), dtype=bool)
            offsets = {(0, -1): 0, (1, 0): 1, (0, 1): 2, (-1, 0): 3}
            for a, b in result.structpath.edges:
                out[offsets[(b[0] - a[0], b[1] - a[1])], grid.index_of(a)] = True
            assert check_orientation(grid, out, grid.index_of(result.structpath.entry)) == []


@st.composite
def medium_structures(draw: st.DrawFn) -> Structure:
    """Mostly gentle slopes (each site within one of the site above it), some holes, and
    occasional cliffs between neighbours in a row."""
    width = draw(st.integers(2, 6))
    depth = draw(st.integers(2, 5))
    steps = draw(st.lists(st.integers(-1, 1), min_size=width * depth,
                          max_size=width * depth))
    holes = draw(st.lists(st.integers(0, 7), min_size=width * depth,
                          max_size=width * depth))
    rows = [[0] * width for _ in range(depth)]
    for y in range(depth):
        for x in range(width):
            base = rows[y - 1][x] if y else (rows[0][x - 1] if x else 1)
            rows[y][x] = min(4, max(1, base + steps[y * width + x]))
    for k, hole in enumerate(holes):
        if hole == 0:
            rows[k // width][k % width] = 0
    structure = Structure.from_rows(rows)
    try:
        structure.validate()
    except InputError:
        assume(False)
    return structure


@settings(suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much],
          deadline=None, max_examples=40)
@given(medium_structures())
def test_proofs_agree_with_the_exact_model(structure: Structure) -> None:
    """Every proof of the cheap analyses is confirmed by the exact model run without them."""
    from termesc.search.graph.cpsat import solve_cpsat
    from termesc.search.graph.proofs import cut_proof, forced_proof, quick_proof

    grid = SiteGrid.from_structure(structure)
    proof = quick_proof(grid, None) or cut_proof(grid, None) or forced_proof(grid, None)
    # the trench rule is not part of the model (it holds or fails whatever the structpath)
    assume(proof is None or proof.rule not in ("trench", "no-entry"))
    exact = solve_cpsat(grid, None, time_limit_s=20)
    if proof is not None:
        assert exact.status != "found", f"proof {proof.rule} but the model found a graph"
    if exact.status == "found":
        assert exact.out is not None and exact.entry is not None
        assert check_orientation(grid, exact.out, exact.entry) == []


@settings(suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much],
          deadline=None, max_examples=40)
@given(medium_structures())
def test_propagation_proofs_agree_with_the_exact_model(structure: Structure) -> None:
    """A proof by forcing edges in turn is never contradicted by the exact model."""
    from termesc.search.graph.cpsat import solve_cpsat
    from termesc.search.graph.propagate import propagation_proof

    grid = SiteGrid.from_structure(structure)
    proof = propagation_proof(grid, None)
    if proof is None:
        return
    exact = solve_cpsat(grid, None, time_limit_s=20)
    assert exact.status != "found", f"propagation proof but the model found a graph: {proof}"


@settings(suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much],
          deadline=None, max_examples=30)
@given(medium_structures())
def test_medium_structures_never_get_a_wrong_answer(structure: Structure) -> None:
    result = compile_structure(structure, mode="graph", time_limit_s=20)
    assert result.status in ("found", "infeasible"), result.reason
    if result.status == "found":
        assert result.verification is not None and result.verification["is_safe"]
