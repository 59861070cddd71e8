"""The simulator's build, hand-over and removal (Alg. 1 then Alg. 2) on format 1.1 documents."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from termesc.simulate import simulate
from tests.test_verify_removal import fig1g

HAZARDS = Path(__file__).resolve().parent / "data" / "staircases"


@pytest.mark.parametrize(("robots", "cache"), [(1, 10), (3, 1), (10, 10), (10, 30), (25, 5)])
def test_fig1g_comes_down_to_the_permanent_target(robots: int, cache: int) -> None:
    report = simulate(fig1g(), robots=robots, cache_distance_steps=cache, seed=3)
    assert report.is_clean, report.summary()
    removal = report.removal
    assert removal is not None
    assert removal["ends_at_permanent_target"]
    assert removal["robots_retired"] == robots
    assert removal["premature_switches"] == 0
    assert removal["blocks_removed"] == removal["temporary_blocks"] == 12
    assert removal["build_steps"] + removal["removal_steps"] == removal["total_steps"]
    assert report.completion_time_steps == removal["total_steps"]


def test_the_papers_hand_over_strands_a_robot_in_the_simulator_too() -> None:
    report = simulate(fig1g("paper"), robots=10, cache_distance_steps=10, seed=0)
    assert not report.is_finished
    assert "strand" in {v.kind for v in report.violations}
    assert report.removal is not None and report.removal["robots_stranded"] >= 1


def test_a_branching_build_shows_its_premature_switches() -> None:
    doc = json.loads((HAZARDS / "branch_handover_unsafe.structpath.json").read_text("utf-8"))
    seen = 0
    for seed in range(4):
        report = simulate(doc, robots=3, seed=seed)
        assert report.removal is not None
        seen += report.removal["premature_switches"]
        if report.removal["premature_switches"]:
            assert not report.is_clean
    assert seen > 0


def test_removal_reports_are_reproducible_and_in_the_json() -> None:
    a = simulate(fig1g(), robots=5, seed=9)
    b = simulate(fig1g(), robots=5, seed=9)
    assert a.dumps() == b.dumps()
    doc = json.loads(a.dumps())
    assert doc["removal"]["handover"] == "barrier"
    assert "removal" in a.summary() or "hand-over" in a.summary()


def test_frames_show_the_staircase_coming_down() -> None:
    report = simulate(fig1g(), robots=4, seed=1, frame_every=5)
    blocks = [int(f.heights.sum()) for f in report.frames]
    assert max(blocks) == 40  # 28 permanent + 12 temporary at the top of the build
    assert blocks[-1] == 28
