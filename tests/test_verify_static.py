"""Static rules: a safe and an unsafe hand-made structpath for every rule, codes and sites."""

from __future__ import annotations

import importlib.util
import itertools
import random
from pathlib import Path

import numpy as np
import pytest

from termesc.structure import Site, Structure
from termesc.verify import document_for, parse_document, static, verify
from termesc.verify.report import Violation


def line(n: int, y: int = 0) -> list[tuple[Site, Site]]:
    return [((x, y), (x + 1, y)) for x in range(n - 1)]


def chain(sites: list[Site]) -> list[tuple[Site, Site]]:
    return list(itertools.pairwise(sites))


def found(doc: dict[str, object], code: str) -> list[Violation]:
    report = verify(None, doc)  # type: ignore[arg-type]
    assert not report.is_safe and report.verdict == "unsafe"
    hits = [v for v in report.violations if v.code == code]
    assert hits, [v.render() for v in report.violations]
    return hits


def test_safe_line_path_and_graph() -> None:
    sites = [(x, 0) for x in range(4)]
    for kind in ("path", "graph"):
        doc = document_for([[1, 1, 1, 1]], line(4), kind=kind,
                           path=sites if kind == "path" else None)
        report = verify(None, doc)
        assert report.is_safe and report.violations == [] and report.verdict == "safe"


def test_single_site_structure_is_safe() -> None:
    assert verify(None, document_for([[1]], [])).is_safe


def test_e601_edge_between_non_adjacent_sites() -> None:
    doc = document_for([[1, 1, 1]], [((0, 0), (2, 0)), ((0, 0), (1, 0))])
    (hit,) = found(doc, "E601")
    assert hit.sites == [(0, 0), (2, 0)] and hit.rule == "adjacent-edges"


def test_e601_edge_into_an_empty_cell() -> None:
    doc = document_for([[1, 1, 0]], [((0, 0), (1, 0)), ((1, 0), (2, 0))])
    doc["exits"] = [[1, 0]]
    assert found(doc, "E601")[0].sites == [(1, 0), (2, 0)]


def test_e602_site_on_no_edge() -> None:
    doc = document_for([[1, 1], [1, 0]], [((0, 1), (0, 0)), ((0, 0), (1, 0))])
    doc["edges"] = [[[0, 0], [1, 0]]]
    doc["entry"] = [0, 0]
    assert found(doc, "E602")[0].sites == [(0, 1)]


def test_e603_cycle_named() -> None:
    ring = [(0, 0), (1, 0), (1, 1), (0, 1)]
    edges = [*chain(ring), ((0, 1), (0, 0)), ((1, 1), (2, 1))]
    doc = document_for([[1, 1, 0], [1, 1, 1]], edges, entry=(0, 0))
    (hit,) = found(doc, "E603")
    assert sorted(hit.sites) == sorted(ring)


def test_e604_entry_of_height_two() -> None:
    doc = document_for([[2, 1]], line(2))
    assert found(doc, "E604")[0].sites == [(0, 0)]


def test_e604_second_source() -> None:
    doc = document_for([[1, 1, 1]], [((0, 0), (1, 0)), ((2, 0), (1, 0))], entry=(0, 0))
    hits = found(doc, "E604")
    assert [(2, 0)] in [h.sites for h in hits]


def test_e604_entry_inside_a_courtyard_rim_is_not_outer() -> None:
    rows = [[1, 1, 1], [1, 0, 1], [1, 1, 1]]
    ring = [(1, 0), (2, 0), (2, 1), (2, 2), (1, 2), (0, 2), (0, 1), (0, 0)]
    doc = document_for(rows, chain(ring), kind="path", path=ring)
    assert verify(None, doc).is_safe  # outer ring sites touch the outside
    rows5 = [[1] * 5, [1, 1, 1, 1, 1], [1, 1, 0, 1, 1], [1, 1, 1, 1, 1], [1] * 5]
    structure = Structure.from_rows(rows5)
    assert (2, 1) not in structure.outer_perimeter


def test_e605_exit_of_height_two() -> None:
    doc = document_for([[1, 2]], line(2))
    assert found(doc, "E605")[0].sites == [(1, 0)]


def test_e605_declared_exit_that_has_a_successor() -> None:
    doc = document_for([[1, 1, 1]], line(3))
    doc["exits"] = [[1, 0], [2, 0]]
    assert found(doc, "E605")[0].sites == [(1, 0)]


