"""One run of a whole plan: robots switch stages by the sensed hand-over themselves (or by the
barrier, for comparison), finish exactly at the design, and survive or report failed robots."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import pytest
from click.testing import CliRunner

from termesc.cli import main
from termesc.errors import EXIT_INTERRUPTED
from termesc.robot.handover import Station, Switches, at_marker
from termesc.simulate import SimulationReport, simulate
from termesc.simulate.examples import sensed_document, terraced_plan_document
from termesc.verify import verify

ROOT = Path(__file__).resolve().parent.parent
STAIRS = ROOT / "samples" / "structpaths" / "tower_with_stairs.structpath.json"
L = 10


def _stairs(handover: str = "sensed") -> dict[str, Any]:
    doc = json.loads(STAIRS.read_text(encoding="utf-8"))
    return sensed_document(doc) if handover == "sensed" else doc


@pytest.fixture(scope="module")
def fig1g() -> dict[str, Any]:
    """samples/fig1g.hmap compiled (a format 1.1 staircase plan), rewritten as sensed."""
    from termesc.formats import load
    from termesc.plans.structpath import dumps
    from termesc.search import compile_structure

    result = compile_structure(load(ROOT / "samples" / "fig1g.hmap"))
    assert result.structpath is not None
    return sensed_document(json.loads(dumps(result.structpath)))


PLANS = {
    "immediate": lambda: terraced_plan_document(6, 3),
    "mixed": lambda: terraced_plan_document(6, 3, ["sweep", "immediate"]),
    "sweeps": lambda: terraced_plan_document(5, 4, ["sweep"] * 3),
    "stairs": _stairs,
}


def _run(doc: dict[str, Any], robots: int, seed: int = 0, **options: Any) -> SimulationReport:
    return simulate(doc, robots=robots, cache_distance_steps=L, seed=seed, **options)


def _clean_at_design(report: SimulationReport, robots: int) -> None:
    assert report.is_clean, report.summary()
    st = report.stages
    assert st is not None
    assert st["ends_at_design"] and st["stages_run"] == st["stages"]
    assert st["robots_off"] == robots and st["premature_switches"] == 0
    assert report.blocks_placed == report.blocks_expected


@pytest.mark.parametrize("name", ["immediate", "mixed", "sweeps", "stairs"])
def test_the_hand_made_plans_are_sensed_plans_the_verifier_accepts(name: str) -> None:
    doc = PLANS[name]()
    assert doc["format_version"] == "1.3"
    report = verify(None, doc, exhaustive=name != "stairs")
    assert report.is_safe, [v.message for v in report.violations]


@pytest.mark.parametrize("robots", [1, 3, 10])
@pytest.mark.parametrize("seed", [0, 1, 2])
@pytest.mark.parametrize("name", ["immediate", "mixed", "sweeps", "stairs"])
def test_robots_finish_exactly_at_the_design_every_robot_off(name: str, robots: int,
                                                             seed: int) -> None:
    report = _run(PLANS[name](), robots, seed)
    _clean_at_design(report, robots)
    assert report.robots_numbered_from == 1 and report.robots[0].robot == 1


@pytest.mark.parametrize("robots", [1, 3, 10])
def test_fig1g_sensed_builds_then_removes_its_staircase(fig1g: dict[str, Any],
                                                        robots: int) -> None:
    for seed in (0, 1):
        report = _run(fig1g, robots, seed)
        _clean_at_design(report, robots)
        assert report.removal is not None and report.removal["ends_at_permanent_target"]
        assert report.removal["blocks_removed"] == report.removal["temporary_blocks"] > 0
        assert report.stages is not None
        sweep = report.stages["each"][0]["sweep"]
        assert sweep["steps"] > 0 and report.stages["station"]["pads_set"] == 2


@pytest.mark.parametrize("name", ["immediate", "mixed", "sweeps", "stairs"])
def test_barrier_and_sensed_runs_of_one_plan_both_finish(name: str) -> None:
    doc = PLANS[name]()
    times = {}
    for handover in ("barrier", "sensed"):
        report = _run(doc, 10, handover=handover)
        assert report.is_clean, report.summary()
        times[handover] = report.completion_time_steps
        assert report.stages is not None and report.stages["handover"] == handover
        assert report.stages["ends_at_design"]
    assert all(times.values()), times


def test_a_compiled_staged_plan_runs_sensed_with_entries_found_along_the_ring() -> None:
    """The stage compiler's arch (format 1.2, stages entering away from the marker) rewritten
    with a sweep after every stage: robots walk from the station to each entry, a second lap
    when the entry lies just before the station; with 100 robots on its 46-cell ring that
    jammed for good until robots walked from the station to a door beside the ring."""
    from termesc.plans.staged import dumps_staged
    from termesc.search import compile_structure
    from termesc.search.stages.examples import generated
    from termesc.structure import Structure

    result = compile_structure(Structure(heights=generated("arch", (1, 1))), stages="auto",
                               handover="barrier")
    assert result.staged is not None
    barrier = json.loads(dumps_staged(result.staged))
    sensed = sensed_document(barrier)
    for doc, handover in ((barrier, "barrier"), (sensed, "sensed")):
        for robots in (1, 5, 100):
            report = _run(doc, robots, seed=robots % 100)
            _clean_at_design(report, robots)
            assert report.stages is not None and report.stages["handover"] == handover
            assert report.stages["entries_off_marker"] > 0


def test_each_switch_is_reported_by_robot_step_and_kind() -> None:
    report = _run(terraced_plan_document(6, 3, ["sweep", "immediate"]), 4)
    st = report.stages
    assert st is not None
    events = st["switch_events"]
    assert len(events) == st["switches"] == 2 * 4  # every robot switches twice
    for robot in range(1, 5):
        mine = [e for e in events if e["robot"] == robot]
        assert [(e["from"], e["to"]) for e in mine] == [(1, 2), (2, 3)]
        assert [e["kind"] for e in mine] == ["sweep", "immediate"]
        assert mine[0]["step"] < mine[1]["step"]
    first = st["each"][0]
    assert first["switch_after"] == "sweep" and first["sweep"]["sweeper"] in range(1, 5)
    # nobody enters stage 2 before the sweep is done
    assert min(e["step"] for e in events if e["to"] == 2) >= first["sweep"]["done_step"]


def test_stragglers_meet_the_next_stage_across_immediate_switches_only() -> None:
    seen = 0
    for seed in range(4):
        report = _run(terraced_plan_document(8, 4), 10, seed)
        _clean_at_design(report, 10)
        assert report.stages is not None
        seen += report.stages["stragglers_total"]
        mixed = _run(terraced_plan_document(8, 4, ["sweep"] * 3), 10, seed)
        assert mixed.stages is not None and mixed.stages["stragglers_total"] == 0
    assert seen > 0, "ten robots on one path: some robot of stage k is still on it"


def test_a_robot_taken_off_does_not_stop_an_immediate_switch_plan() -> None:
    doc = terraced_plan_document(6, 3)
    for step in (12, 30, 60, 90, 120):
        report = _run(doc, 10, failures=[(3, step)])
        assert report.is_clean, (step, report.summary())
        assert report.stages is not None and report.stages["robots_off"] == 9
        assert report.stages["robots_failed"][0]["robot"] == 3


def _sweep_of(report: SimulationReport) -> dict[str, Any]:
    assert report.stages is not None
    sweep: dict[str, Any] = report.stages["each"][0]["sweep"]
    return sweep


@pytest.mark.parametrize("mode", ["off", "stay"])
def test_a_failed_sweeper_stalls_and_says_so(mode: str) -> None:
    doc = terraced_plan_document(6, 3, ["sweep", "immediate"])
    sweep = _sweep_of(_run(doc, 10))
    report = _run(doc, 10, failures=[(sweep["sweeper"], sweep["began_step"] + 2)],
                  fail_mode=mode)
    assert not report.is_finished and report.stop_reason == "stalled"
    assert report.stages is not None
    stall = report.stages["stall"]
    assert stall["reason"] == "sweeper_failed"
    assert f"robot {sweep['sweeper']}" in stall["message"] and "for ever" in stall["message"]
    assert report.stages["robots_failed"][0]["was_sweeper"]
    assert _sweep_of(report)["done_step"] is None and _sweep_of(report)["waiting_steps"] > 0
    assert any(v.kind == "stalled" for v in report.violations)


def test_another_robot_failing_during_a_sweep_is_harmless() -> None:
    doc = terraced_plan_document(6, 3, ["sweep", "immediate"])
    sweep = _sweep_of(_run(doc, 10))
    other = 1 if sweep["sweeper"] != 1 else 2
    report = _run(doc, 10, failures=[(other, sweep["began_step"] + 2)])
    assert report.is_clean, report.summary()


def test_a_robot_stopping_on_the_single_path_blocks_it() -> None:
    doc = terraced_plan_document(6, 3)
    # robot 1 is first back at the marker (step L), climbs at L + 1 and walks on
    stay = _run(doc, 10, failures=[(1, L + 3)], fail_mode="stay")
    assert stay.stop_reason == "stalled" and not stay.is_finished
    assert stay.stages is not None and stay.stages["stall"]["reason"] == "blocked_by_failed_robot"
    assert "robot 1 stopped on" in stay.stages["stall"]["message"]
    off = _run(doc, 10, failures=[(1, L + 3)])
    assert off.is_clean


def test_under_the_barrier_a_failed_robot_stalls_the_count() -> None:
    report = _run(terraced_plan_document(6, 3, ["sweep", "immediate"]), 5, handover="barrier",
                  failures=[(2, 30)])
    assert report.stop_reason == "stalled"
    assert report.stages is not None
    assert report.stages["stall"]["reason"] == "barrier_incomplete"


def test_every_robot_failing_stops_with_no_robot_left() -> None:
    report = _run(terraced_plan_document(6, 3), 2, failures=[(1, 20), (2, 25)])
    assert report.stages is not None and report.stages["stall"]["reason"] == "no_robot_left"


def test_a_failure_in_a_plain_structpath_runs_it_as_a_plan(samples_dir: Path) -> None:
    path = samples_dir / "structpaths" / "serpentine.structpath.json"
    doc = json.loads(path.read_text(encoding="utf-8"))
    report = _run(doc, 4, failures=[(2, 40)])
    assert report.is_clean and report.stages is not None
    assert report.stages["handover"] == "none" and report.stages["robots_off"] == 3


def test_the_premature_switch_check_can_fail() -> None:
    """A branching build with a staircase lets a robot reach the exit down a finished branch
    (E618): under the sensed rule that robot takes it for the build's end."""
    path = ROOT / "tests" / "data" / "staircases" / "branch_handover_unsafe.structpath.json"
    doc = sensed_document(json.loads(path.read_text(encoding="utf-8")))
    premature = 0
    for seed in range(6):
        report = _run(doc, 3, seed)
        assert report.stages is not None
        premature += report.stages["premature_switches"]
    assert premature > 0


