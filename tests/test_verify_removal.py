"""Removal of temporary blocks in the verifier: rules R0-R3, the hand-over, and the explorer of
explicit robots, cross-checked against an independent brute-force explorer."""

from __future__ import annotations

import itertools
import json
import random
from pathlib import Path
from typing import Any

import pytest

from termesc.verify import document_for, verify
from termesc.verify.document import parse_document
from termesc.verify.phases import PhaseModel, explore_phases
from termesc.verify.removal import removal_violations, with_removal
from tests.data.verify.brute_phases import brute_verdict
from tests.data.verify.random_staircases import random_staircase

ROOT = Path(__file__).resolve().parent.parent
SAMPLES = ROOT / "samples" / "structpaths"
HAZARDS = ROOT / "tests" / "data" / "staircases"

# Fig. 1G: a 2x2 tower of 5 on a strip of height 1, a two-lane staircase of 12 blocks
FIG1G_P = [[1, 1, 1, 1, 5, 5], [1, 1, 1, 1, 5, 5]]
FIG1G_T = [[0, 1, 2, 3, 0, 0], [0, 1, 2, 3, 0, 0]]
FIG1G_PATH = [(0, 0), (1, 0), (2, 0), (3, 0), (4, 0), (5, 0), (5, 1), (4, 1), (3, 1), (2, 1),
              (1, 1), (0, 1)]
FIG1G_ROUTE = [(0, 0), (1, 0), (2, 0), (3, 0), (3, 1), (2, 1), (1, 1), (0, 1)]


def fig1g(handover: str = "barrier") -> dict[str, Any]:
    doc = document_for(FIG1G_P, list(itertools.pairwise(FIG1G_PATH)),
                       kind="path", path=FIG1G_PATH, temporary=FIG1G_T, name="fig1g")
    return with_removal(doc, [FIG1G_ROUTE], [(3, 0)], handover)


def codes(report: Any) -> list[str]:
    return [v.code for v in report.violations]


def test_fig1g_is_safe_with_the_barrier_for_one_to_three_robots() -> None:
    report = verify(None, fig1g(), exhaustive=True, robots=3)
    assert report.is_safe, codes(report)
    assert report.removal is not None
    assert set(report.removal["states"]) == {"1", "2", "3"}


def test_the_papers_hand_over_strands_a_builder_on_fig1g() -> None:
    static = verify(None, fig1g("paper"))
    assert codes(static) == ["E619"]
    assert static.violations[0].sites == [(4, 1), (3, 1)]
    report = verify(None, fig1g("paper"), exhaustive=True, robots=3)
    explored = [v for v in report.violations if v.events is not None]
    assert [v.code for v in explored] == ["E619"]
    assert explored[0].message.startswith("with 2 robots")
    events = explored[0].events or []
    # the witness ends with a remover taking the top of the tower's way down, (3,1)
    assert "takes the top block of (3,1)" in events[-1]
    assert report.removal is not None and report.removal["states"]["1"] > 0


def test_the_literal_rule_takes_a_permanent_block() -> None:
    report = verify(None, fig1g("literal"), exhaustive=True, robots=1)
    assert "E621" in codes(report)


def test_a_branching_build_with_a_staircase_switches_too_early() -> None:
    # the hazard of the issue: a robot reaches an exit down a finished branch holding a block
    stem = HAZARDS / "branch_handover_unsafe"
    doc = json.loads((stem.with_suffix(".structpath.json")).read_text(encoding="utf-8"))
    static = verify(None, doc)
    assert codes(static) == ["E618"]
    explored = verify(None, doc, exhaustive=True, robots=2)
    assert [v.code for v in explored.violations if v.events is not None] == ["E618"]


@pytest.mark.parametrize(("folder", "name", "expected"), [
    (SAMPLES, "tower_with_stairs", []),
    (SAMPLES, "tower_handover_paper_unsafe", ["E619"]),
    (HAZARDS, "stairs_unremovable", ["E616", "E616", "E617"]),
])
def test_removal_samples(folder: Path, name: str, expected: list[str]) -> None:
    doc = json.loads((folder / f"{name}.structpath.json").read_text(encoding="utf-8"))
    assert codes(verify(None, doc)) == expected


def test_rules_name_the_site_and_the_rule() -> None:
    beside = {(0, 0), (2, 0), (0, 1), (2, 1)}
    # R0: a temporary block left off the path
    found = removal_violations([[1, 1, 1]], [[0, 1, 1]], [[(0, 0), (1, 0)]], beside)
    assert [v.code for v in found] == ["E614"] and found[0].sites == [(2, 0)]
    # R1: the path ends at height 2
    found = removal_violations([[1, 1, 1]], [[0, 1, 0]], [[(0, 0), (1, 0)]], beside)
    assert [v.code for v in found] == ["E615"] and found[0].sites == [(1, 0)]
    # R3: the last temporary block of (1,0) would have to come down onto a higher permanent site
    found = removal_violations([[0, 0, 1]], [[1, 1, 0]], [[(0, 0), (1, 0), (2, 0)]], beside)
    assert [v.code for v in found] == ["E617"] and found[0].sites == [(1, 0)]