def test_e606_unreachable_sites() -> None:
    # entry (0,0) reaches (1,0) only; (2,0) -> (2,1) hang off a second source
    doc = document_for([[1, 1, 1], [0, 0, 1]], [((0, 0), (1, 0)), ((2, 0), (2, 1))],
                       entry=(0, 0))
    assert sorted(s for v in found(doc, "E606") for s in v.sites) == [(2, 0), (2, 1)]


def test_e607_step_of_two() -> None:
    doc = document_for([[1, 3, 2, 1]], line(4))
    assert found(doc, "E607")[0].sites == [(0, 0), (1, 0)]


def test_e608_trench() -> None:
    rows = [[1, 2, 3, 4, 3], [0, 0, 0, 1, 0], [1, 2, 3, 4, 0]]
    doc = document_for(rows, [*chain([(0, 0), (1, 0), (2, 0), (3, 0), (4, 0)])], entry=(0, 0))
    hits = found(doc, "E608")
    assert hits[0].sites == [(3, 1), (3, 0), (3, 2)] and hits[0].rule == "trench"


def test_trench_of_exactly_two_is_allowed() -> None:
    rows = [[1, 2, 3], [0, 1, 0], [1, 2, 3]]
    doc = document_for(rows, line(3))
    assert all(v.code != "E608" for v in verify(None, doc).violations)


def test_e609_folded_path_that_dips_meets_conditions_but_is_unsafe() -> None:
    path = [(0, 0), (0, 1), (1, 1), (1, 0), (2, 0), (2, 1), (3, 1)]
    doc = document_for([[1, 1, 1, 0], [2, 2, 2, 1]], chain(path), kind="path", path=path)
    (hit,) = found(doc, "E609")
    assert hit.sites == [(1, 1), (0, 1), (2, 1)] and "level-2" in hit.message


def test_e609_parallel_branches_fig6c() -> None:
    edges = [((0, 0), (0, 1)), ((0, 1), (0, 2)), *line(4, 0), *line(4, 1), *line(4, 2),
             ((3, 0), (3, 1)), ((3, 1), (3, 2))]
    doc = document_for([[1] * 4] * 3, edges)
    assert sorted(v.sites[0] for v in found(doc, "E609")) == [(1, 1), (2, 1)]


def test_e609_merge_from_opposite_sides() -> None:
    edges = [((1, 0), (0, 0)), ((1, 0), (2, 0)), ((0, 0), (0, 1)), ((2, 0), (2, 1)),
             ((0, 1), (1, 1)), ((2, 1), (1, 1)), ((1, 1), (1, 2))]
    doc = document_for([[1, 1, 1], [1, 1, 1], [0, 1, 0]], edges)
    assert [v.sites for v in found(doc, "E609")] == [[(1, 1), (0, 1), (2, 1)]]


def test_no_sandwich_reachability_through_a_long_detour_counts() -> None:
    # boustrophedon: the south neighbour is reached only after the whole row and a turn
    path = [(0, 0), (1, 0), (2, 0), (3, 0), (3, 1), (2, 1), (1, 1), (0, 1), (0, 2), (1, 2),
            (2, 2), (3, 2)]
    for kind in ("path", "graph"):
        doc = document_for([[1] * 4] * 3, chain(path), kind=kind,
                           path=path if kind == "path" else None)
        assert verify(None, doc).is_safe


def test_no_sandwich_in_a_graph_needs_a_search_past_a_merge(
        monkeypatch: pytest.MonkeyPatch) -> None:
    # (1,1)'s south neighbour (1,2) is reached through a merge the DFS tree does not own
    edges = [((0, 0), (1, 0)), ((1, 0), (2, 0)), ((0, 0), (0, 1)), ((0, 1), (1, 1)),
             ((1, 1), (2, 1)), ((2, 0), (2, 1)), ((2, 1), (2, 2)), ((2, 2), (1, 2)),
             ((1, 2), (0, 2))]
    searches: list[tuple[int, int]] = []
    original = static._Labels._search

    def counted(self: static._Labels, start: int, goal: int) -> bool:
        searches.append((start, goal))
        return original(self, start, goal)

    monkeypatch.setattr(static._Labels, "_search", counted)
    doc = document_for([[1] * 3] * 3, edges)
    assert verify(None, doc).is_safe  # the short search finds it
    assert searches == []
    monkeypatch.setattr(static, "LOCAL_SEARCH_MAX_QUERIES", 0)
    assert verify(None, doc).is_safe  # the depth-first labels alone
    # labels from (1,0) first: (1,1) then meets (2,1) already labelled, and only the pruned
    # search can tell that (1,2) is below it and (2,0) is not
    parsed = parse_document(doc)
    graph = static._Graph(9, parsed.edge_ids[:, 0], parsed.edge_ids[:, 1])
    topo = np.asarray(static._topological_order(graph, np.ones(9, dtype=bool)))
    labels = static._Labels([1] * 9, graph, topo, 1, starts=np.asarray([1, 4]))
    got = labels.reaches(np.asarray([4, 4, 1]), np.asarray([7, 2, 8]))
    assert got.tolist() == [True, False, True]
    assert (4, 7) in searches and (4, 2) in searches