def test_the_rule_waits_while_a_sweep_is_under_way_and_follows_pad_b() -> None:
    rule = Switches(("sweep", "immediate", "sweep"))  # blocks: stage 1; stages 2-3; stage 4
    pads = Station(rule)
    assert rule.block_of(2) == (1, 2) and rule.sweep_after == (0, None, 1, None)
    assert at_marker(rule, pads, 0, found_complete=False).action == "work"
    pads.set_a(0)
    assert at_marker(rule, pads, 0, found_complete=True).action == "wait"
    pads.set_b(0)
    assert at_marker(rule, pads, 0, found_complete=False) == ("work", 1, None)
    pads.set_a(1)
    # the sweep after stage 3 ends the block of stage 2 too: a robot of stage 2 waits
    assert at_marker(rule, pads, 1, found_complete=False) == ("wait", 1, 1)
    assert at_marker(rule, pads, 0, found_complete=False) == ("wait", 1, 1)
    pads.set_b(1)
    assert at_marker(rule, pads, 0, found_complete=False) == ("work", 3, None)
    with pytest.raises(ValueError):
        Switches(("later",))


def test_robots_away_during_a_sweep_do_not_slip_into_the_swept_block() -> None:
    """Stage 1 and 2 joined by an immediate switch, a sweep after stage 2: a robot whose
    belief is still stage 1 must wait at the station while that sweep is under way (read
    literally, rule 2 would only stop robots of stage 2); with 100 robots one did slip in."""
    doc = terraced_plan_document(12, 6, ["immediate", "sweep", "immediate", "sweep",
                                         "immediate"])
    for seed in range(2):
        report = _run(doc, 100, seed)
        _clean_at_design(report, 100)
        assert report.stages is not None
        for row in report.stages["each"][1:]:
            if report.stages["each"][row["stage"] - 2]["switch_after"] == "sweep":
                assert row["stragglers"] == 0