def test_static_rules_and_both_explorers_agree_on_random_staircases() -> None:
    rng = random.Random(20261217)
    seen = {"safe": 0, "unsafe": 0}
    tried = 0
    while tried < 45:
        case = random_staircase(rng, rng.choice([3, 4]))
        if case is None:
            continue
        doc = case.document()
        report = verify(None, doc)
        if any(v.code < "E614" for v in report.violations) or "E614" in codes(report):
            continue  # an invalid build or a path that is not one: nothing to explore
        tried += 1
        parsed = parse_document(doc)
        model = PhaseModel.from_parsed(parsed)
        sites = parsed.structure.sites
        full = [parsed.structure.height(s) for s in sites]
        perm = [int(parsed.structure.heights[y, x]) for x, y in sites]
        for k in (1, 2):
            explored = explore_phases(model, robots=k)
            brute = brute_verdict(sites, full, perm, parsed.edges, parsed.entry, case.route,
                                  case.leaves, k)
            assert (not explored.violations) == (brute == "safe"), (case, k, brute)
            assert (not explored.violations) == report.is_safe, (case, k, codes(report))
        seen["safe" if report.is_safe else "unsafe"] += 1
    assert seen["safe"] >= 5 and seen["unsafe"] >= 5, seen


@pytest.mark.slow
@pytest.mark.parametrize("handover", ["barrier", "paper"])
def test_explorers_agree_on_many_random_staircases(handover: str) -> None:
    rng = random.Random(7)
    for _ in range(400):
        case = random_staircase(rng, rng.choice([3, 4]))
        if case is None:
            continue
        doc = case.document(handover)
        report = verify(None, doc)
        if any(v.code <= "E614" for v in report.violations if v.code != "E619"):
            continue
        parsed = parse_document(doc)
        model = PhaseModel.from_parsed(parsed)
        sites = parsed.structure.sites
        full = [parsed.structure.height(s) for s in sites]
        perm = [int(parsed.structure.heights[y, x]) for x, y in sites]
        for k in (1, 2, 3):
            explored = explore_phases(model, robots=k, protocol=handover)
            brute = brute_verdict(sites, full, perm, parsed.edges, parsed.entry, case.route,
                                  case.leaves, k, handover == "barrier")
            assert (not explored.violations) == (brute == "safe"), (case, k, brute)


def test_removal_needs_format_1_1_and_is_located(tmp_path: Path) -> None:
    from termesc.errors import InputError
    from termesc.verify import load_document
    from termesc.verify.document import placed_in_file

    doc = fig1g()
    doc["format_version"] = "1.0"
    with pytest.raises(InputError) as info:
        parse_document(doc)
    assert info.value.code == "E402"
    doc = fig1g()
    doc["removal"]["paths"][0]["entry"] = [1, 0]
    path = tmp_path / "bad.structpath.json"
    path.write_text(json.dumps(doc, indent=2), encoding="utf-8")
    with pytest.raises(InputError) as info:
        parse_document(load_document(path), path=str(path))
    err = placed_in_file(info.value, path)
    assert err.code == "E403"
    assert err.details["pointer"] == "/removal/paths/0/entry"
    assert err.location.line is not None
    doc = fig1g()
    doc["removal"]["paths"][0]["leaves_from"] = [5, 0]
    with pytest.raises(InputError) as info:
        parse_document(doc)
    assert info.value.details["pointer"] == "/removal/paths/0/leaves_from"


def test_a_long_removal_path_is_checked_by_the_fast_path() -> None:
    from termesc.errors import InputError
    from termesc.verify.document import FULL_SCHEMA_MAX_ITEMS

    n = FULL_SCHEMA_MAX_ITEMS + 10
    rows = [[1] * n]
    line = [(x, 0) for x in range(n)]
    doc = with_removal(document_for(rows, list(itertools.pairwise(line)), kind="path",
                                    path=line), [line], [None])
    parse_document(doc)  # valid
    late = n - 5  # beyond what the schema check cuts big arrays to for jsonschema's message
    doc["removal"]["paths"][0]["path"][late] = [3, -1]
    with pytest.raises(InputError) as info:
        parse_document(doc)
    assert info.value.code == "E402"
    assert info.value.details["pointer"] == f"/removal/paths/0/path/{late}/1"
