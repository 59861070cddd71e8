"""The sensed hand-over explored with explicit robots (docs/handover.md): a build and its
removal (format 1.1 with removal.handover "sensed"), and pairs of consecutive stages of a
staged plan, cross-checked against an independent brute-force explorer; the static rules C3
and C4 shown by the explorer, and plans the static rules accept found safe."""

from __future__ import annotations

import copy
import json
import random
from collections.abc import Callable
from typing import Any

import pytest

from termesc.errors import InputError
from termesc.structure import Structure
from termesc.verify import verify
from termesc.verify.document import parse_document
from termesc.verify.phases import PhaseModel, explore_phases
from termesc.verify.stage_pairs import PAIR_SITES, explore_pair
from termesc.verify.stages import parse_stage_plan
from tests.data.verify.brute_sensed import brute_sensed_verdict, stages_of_staircase
from tests.data.verify.random_stage_pairs import (
    PairCase,
    build_stage,
    random_later_pair,
    random_pair,
)
from tests.data.verify.random_staircases import random_staircase
from tests.test_verify_removal import fig1g


def sensed(document: dict[str, Any]) -> dict[str, Any]:
    """A format 1.1 document with a removal plan, under the sensed hand-over (format 1.3)."""
    return {**document, "format_version": "1.3",
            "removal": {**document["removal"], "handover": "sensed"}}


def two_layers(width: int, first: list[tuple[int, int]], second: list[tuple[int, int]],
               top: dict[tuple[int, int], int]) -> PairCase:
    """A 2-row strip: stage 1 lays every site at 1 along ``first``, stage 2 raises ``top``
    along ``second``; both enter at the marker (0, 0)."""
    ground = {(x, y): int((x, y) == (0, 0)) for y in range(2) for x in range(width)}
    one = dict.fromkeys(ground, 1)
    return PairCase(width, 2, [build_stage(ground, one, first),
                               build_stage(one, {**one, **top}, second)], "immediate")


# stage 1 walks row 1 from right to left, stage 2 from left to right: head-on (C4 fails)
HEAD_ON = two_layers(4, [(0, 0), (1, 0), (2, 0), (3, 0), (3, 1), (2, 1), (1, 1), (0, 1)],
                     [(0, 0), (0, 1), (1, 1), (2, 1), (3, 1)], {(1, 1): 2, (2, 1): 2})
# stage 1 snakes down (2,0) -> (2,1), which stage 2 raises to 3 over 1 (C3 fails)
CLIFF = two_layers(5, [(0, 0), (0, 1), (1, 1), (1, 0), (2, 0), (2, 1), (3, 1), (3, 0), (4, 0),
                       (4, 1)],
                   [(0, 0), (1, 0), (2, 0), (3, 0), (4, 0)], {(1, 0): 2, (2, 0): 3, (3, 0): 2})


def codes(report: Any) -> list[str]:
    return [v.code for v in report.violations]


def explored(report: Any) -> list[Any]:
    return [v for v in report.violations if v.events is not None]


def test_fig1g_is_safe_with_the_sensed_hand_over_for_one_to_three_robots() -> None:
    report = verify(None, sensed(fig1g()), exhaustive=True, robots=3)
    assert report.is_safe, report.violations
    assert report.removal is not None and report.removal["handover"] == "sensed"
    assert set(report.removal["states"]) == {"1", "2", "3"}
    # the paper's hand-over strands a builder there with 2 robots; the sweep does not
    assert codes(verify(None, fig1g("paper"), exhaustive=True, robots=2))[-1] == "E619"


def test_the_sweep_waits_for_the_builders_where_removing_at_once_strands_one() -> None:
    model = PhaseModel.from_parsed(parse_document(sensed(fig1g())))
    at_once = PhaseModel.from_parsed(parse_document(fig1g("paper")))
    assert not explore_phases(model, robots=2, protocol="sensed").violations
    assert explore_phases(at_once, robots=2, protocol="paper").violations[0].code == "E619"