# -- the command line -------------------------------------------------------------------------

def _cli(*args: str) -> Any:
    return CliRunner().invoke(main, list(args))


def _write(tmp_path: Path, doc: dict[str, Any], name: str = "plan.json") -> str:
    path = tmp_path / name
    path.write_text(json.dumps(doc), encoding="utf-8")
    return str(path)


def test_cli_reports_switches_sweeps_stragglers_and_failures(tmp_path: Path) -> None:
    plan = _write(tmp_path, terraced_plan_document(6, 3, ["sweep", "immediate"]))
    run = _cli("simulate", plan, "-k", "10", "--json")
    assert run.exit_code == 0, run.output
    report = json.loads(run.stdout)
    st = report["stages"]
    assert report["robots_numbered_from"] == 1
    for key in ("switch_events", "sweeps", "stragglers_total", "each", "robots_failed",
                "station", "stall"):
        assert key in st
    assert st["each"][0]["sweep"]["steps"] > 0 and st["each"][1]["switch_after"] == "immediate"
    text = _cli("simulate", plan, "-k", "10", "--fail", "4@30")
    assert text.exit_code == 0, text.output
    assert "sweep" in text.output and "stragglers" in text.output
    assert "robot 4 failed at step 30 (off)" in text.output


def test_cli_fail_and_handover_options_are_checked(tmp_path: Path, samples_dir: Path) -> None:
    plan = _write(tmp_path, terraced_plan_document(6, 3))
    # "²" passes str.isdigit but not int(): it crashed the parser
    for args, words in ((["--fail", "3"], "ROBOT@STEP"), (["--fail", "x@5"], "ROBOT@STEP"),
                        (["--fail", "²@5"], "ROBOT@STEP"), (["--fail", "2@5²"], "ROBOT@STEP"),
                        (["--fail", "11@5"], "E503"), (["--fail", "0@5"], "E503"),
                        (["--fail-mode", "stay"], "--fail-mode only makes sense"),
                        (["--fail", "2@5", "--fail", "2@9"], "twice")):
        run = _cli("simulate", plan, "-k", "10", *args)
        assert run.exit_code == 2, (args, run.output)
        assert words in run.output and "Traceback" not in run.output
    line = str(samples_dir / "structpaths" / "line.structpath.json")
    run = _cli("simulate", line, "--handover", "sensed")
    assert run.exit_code == 2 and "no hand-over" in run.output