def test_short_search_and_labels_agree_on_random_graphs(monkeypatch: pytest.MonkeyPatch) -> None:
    spec = importlib.util.spec_from_file_location(
        "random_structpaths", Path(__file__).parent / "data" / "verify" / "random_structpaths.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    rng = random.Random(7)
    compared = 0
    for _ in range(150):
        case = module.random_case(rng, 5, 4)
        if case is None:
            continue
        structure, doc = case
        results = []
        for limit in (0, 4096):
            monkeypatch.setattr(static, "LOCAL_SEARCH_MAX_QUERIES", limit)
            results.append([(v.code, v.sites) for v in verify(structure, doc).violations])
        assert results[0] == results[1]
        compared += any(code == "E609" for code, _ in results[0])
    assert compared > 10


def test_e612_path_that_is_not_its_edges() -> None:
    path = [(0, 0), (1, 0), (2, 0)]
    doc = document_for([[1, 1, 1]], chain(path), kind="path", path=path)
    doc["path"] = [[0, 0], [1, 0], [1, 0]]
    hits = found(doc, "E612")
    assert [(1, 0)] in [h.sites for h in hits]


def test_e612_path_with_an_extra_edge() -> None:
    path = [(0, 0), (1, 0), (1, 1), (0, 1)]
    doc = document_for([[1, 1], [1, 1]], [*chain(path), ((0, 0), (0, 1))], kind="path",
                       path=path)
    assert found(doc, "E612")[0].sites == [(0, 0), (0, 1)]


def test_violations_are_capped_per_code_and_counted() -> None:
    n = 30
    rows = [[1] * n for _ in range(3)]
    edges = [((0, 0), (0, 1)), ((0, 1), (0, 2)), *line(n, 0), *line(n, 1), *line(n, 2),
             ((n - 1, 0), (n - 1, 1)), ((n - 1, 1), (n - 1, 2))]
    report = verify(None, document_for(rows, edges))
    assert len([v for v in report.violations if v.code == "E609"]) == 20
    assert report.omitted == {"E609": n - 2 - 20}


def test_static_check_uses_the_structure_target_with_temporary_blocks() -> None:
    doc = document_for([[1, 1, 1]], line(3), temporary=[[0, 2, 0]])
    assert found(doc, "E607")  # 1 -> 3 along the build path
    parsed = parse_document(doc)
    assert parsed.structure.target.tolist() == [[1, 3, 1]]


@pytest.mark.parametrize("size", [60])
def test_large_boustrophedon_is_fast_and_safe(size: int) -> None:
    path: list[Site] = []
    for y in range(size):
        xs = range(size) if y % 2 == 0 else range(size - 1, -1, -1)
        path.extend((x, y) for x in xs)
    rows = [[1] * size for _ in range(size)]
    assert verify(None, document_for(rows, chain(path), kind="path", path=path)).is_safe
    assert verify(None, document_for(rows, chain(path))).is_safe


def test_e604_entry_other_than_the_structures_fixed_entry() -> None:
    doc = document_for([[1, 1, 1]], line(3))
    fixed = Structure(heights=[[1, 1, 1]], entry=(2, 0))
    report = verify(fixed, doc)
    assert [v.sites for v in report.violations if v.code == "E604"] == [[(0, 0), (2, 0)]]
    assert verify(Structure(heights=[[1, 1, 1]], entry=(0, 0)), doc).is_safe


def brute_force_sandwich_breaks(structure: Structure, doc: dict[str, object]
                                ) -> set[tuple[Site, Site, Site]]:
    """The no-sandwich rule by a breadth-first search per query (the definition, slowly)."""
    edges = [(tuple(a), tuple(b)) for a, b in doc["edges"]]  # type: ignore[attr-defined]
    succ: dict[Site, list[Site]] = {}
    for a, b in edges:
        succ.setdefault(a, []).append(b)

    def reaches(x: Site, y: Site, m: int) -> bool:
        seen, queue = {x}, [x]
        for v in queue:
            for w in succ.get(v, []):
                if w == y:
                    return True
                if w not in seen and structure.height(w) >= m:
                    seen.add(w)
                    queue.append(w)
        return False

    breaks = set()
    for x in structure.sites:
        for (ax, ay), (bx, by) in (((0, -1), (0, 1)), ((-1, 0), (1, 0))):
            a, b = (x[0] + ax, x[1] + ay), (x[0] + bx, x[1] + by)
            if structure.is_site(a) and structure.is_site(b):
                m = min(structure.height(x), structure.height(a), structure.height(b))
                if not (reaches(x, a, m) or reaches(x, b, m)):
                    breaks.add((x, a, b))
    return breaks


@pytest.mark.parametrize("limit", [0, 4096])
def test_no_sandwich_rule_matches_its_definition(monkeypatch: pytest.MonkeyPatch,
                                                 limit: int) -> None:
    spec = importlib.util.spec_from_file_location(
        "random_structpaths", Path(__file__).parent / "data" / "verify" / "random_structpaths.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    monkeypatch.setattr(static, "LOCAL_SEARCH_MAX_QUERIES", limit)
    monkeypatch.setattr(static, "MAX_PER_CODE", 10_000)
    rng = random.Random(limit + 11)
    with_breaks = 0
    for _ in range(120):
        case = module.random_case(rng, rng.choice([4, 5, 6]), rng.choice([3, 4, 5]))
        if case is None:
            continue
        structure, doc = case
        report = verify(structure, doc)
        if any(v.code == "E603" for v in report.violations):
            continue
        found = {tuple(v.sites) for v in report.violations if v.code == "E609"}
        assert found == brute_force_sandwich_breaks(structure, doc)
        with_breaks += bool(found)
    assert with_breaks > 10


@pytest.mark.parametrize("kind", ["path", "graph"])
def test_no_sandwich_rule_on_chains_matches_its_definition(monkeypatch: pytest.MonkeyPatch,
                                                           kind: str) -> None:
    monkeypatch.setattr(static, "MAX_PER_CODE", 10_000)
    rng = random.Random(5)
    with_breaks = 0
    for _ in range(150):
        width, depth = rng.choice([3, 4, 5]), rng.choice([3, 4])
        walk = [(rng.randrange(width), rng.randrange(depth))]
        while True:  # a random self-avoiding walk is the path
            x, y = walk[-1]
            steps = [(x + dx, y + dy) for dx, dy in ((1, 0), (-1, 0), (0, 1), (0, -1))
                     if 0 <= x + dx < width and 0 <= y + dy < depth
                     and (x + dx, y + dy) not in walk]
            if not steps:
                break
            walk.append(rng.choice(steps))
        rows = [[0] * width for _ in range(depth)]
        for x, y in walk:
            rows[y][x] = rng.choice([1, 2, 3])
        structure = Structure.from_rows(rows)
        doc = document_for(rows, chain(walk), kind=kind, path=walk if kind == "path" else None)
        found = {tuple(v.sites) for v in verify(structure, doc).violations if v.code == "E609"}
        assert found == brute_force_sandwich_breaks(structure, doc)
        with_breaks += bool(found)
    assert with_breaks > 10


def test_chain_with_a_site_left_out_still_checks_the_sandwich_rule() -> None:
    # (1,1) is on no edge; it still sits between (0,1) and (2,1), which the chain never orders
    walk = [(0, 0), (0, 1), (0, 2), (1, 2), (2, 2), (2, 1), (2, 0), (1, 0)]
    doc = document_for([[1, 1, 1], [1, 1, 1], [1, 1, 1]], chain(walk), entry=(0, 0))
    doc["exits"] = [[1, 0]]
    codes = {(v.code, tuple(v.sites)) for v in verify(None, doc).violations}
    assert ("E602", ((1, 1),)) in codes
    assert ("E609", ((1, 1), (0, 1), (2, 1))) in codes