def test_a_head_on_pair_deadlocks_with_two_robots_and_a_sweep_makes_it_safe() -> None:
    static = verify(None, HEAD_ON.document())
    assert codes(static) == ["E652"]
    report = verify(None, HEAD_ON.document(), exhaustive=True)
    [found] = explored(report)
    assert found.code == "E660" and "with 2 robots" in found.message
    assert sorted(found.sites) == [(0, 1), (1, 1)]  # the two robots face each other there
    events = found.events or []
    assert "stage 1 is complete; it goes on to stage 2" in " ".join(events)
    assert events[-1].endswith("a builder of stage 2 with a block walks (0,0) -> (0,1)")
    swept = verify(None, HEAD_ON.document("sweep"), exhaustive=True)
    assert swept.is_safe, swept.violations
    assert swept.stages is not None
    [pair] = swept.stages["pairs"]
    assert pair["explored"] == "yes" and set(pair["states"]) == {"1", "2", "3"}


def test_a_route_a_later_stage_makes_unwalkable_strands_a_robot() -> None:
    static = verify(None, CLIFF.document())
    assert set(codes(static)) == {"E651"}
    report = verify(None, CLIFF.document(), exhaustive=True)
    [found] = explored(report)
    assert found.code == "E619" and "with 2 robots" in found.message
    assert "a robot on (2,0) at height 3 faces a step to (2,1) at 1" in found.message
    swept = verify(None, CLIFF.document("sweep"), exhaustive=True)
    assert swept.is_safe, swept.violations


def test_one_robot_never_meets_another_stage() -> None:
    plan = parse_stage_plan(HEAD_ON.document())
    assert not explore_pair(plan, 0, robots=1).violations
    plan = parse_stage_plan(CLIFF.document())
    assert not explore_pair(plan, 0, robots=1).violations


def test_pairs_over_the_limit_are_named_not_explored() -> None:
    width = PAIR_SITES // 2 + 1
    first = [(x, 0) for x in range(width)] + [(x, 1) for x in range(width - 1, -1, -1)]
    case = two_layers(width, first, [(0, 0), (0, 1), (1, 1), (2, 1)], {(1, 1): 2})
    report = verify(None, case.document("sweep"), exhaustive=True, robots=1)
    assert report.stages is not None
    [pair] = report.stages["pairs"]
    assert pair["explored"] == f"no: {2 * width} sites, over {PAIR_SITES}"
    assert "states" not in pair


def _staircase_cases(rng: random.Random, count: int) -> list[Any]:
    cases = []
    while len(cases) < count:
        case = random_staircase(rng, rng.choice([3, 4]))
        if case is None:
            continue
        doc = sensed(case.document())
        report = verify(None, doc)
        if any(v.code <= "E614" for v in report.violations):
            continue  # an invalid build or a removal path that is not one: nothing to explore
        cases.append((case, doc, report))
    return cases


def _check_staircases(seed: int, count: int, robots: tuple[int, ...]) -> dict[str, int]:
    seen = {"safe": 0, "unsafe": 0}
    for case, doc, report in _staircase_cases(random.Random(seed), count):
        parsed = parse_document(doc)
        model = PhaseModel.from_parsed(parsed)
        sites = parsed.structure.sites
        full = [parsed.structure.height(s) for s in sites]
        perm = [int(parsed.structure.heights[y, x]) for x, y in sites]
        plain = stages_of_staircase(sites, full, perm, parsed.edges, parsed.entry, [case.route])
        for k in robots:
            mine = explore_phases(model, robots=k, protocol="sensed")
            brute = brute_sensed_verdict(sites, plain, "sweep", k)
            assert not mine.budget_exhausted and brute != "budget"
            assert (not mine.violations) == (brute == "safe"), (case, k, brute, mine.violations)
            if report.is_safe:  # the static rules accept it: so must the explorer
                assert not mine.violations, (case, k, mine.violations)
            seen["safe" if not mine.violations else "unsafe"] += 1
    return seen