def test_cli_stall_exits_1_with_the_reason(tmp_path: Path) -> None:
    plan = _write(tmp_path, terraced_plan_document(6, 3))
    run = _cli("simulate", plan, "-k", "10", "--fail", f"1@{L + 3}", "--fail-mode", "stay")
    assert run.exit_code == 1
    assert "stopped: robot 1 stopped on" in run.output


def test_cli_handover_override_on_a_removal_plan(tmp_path: Path) -> None:
    barrier = _write(tmp_path, _stairs("barrier"), "barrier.json")
    sensed = _write(tmp_path, _stairs("sensed"), "sensed.json")
    as_sensed = json.loads(_cli("simulate", barrier, "-k", "3", "--handover", "sensed",
                                "--json").stdout)
    assert as_sensed["stages"]["handover"] == "sensed" and as_sensed["is_finished"]
    assert as_sensed["stages"]["handover_overridden"]
    as_barrier = json.loads(_cli("simulate", sensed, "-k", "3", "--handover", "barrier",
                                 "--json").stdout)
    assert as_barrier["removal"]["handover"] == "barrier" and as_barrier["is_finished"]
    assert as_barrier["stages"]["handover"] == "barrier"  # timed as the sensed run is
    plain = json.loads(_cli("simulate", barrier, "-k", "3", "--json").stdout)
    assert "stages" not in plain and plain["removal"]["handover"] == "barrier"  # as before


@pytest.mark.skipif(os.name != "posix", reason="signals")
@pytest.mark.parametrize("signum", [signal.SIGTERM, signal.SIGINT])
def test_a_signal_during_a_long_plan_run_gives_exit_130_at_once(tmp_path: Path,
                                                              signum: int) -> None:
    # one robot, 14,000 blocks on 300 sites: about 13 s of step loop on this machine
    plan = _write(tmp_path, terraced_plan_document(150, 60))
    report = tmp_path / "run.json"
    proc = subprocess.Popen([sys.executable, "-m", "termesc", "simulate", plan, "-k", "1",
                             "--report", str(report)], stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE)
    time.sleep(2.5)  # past start-up, inside the step loop
    sent = time.monotonic()
    proc.send_signal(signum)
    _, err = proc.communicate(timeout=60)
    assert time.monotonic() - sent < 5
    assert proc.returncode == EXIT_INTERRUPTED, err
    assert b"Traceback" not in err and err.decode().startswith("termesc: ")
    assert not report.exists()
