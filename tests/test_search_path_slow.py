"""Large and peer structures through the single-path compiler (slow: run with -m slow)."""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import pytest

from termesc.formats import load
from termesc.search import CompileOptions, compile_structure
from termesc.search.path import compile_path
from termesc.search.rules import path_violation
from termesc.structure import Structure

pytestmark = pytest.mark.slow

OPTIONS = CompileOptions(mode="path", time_limit_s=30.0, workers=1)

# what the compiler concludes for each peer structure, and the proof's opening words
PEER_OUTCOMES = {
    "Castle_small": ("infeasible", "4 dead ends"),
    "Vittoria_complete": ("infeasible", "chessboard colours"),
    "samurai_small_structure": ("infeasible", "exhaustive search"),
    "zh_12LayerCurvedWall": ("found", ""),
    "zh_3LayerL": ("found", ""),
    "zh_3LayerTShape": ("infeasible", "3 dead ends"),
    "zh_5LayerTShape": ("infeasible", "exhaustive search"),
    "zh_5LayerWall": ("found", ""),
    "zh_6LayerCrossShape": ("infeasible", "4 dead ends"),
    "zh_6LayerTshape": ("infeasible", "3 dead ends"),
}


@pytest.mark.parametrize("name", sorted(PEER_OUTCOMES))
def test_peer_structures(peer_dir: Path, name: str) -> None:
    structure = load(str(peer_dir / f"{name}.csv"))
    result = compile_structure(structure, OPTIONS)
    status, phrase = PEER_OUTCOMES[name]
    assert result.status == status, result.reason
    assert result.reason.startswith(phrase) or phrase in result.reason
    if result.structpath is not None:
        assert path_violation(structure, result.structpath.path or ()) is None


def test_two_thousand_site_courtyard_is_quick() -> None:
    grid = np.ones((104, 104), dtype=np.int64)
    grid[5:99, 5:99] = 0
    structure = Structure(grid)
    start = time.perf_counter()
    result = compile_structure(structure, OPTIONS)
    assert time.perf_counter() - start < 10.0
    assert result.status == "found" and result.engine == "constructive"


def test_two_hundred_site_pyramid_is_proven_impossible() -> None:
    n = 14
    rows = [[1 + min(x, y, n - 1 - x, n - 1 - y) for x in range(n)] for y in range(n)]
    result = compile_path(Structure.from_rows(rows), OPTIONS)
    assert result.status == "infeasible"
    assert result.engine in ("dfs", "cpsat")


def test_terraced_ten_thousand_sites() -> None:
    rows = [[1 + min(y, 99 - y) // 3] * 100 for y in range(100)]
    structure = Structure.from_rows(rows)
    result = compile_structure(structure, OPTIONS)
    assert result.status == "found" and result.engine == "constructive"


@pytest.mark.parametrize("n", [10, 14])
def test_cpsat_alone_proves_pyramids_impossible(n: int) -> None:
    """An independent check of the DFS proofs on the same structures."""
    rows = [[1 + min(x, y, n - 1 - x, n - 1 - y) for x in range(n)] for y in range(n)]
    options = CompileOptions(mode="path", solver="cpsat", time_limit_s=30.0, workers=1)
    result = compile_path(Structure.from_rows(rows), options)
    assert result.status == "infeasible" and result.engine == "cpsat"


def test_dfs_and_cpsat_agree_on_medium_structures() -> None:
    """Random 16-64 site structures: the DFS proofs and CP-SAT's never contradict."""
    import random

    from termesc.search.path.checks import first_proof
    from termesc.search.path.cpsat import run_cpsat
    from termesc.search.path.dfs import run_dfs
    from termesc.search.rules import PathProblem

    rng = random.Random(21)
    decided = 0
    for _ in range(150):
        width, depth = rng.randint(4, 8), rng.randint(4, 8)
        grid = np.ones((depth, width), dtype=np.int64)
        for _ in range(rng.randint(1, 4)):
            x0, y0 = rng.randrange(width), rng.randrange(depth)
            x1, y1 = rng.randrange(x0, width), rng.randrange(y0, depth)
            grid[y0:y1 + 1, x0:x1 + 1] += 1
        structure = Structure(grid)
        problem = PathProblem.build(structure)
        if first_proof(problem) is not None:
            continue
        dfs = run_dfs(problem, 10.0)
        cpsat = run_cpsat(problem, 20.0, CompileOptions(workers=1))
        assert {dfs.status, cpsat.status} != {"found", "infeasible"}, grid.tolist()
        for out in (dfs, cpsat):
            if out.path is not None:
                assert path_violation(structure, problem.to_sites(out.path)) is None
        decided += dfs.status != "gave_up" and cpsat.status != "gave_up"
    assert decided > 20