def test_both_sensed_explorers_agree_on_random_staircases() -> None:
    seen = _check_staircases(20261223, 30, (1, 2))
    assert seen["safe"] >= 10 and seen["unsafe"] >= 5, seen


@pytest.mark.slow
def test_both_sensed_explorers_agree_on_many_random_staircases() -> None:
    seen = _check_staircases(11, 250, (1, 2, 3))
    assert seen["safe"] >= 50, seen


def _check_pairs(seed: int, count: int, robots: tuple[int, ...],
                 draw: Callable[[random.Random], PairCase | None] = random_pair
                 ) -> dict[str, int]:
    """Explorer against brute force on random 2-stage plans; and wherever the static rules
    accept a plan, the explorer must find it safe (else the theorem of docs/handover.md is
    wrong: the failure prints the plan)."""
    rng = random.Random(seed)
    seen = {"static safe": 0, "safe": 0, "unsafe": 0}
    drawn = 0
    while drawn < count:
        case = draw(rng)
        if case is None:
            continue
        drawn += 1
        doc = case.document()
        static_safe = verify(None, doc).is_safe  # every stage's rules and C3/C4
        plan = parse_stage_plan(doc)
        seen["static safe"] += static_safe
        for k in robots:
            mine = explore_pair(plan, case.pair, robots=k)
            brute = brute_sensed_verdict(case.sites, case.pair_stages, case.switch, k)
            assert not mine.budget_exhausted and brute != "budget"
            assert (not mine.violations) == (brute == "safe"), (case, k, brute, mine.violations)
            assert not (static_safe and mine.violations), (
                "COUNTEREXAMPLE to the theorem of docs/handover.md: the static rules accept "
                f"this plan and {k} robots break it: {mine.violations[0].message}\n"
                + json.dumps(doc))
            seen["safe" if not mine.violations else "unsafe"] += 1
    return seen


def test_both_sensed_explorers_agree_on_random_stage_pairs() -> None:
    seen = _check_pairs(20261223, 40, (1, 2))
    assert seen["static safe"] >= 8 and seen["unsafe"] >= 10, seen


def test_both_sensed_explorers_agree_on_removal_and_rebuild_pairs() -> None:
    seen = _check_pairs(20261224, 30, (1, 2), random_later_pair)
    assert seen["safe"] >= 5 and seen["unsafe"] >= 5, seen


@pytest.mark.slow
def test_static_safe_later_pairs_are_safe_for_one_to_three_robots() -> None:
    seen = _check_pairs(6, 300, (1, 2, 3), random_later_pair)
    assert seen["static safe"] >= 10, seen


@pytest.mark.slow
def test_static_safe_pairs_are_safe_for_one_to_three_robots() -> None:
    seen = _check_pairs(5, 600, (1, 2, 3))
    assert seen["static safe"] >= 100, seen


def test_the_command_line_names_the_pairs_and_shows_the_head_on_witness(tmp_path: Any) -> None:
    from click.testing import CliRunner

    from termesc.cli import main

    design = tmp_path / "strip.csv"
    design.write_text("1,1,1,1\n1,2,2,1\n", encoding="utf-8")
    for switch, code in (("immediate", 1), ("sweep", 0)):
        plan = tmp_path / f"{switch}.json"
        plan.write_text(json.dumps(HEAD_ON.document(switch)), encoding="utf-8")
        result = CliRunner().invoke(main, ["verify", str(design), str(plan), "--exhaustive"])
        assert result.exit_code == code, result.output
        assert "1 of 1 pair(s) of consecutive stages explored through their switch" in (
            result.output)
    assert "error[E660] switch-deadlock" not in result.output
    result = CliRunner().invoke(main, ["verify", str(design), str(tmp_path / "immediate.json"),
                                       "--exhaustive", "--json"])
    report = json.loads(result.output)
    assert [v["code"] for v in report["violations"]] == ["E652", "E660"]
    assert report["stages"]["pairs"][0]["states"]["2"] > 0


