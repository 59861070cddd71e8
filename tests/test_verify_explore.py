"""The exhaustive explorer: planted failures found with witnesses that really fail on replay."""

from __future__ import annotations

import importlib.util
import itertools
import random
from pathlib import Path
from typing import Any

import pytest
from hypothesis import given
from hypothesis import strategies as st

from termesc.structure import Site
from termesc.verify import document_for, parse_document, verify
from termesc.verify.explore import Model, explore


def _load_generator() -> Any:
    spec = importlib.util.spec_from_file_location(
        "random_structpaths", Path(__file__).parent / "data" / "verify" / "random_structpaths.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module.random_case


random_case = _load_generator()

STRUCTURAL = {"E601", "E602", "E603", "E604", "E605", "E606", "E612"}


def chain(sites: list[Site]) -> list[tuple[Site, Site]]:
    return list(itertools.pairwise(sites))


def folded_dip() -> dict[str, Any]:
    path = [(0, 0), (0, 1), (1, 1), (1, 0), (2, 0), (2, 1), (3, 1)]
    return document_for([[1, 1, 1, 0], [2, 2, 2, 1]], chain(path), kind="path", path=path)


def rule_holds(doc: dict[str, Any], h: dict[Site, int], x: Site) -> bool:
    """The robot model's rule, written out again here so the replay checks the explorer."""
    t = {(i, j): v for j, row in enumerate(doc["structure"]["heights"]) for i, v in
         enumerate(row) if v}
    succ = [tuple(b) for a, b in doc["edges"] if tuple(a) == x]
    pred = [tuple(a) for a, b in doc["edges"] if tuple(b) == x]
    if h[x] >= t[x]:
        return False
    if not succ and h[x] != 0:  # the ground beyond an exit
        return False
    return (all(h[y] == h[x] for y in succ)
            and all(h[p] == h[x] + 1 or h[p] == h[x] == t[p] for p in pred))


def replay(doc: dict[str, Any], witness: list[Site]) -> dict[Site, int]:
    """Heights after attaching ``witness`` in order; asserts each attachment is allowed."""
    h = {(i, j): 0 for j, row in enumerate(doc["structure"]["heights"]) for i, v in
         enumerate(row) if v}
    h[tuple(doc["entry"])] = 1  # type: ignore[index]
    for x in witness:
        assert rule_holds(doc, h, x), f"witness attaches at {x} where the rule forbids it"
        h[x] += 1
    return h


def test_folded_path_meeting_conditions_1_to_5_is_rejected_with_a_witness() -> None:
    doc = folded_dip()
    report = verify(None, doc, exhaustive=True)
    assert report.verdict == "unsafe" and report.exhaustive and report.states_explored > 0
    (hit,) = [v for v in report.violations if v.witness is not None]
    assert hit.code == "E609" and hit.sites == [(1, 1), (0, 1), (2, 1)]
    assert hit.witness is not None
    *before, last = hit.witness
    h = replay(doc, before)
    assert last == (1, 1) and rule_holds(doc, h, last)
    level = h[last] + 1
    assert h[(0, 1)] >= level and h[(2, 1)] >= level  # the block goes in between the two


def test_safe_structpaths_are_accepted(samples_dir: Path) -> None:
    safe = ["line", "ramp", "u_shape", "serpentine", "folded_safe", "plus", "diamond_merge",
            "wide_branches"]
    from termesc.verify import load_document
    for name in safe:
        doc = load_document(samples_dir / "structpaths" / f"{name}.structpath.json")
        report = verify(None, doc, exhaustive=True)
        assert report.verdict == "safe", (name, [v.render() for v in report.violations])
        assert report.states_explored >= 2


def reachable_states(doc: dict[str, Any]) -> int:
    """Breadth-first count of the height vectors the rule reaches (independent of explore)."""
    start = replay(doc, [])
    order = sorted(start)
    seen = {tuple(start[s] for s in order)}
    frontier = [start]
    while frontier:
        following = []
        for h in frontier:
            for x in order:
                if rule_holds(doc, h, x):
                    nxt = dict(h)
                    nxt[x] += 1
                    key = tuple(nxt[s] for s in order)
                    if key not in seen:
                        seen.add(key)
                        following.append(nxt)
        frontier = following
    return len(seen)


@pytest.mark.parametrize("name", ["ramp", "u_shape", "plus", "wide_branches", "folded_safe"])
def test_every_reachable_state_is_counted(samples_dir: Path, name: str) -> None:
    from termesc.verify import load_document

    doc = load_document(samples_dir / "structpaths" / f"{name}.structpath.json")
    outcome = explore(parse_document(doc))
    assert outcome.violations == () and not outcome.budget_exhausted
    assert outcome.states_explored == reachable_states(doc)


def test_parallel_branches_give_a_replayable_sandwich() -> None:
    edges = [((0, 0), (0, 1)), ((0, 1), (0, 2)), *[((x, y), (x + 1, y)) for y in range(3)
                                                   for x in range(3)],
             ((3, 0), (3, 1)), ((3, 1), (3, 2))]
    doc = document_for([[1] * 4] * 3, edges)
    outcome = explore(parse_document(doc))
    (hit,) = outcome.violations
    assert hit.code == "E609" and hit.witness is not None
    *before, last = hit.witness
    h = replay(doc, before)
    x, a, b = hit.sites
    assert last == x and h[a] >= 1 and h[b] >= 1 and h[x] == 0


def test_a_step_of_two_in_the_target_deadlocks_with_a_witness() -> None:
    doc = document_for([[1, 2, 4, 3, 2, 1]], chain([(x, 0) for x in range(6)]))
    report = verify(None, doc, exhaustive=True)
    codes = [v.code for v in report.violations]
    assert "E607" in codes and "E610" in codes
    (dead,) = [v for v in report.violations if v.code == "E610"]
    assert dead.witness is not None
    h = replay(doc, dead.witness)
    assert not any(rule_holds(doc, h, s) for s in h)
    assert any(h[s] < v for s, v in [((x, 0), t) for x, t in enumerate([1, 2, 4, 3, 2, 1])])
    assert (2, 0) in dead.sites


def test_budget_exhaustion_is_never_called_safe() -> None:
    rows = [[1, 1, 1, 1, 1, 1], [1, 2, 2, 2, 2, 1]]
    edges = [((0, 0), (1, 0)), ((0, 0), (0, 1)), *chain([(x, 0) for x in range(1, 6)]),
             ((0, 1), (1, 1)), *chain([(x, 1) for x in range(1, 6)]), ((5, 0), (5, 1))]
    doc = document_for(rows, edges)
    full = verify(None, doc, exhaustive=True)
    assert full.verdict == "safe"
    short = verify(None, doc, exhaustive=True, max_states=10)
    assert short.verdict == "budget_exhausted" and not short.is_safe
    assert short.states_explored == 10 and short.violations == []
    exact = verify(None, doc, exhaustive=True, max_states=full.states_explored)
    assert exact.verdict == "safe"


def test_progress_is_reported_on_long_runs() -> None:
    from termesc.verify import explore as explore_module

    counts: list[int] = []
    rows = [[1, 2, 3, 2, 1], [1, 0, 0, 0, 0], [1, 2, 3, 2, 1], [1, 0, 0, 0, 0],
            [1, 2, 3, 2, 1], [1, 0, 0, 0, 0], [1, 2, 3, 2, 1]]
    edges: list[tuple[Site, Site]] = []
    for y in range(0, 7, 2):
        edges += chain([(x, y) for x in range(5)])
        if y < 6:
            edges += [((0, y), (0, y + 1)), ((0, y + 1), (0, y + 2))]
    outcome = explore_module.explore(parse_document(document_for(rows, edges)),
                                     progress=counts.append)
    assert outcome.states_explored > explore_module.PROGRESS_EVERY
    assert counts and counts[0] == explore_module.PROGRESS_EVERY


def test_model_reads_the_rule_tables() -> None:
    model = Model.from_parsed(parse_document(folded_dip()))
    i = model.sites.index((1, 1))
    assert [model.sites[j] for j in model.successors[i]] == [(1, 0)]
    assert {(model.sites[a], model.sites[b]) for a, b in model.opposite[i]} == {
        ((0, 1), (2, 1))}


@given(st.integers(min_value=0, max_value=2**32 - 1))
def test_static_rules_and_explorer_agree_on_random_small_structpaths(seed: int) -> None:
    """Static pass => no interleaving fails; a broken no-sandwich rule => some interleaving does."""
    rng = random.Random(seed)
    for _ in range(40):
        case = random_case(rng, rng.choice([2, 3, 4]), rng.choice([2, 3]))
        if case is None:
            continue
        structure, doc = case
        static = verify(structure, doc)
        codes = {v.code for v in static.violations}
        if codes & STRUCTURAL:
            continue
        full = verify(structure, doc, exhaustive=True, max_states=200_000)
        assert full.verdict != "budget_exhausted"
        found = [v for v in full.violations if v.witness is not None]
        if not codes:
            assert found == [], (structure.heights.tolist(), doc["edges"])
        else:
            assert found, (codes, structure.heights.tolist(), doc["edges"])
            if codes == {"E609"}:
                assert found[0].code == "E609"
        return


@pytest.mark.slow
def test_static_and_explorer_agree_on_many_random_cases() -> None:
    rng = random.Random(20261214)
    agreed = 0
    for _ in range(4000):
        case = random_case(rng, rng.choice([3, 4]), rng.choice([3, 4]))
        if case is None:
            continue
        structure, doc = case
        codes = {v.code for v in verify(structure, doc).violations}
        if codes & STRUCTURAL:
            continue
        full = verify(structure, doc, exhaustive=True, max_states=500_000)
        found = [v for v in full.violations if v.witness is not None]
        assert bool(found) == bool(codes) or full.verdict == "budget_exhausted"
        agreed += 1
    assert agreed > 100


def test_long_flat_lines_keep_states_apart() -> None:
    # 100 sites of target 1: the state key needs 2**100, beyond 64-bit integers
    n = 100
    doc = document_for([[1] * n], chain([(x, 0) for x in range(n)]))
    outcome = explore(parse_document(doc))
    assert outcome.violations == () and outcome.states_explored == n
