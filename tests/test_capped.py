"""The plan in capped phases (docs/helped.md, "Capped phases"): a design whose every fill has a
block no robot could attach is first built to a cut with the cells that need help at full
height, the help taken away while their neighbours stand low, and then finished; and the peel
planner counts sites that already stand above a level, as a later phase starts with them."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from termesc.plans.staged import dumps_staged
from termesc.search import compile_structure
from termesc.search.stages import fill as fill_mod
from termesc.search.stages.peel import PeelPlanner
from termesc.simulate import simulate
from termesc.structure import Site, Structure
from tests.test_formats_mesh import MESHES

#: A window of soup.stl (the shared meshes, MIT) round the cell at (2,1), 10 high: its only
#: neighbour within a block stands at 9 for good, and no fill of the whole design can raise a
#: second one, since a block there could not be taken away once the cell's other neighbours
#: stand at 8 and 10. Every fill gave up on it.
WINDOW = [[12, 11, 8, 5, 9],
          [9, 9, 10, 8, 10],
          [0, 9, 5, 7, 0]]
DATA = Path(__file__).parent / "data" / "stages"


def test_every_fill_of_the_window_has_a_block_no_robot_could_attach() -> None:
    g = np.array(WINDOW, dtype=np.int64)
    for shape in ("plateau", "box", "envelope"):
        made = fill_mod.fill(g, shape)
        assert made is not None
        why = fill_mod._unattachable(made.permanent + made.temporary, None, made.offset)
        assert why.startswith("no robot can attach block 10 of the cell at (2,1)"), (shape, why)


def test_the_phases_cut_below_the_cell_and_raise_it_first() -> None:
    g = np.array(WINDOW, dtype=np.int64)
    targets = fill_mod.capped_targets(g)
    assert not isinstance(targets, str), targets
    assert len(targets) == 2 and (targets[-1] == g).all()
    # the cell at full height, everything else cut at 9
    raised = np.minimum(g, 9)
    raised[1, 2] = 10
    assert (targets[0] == raised).all()


def test_the_window_compiles_in_capped_phases_verifies_and_builds() -> None:
    result = compile_structure(Structure(heights=np.array(WINDOW), name="window"),
                               time_limit_s=60, seed=0, workers=1)
    assert result.status == "found" and result.staged is not None, result.reason
    assert result.stats["fill"] == "capped phases" and result.stats["phases"] == 2
    assert result.verification is not None and result.verification["verdict"] == "safe"
    doc = json.loads(dumps_staged(result.staged))
    for robots in (5, 20):
        report = simulate(doc, robots=robots, cache_distance_steps=10, seed=0)
        assert report.is_finished and not report.violations_total, report.summary()
        assert report.stages is not None and report.stages["ends_at_design"]


#: Designs where the capped phases once went wrong: a carving down to the ground took the
#: marker's block away mid-plan (an internal error where the code before gave up), a lowered
#: cap that found no phases ended the planner instead of keeping the phases first found, and
#: caps that did not come down were tried again and again (78 rounds, 10 s).
AWKWARD = [[[3, 0, 3], [0, 3, 1], [3, 0, 3], [0, 1, 3]],
           [[6, 4, 1, 8], [1, 7, 4, 3], [3, 8, 1, 5], [4, 5, 1, 0]],
           [[12, 3, 7, 3, 5], [4, 6, 2, 9, 2], [1, 6, 4, 0, 1], [2, 2, 13, 5, 0]]]


@pytest.mark.parametrize("rows", AWKWARD)
def test_awkward_designs_get_verified_plans_or_reasons(rows: list[list[int]],
                                                       monkeypatch: pytest.MonkeyPatch) -> None:
    calls: list[int] = []
    targets = fill_mod.capped_targets

    def counted(*args: object, **kwargs: object) -> object:
        calls.append(1)
        return targets(*args, **kwargs)  # type: ignore[arg-type]

    monkeypatch.setattr(fill_mod, "capped_targets", counted)
    phases = fill_mod._capped_phases(np.array(rows, dtype=np.int64), float("inf"))
    assert not isinstance(phases, str), phases
    # each round cuts a phase strictly lower than before: at most the design's height a phase
    assert len(calls) <= 1 + max(map(max, rows)) * len(phases[2])
    monkeypatch.undo()
    result = compile_structure(Structure(heights=np.array(rows)), time_limit_s=30, seed=0,
                               workers=1)
    assert result.status in ("found", "gave_up"), result.reason
    if result.status == "found":
        assert result.verification is not None and result.verification["verdict"] == "safe"
        assert result.staged is not None
        report = simulate(json.loads(dumps_staged(result.staged)), robots=5,
                          cache_distance_steps=10, seed=0)
        assert report.is_finished and report.stages is not None
        assert report.stages["ends_at_design"]


def _sandwiched(stages: list, start: np.ndarray, level: int) -> Site | None:
    """The first site a stage raises to ``level`` while both neighbours on one axis stand
    at ``level`` or higher (raising each stage's sites in the order of its path)."""
    h = start.copy()
    depth, width = h.shape

    def high(z: Site) -> bool:
        return 0 <= z[0] < width and 0 <= z[1] < depth and h[z[1], z[0]] >= level

    for stage in stages:
        mine = set(stage.sites)
        for x, y in [c for c in stage.path or [] if c in mine]:
            if (high((x - 1, y)) and high((x + 1, y))) or (high((x, y - 1)) and high((x, y + 1))):
                return (x, y)
            h[y, x] = level
    return None


def test_the_peel_planner_counts_sites_standing_above_the_level() -> None:
    """Planned without them, this level raised (12,31) before (11,31), whose other neighbour
    on that axis, (10,31), already stood at 10: a block pushed between two (the verifier's
    E609 on soup.stl's plan)."""
    case = json.loads((DATA / "peel_standing.json").read_text())
    start = np.array([[int(v) for v in row.split()] for row in case["start"]], dtype=np.int64)
    target = np.array([[int(v) for v in row.split()] for row in case["target"]],
                      dtype=np.int64)
    level, marker = case["level"], tuple(case["marker"])
    assert start[31, 10] == 10 and start[31, 11] == level - 1
    planner = PeelPlanner(start.copy(), target, level, Structure(heights=target).open_perimeter,
                          marker, lambda: False)
    stages = planner.plan()
    assert stages and _sandwiched(stages, start, level) is None
    raised = {c for s in stages for c in s.sites}
    assert raised == {(int(x), int(y)) for y, x in np.argwhere((target >= level)
                                                               & (start == level - 1))}


@pytest.mark.slow
def test_soup_compiles_in_capped_phases() -> None:
    """soup.stl (a noisy bowl, read with --repair): every other planner gives up on it."""
    from termesc.formats import load
    from termesc.formats.options import ReadOptions

    if not MESHES.is_dir():
        pytest.skip("the real meshes are not beside the project")
    structure = load(str(MESHES / "soup.stl"), options=ReadOptions(overhangs="fill",
                                                                   repair=True), parts=True)
    result = compile_structure(structure, time_limit_s=60, seed=0, workers=1)
    assert result.status == "found" and result.stats["fill"] == "capped phases", result.reason
    report = simulate(json.loads(dumps_staged(result.staged)), robots=10,
                      cache_distance_steps=10, seed=0)
    assert report.is_finished and report.stages is not None and report.stages["ends_at_design"]
