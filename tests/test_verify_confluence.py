"""Deciding every attachment order by confluence agrees with enumerating the states."""

from __future__ import annotations

import importlib.util
import random
from pathlib import Path
from typing import Any

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from termesc.structure import Site
from termesc.verify import document_for, load_document, parse_document, verify
from termesc.verify.confluence import decide
from termesc.verify.explore import Model

DATA = Path(__file__).parent / "data" / "verify"
STRUCTURAL = {"E601", "E602", "E603", "E604", "E605", "E606", "E612"}


def _load(name: str) -> Any:
    spec = importlib.util.spec_from_file_location(name, DATA / f"{name}.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


random_structpaths = _load("random_structpaths")
replay = _load("replay")
bench = _load("bench_explore")


def test_samples_get_the_same_verdict_and_replayable_witnesses(samples_dir: Path) -> None:
    for path in sorted((samples_dir / "structpaths").glob("*.structpath.json")):
        doc = load_document(path)
        by_states = verify(None, doc, exhaustive=True)
        by_confluence = verify(None, doc, exhaustive=True, method="confluence")
        assert by_states.verdict == by_confluence.verdict, path.name
        assert by_confluence.method == "confluence" and by_confluence.states_explored > 0
        for violation in by_confluence.violations:
            if violation.witness is not None:
                assert violation.code == "E609"
                assert replay.ends_in_sandwich(doc, violation.witness)


def test_deadlock_is_found_by_one_run_with_its_witness() -> None:
    doc = document_for([[1, 2, 4, 3, 2, 1]], [((x, 0), (x + 1, 0)) for x in range(5)])
    outcome = decide(parse_document(doc))
    (dead,) = outcome.violations
    assert dead.code == "E610" and dead.witness is not None
    h = replay.replay(doc, dead.witness)
    assert not any(replay.rule_holds(doc, h, s) for s in h)


def test_far_beyond_enumeration() -> None:
    rows, edges = bench.comb(6, [1, 2, 3, 2, 1])
    doc = document_for(rows, edges, entry=(0, 0))
    assert verify(None, doc, exhaustive=True, max_states=20_000).verdict == "budget_exhausted"
    report = verify(None, doc, exhaustive=True, method="confluence")
    assert report.verdict == "safe" and report.states_explored < 20_000
    width = 12
    edges_6c: list[tuple[Site, Site]] = [((0, 0), (0, 1)), ((0, 1), (0, 2))]
    edges_6c += [((x, y), (x + 1, y)) for y in range(3) for x in range(width - 1)]
    edges_6c += [((width - 1, 0), (width - 1, 1)), ((width - 1, 1), (width - 1, 2))]
    doc_6c = document_for([[1] * width] * 3, edges_6c)
    unsafe = verify(None, doc_6c, exhaustive=True, method="confluence")
    witness = next(v for v in unsafe.violations if v.witness is not None).witness
    assert witness is not None and replay.ends_in_sandwich(doc_6c, witness)


def test_the_runs_respect_the_state_budget() -> None:
    rows, edges = bench.comb(4, [1, 2, 3, 2, 1])
    outcome = decide(parse_document(document_for(rows, edges, entry=(0, 0))), max_states=50)
    assert outcome.budget_exhausted and outcome.violations == ()


@settings(max_examples=80)
@given(st.integers(min_value=0, max_value=2**32 - 1))
def test_confluence_agrees_with_state_enumeration(seed: int) -> None:
    rng = random.Random(seed)
    for _ in range(40):
        case = random_structpaths.random_case(rng, rng.choice([2, 3, 4]), rng.choice([2, 3]))
        if case is None:
            continue
        structure, doc = case
        static_codes = {v.code for v in verify(structure, doc).violations}
        if static_codes & STRUCTURAL:
            continue
        parsed = parse_document(doc, structure)
        from termesc.verify.explore import explore

        states = explore(parsed, max_states=300_000)
        confluence = decide(parsed)
        assert not states.budget_exhausted
        assert bool(states.violations) == bool(confluence.violations)
        if confluence.violations:
            (found,) = confluence.violations
            assert found.witness is not None
            if found.code == "E609":  # no deadlock in any order, so the states show a sandwich
                assert states.violations[0].code == "E609"
                assert replay.ends_in_sandwich(doc, found.witness)
            else:  # a deadlock in every order; enumeration may meet a sandwich first
                assert found.code == "E610"
                h = replay.replay(doc, found.witness)
                assert not any(replay.rule_holds(doc, h, s) for s in h)
        return


@pytest.mark.parametrize("seed", range(3))
def test_sites_joined_by_an_edge_are_never_both_ready(seed: int) -> None:
    """The lemma the method rests on (it holds for any DAG), along random attachment orders."""
    rng = random.Random(seed)
    checked = 0
    while checked < 40:
        case = random_structpaths.random_case(rng, 4, 4)
        if case is None:
            continue
        structure, doc = case
        model = Model.from_parsed(parse_document(doc, structure))
        heights = model.start()
        while True:
            ready = [i for i in range(len(heights)) if model.may_attach(heights, i)]
            for i in ready:
                assert not set(model.successors[i]) & set(ready)
            if not ready:
                break
            heights[rng.choice(ready)] += 1
        checked += 1


@pytest.mark.slow
def test_confluence_agrees_on_many_larger_random_cases() -> None:
    from termesc.verify.explore import explore

    rng = random.Random(99)
    compared = 0
    for _ in range(3000):
        case = random_structpaths.random_case(rng, rng.choice([3, 4, 5]), rng.choice([3, 4]))
        if case is None:
            continue
        structure, doc = case
        if {v.code for v in verify(structure, doc).violations} & STRUCTURAL:
            continue
        parsed = parse_document(doc, structure)
        states = explore(parsed, max_states=400_000)
        if states.budget_exhausted:
            continue
        confluence = decide(parsed)
        assert bool(states.violations) == bool(confluence.violations)
        if confluence.violations and confluence.violations[0].code == "E609":
            assert states.violations[0].code == "E609"
        compared += 1
    assert compared > 100