def test_a_swept_witness_shows_the_pads_and_the_sweeper() -> None:
    # a second stage that lists a site off its route: its robots find it complete with that
    # site still unchanged (E618), after the sweep has set both pads
    second = dict(CLIFF.stages[1])
    second["end"] = {**second["end"], (2, 1): 0}
    broken = PairCase(CLIFF.width, CLIFF.depth, [CLIFF.stages[0], second], "sweep")
    [found] = explore_pair(parse_stage_plan(broken.document()), 0, robots=1).violations
    assert found.code == "E618" and "1 site still differs" in found.message
    text = " ".join(found.events or [])
    assert "stage 1 is complete; it puts its block on pad A and becomes the sweeper" in text
    assert "the sweeper fetches a block, puts it on pad B and goes on to stage 2" in text
    assert text.index("pad A") < text.index("the sweeper climbs onto (0,0)") < text.index(
        "pad B") < text.index("a builder of stage 2")


@pytest.fixture(scope="module")
def staged_document() -> dict[str, Any]:
    from termesc.designs import tower_on_base
    from termesc.plans.staged import dumps_staged
    from termesc.search import compile_structure

    result = compile_structure(Structure(heights=tower_on_base(6, 1)), time_limit_s=30)
    assert result.staged is not None, result.reason
    return json.loads(dumps_staged(result.staged))


def test_a_stage_breaking_its_schema_is_named_at_the_item(staged_document: dict[str, Any]
                                                          ) -> None:
    """Each long array of a stage read item by item, the rest against the schema: a bad item
    anywhere (not only among the first) is named by its pointer."""
    stages = staged_document["stages"]
    k = next(i for i, s in enumerate(stages) if s["kind"] == "path" and len(s["path"]) > 3)
    r = next(i for i, s in enumerate(stages) if s["kind"] == "removal")
    cases = [((k, "path", len(stages[k]["path"]) - 1), [1, -1], f"/stages/{k}/path/"),
             ((k, "edges", len(stages[k]["edges"]) - 1), [[0, 0]], f"/stages/{k}/edges/"),
             ((k, "heights", len(stages[k]["heights"]) - 1), [0, 0, -1],
              f"/stages/{k}/heights/"),
             ((k, "entry", 1), "x", f"/stages/{k}/entry"),
             ((r, "paths", 0), {"path": [[0, 0]], "extra": 1}, f"/stages/{r}/paths/0")]
    for (i, key, j), value, pointer in cases:
        broken = copy.deepcopy(staged_document)
        if key == "entry":
            broken["stages"][i]["entry"] = [broken["stages"][i]["entry"][0], value]
        else:
            broken["stages"][i][key][j] = value
        with pytest.raises(InputError) as caught:
            parse_stage_plan(broken)
        assert caught.value.code == "E402"
        assert f"at {pointer}" in str(caught.value), str(caught.value)
    assert parse_stage_plan(copy.deepcopy(staged_document)) is not None


def test_the_stage_schema_is_inlined_where_no_definition_refers_to_itself() -> None:
    """Each reference of the stage's schema replaced by its definition (the validator then
    looks nothing up); a definition that refers to itself is refused, and the validator keeps
    the references."""
    from termesc.verify.stages import _inlined, _stage_validator

    assert "$ref" not in json.dumps(_stage_validator().schema)
    defs = {"node": {"type": "array", "items": {"$ref": "#/$defs/node"}}}
    with pytest.raises(RecursionError):
        _inlined({"$ref": "#/$defs/node"}, defs, frozenset())
    assert _inlined({"$ref": "#/$defs/leaf", "minItems": 1}, {"leaf": {"type": "array"}},
                    frozenset()) == {"minItems": 1, "allOf": [{"type": "array"}]}
