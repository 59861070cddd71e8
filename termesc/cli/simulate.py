"""``termesc simulate``: K robots build a structure from a structpath file.

Without ``--json`` a human summary goes to stdout; with ``--json`` the JSON report alone goes to
stdout. Progress goes to stderr, and only when stderr is a terminal.
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import TYPE_CHECKING, Any, NamedTuple

import click

from termesc.cli import common_options, note, report_errors, robots_option
from termesc.cli.info import shown_output
from termesc.cli.plans import DROP_STEEP
from termesc.cli.streams import (
    check_output,
    is_stdio,
    one_stdout,
    refuse_binary_on_terminal,
    shown,
    write_output,
)
from termesc.errors import (
    EXIT_GAVE_UP,
    EXIT_OK,
    EXIT_REJECTED,
    InputError,
    UsageError,
)
from termesc.wording import is_digits

if TYPE_CHECKING:
    from termesc.simulate import Failure, SimulationReport

#: More robots than this would only fill memory (each is simulated): a typo, not a study.
MAX_ROBOTS = 1_000_000


def exit_code(report: SimulationReport) -> int:
    """0 built cleanly, 1 a violation or deadlock was seen, 4 the steps ran out first."""
    from termesc.simulate.report import STEP_LIMIT

    if report.violations_total:
        return EXIT_REJECTED
    if report.is_finished:
        return EXIT_OK
    return EXIT_GAVE_UP if report.stop_reason == STEP_LIMIT else EXIT_REJECTED


class _Plan(NamedTuple):
    """What the command line says about hand-overs and failures."""

    handover: str | None
    failures: tuple[Failure, ...]


def _failures(ctx: click.Context, param: click.Parameter, values: tuple[str, ...]
              ) -> tuple[tuple[int, int], ...]:
    """``--fail ROBOT@STEP`` values as (robot, step) pairs."""
    out: list[tuple[int, int]] = []
    for value in values:
        robot, at, step = value.partition("@")
        if not (at and is_digits(robot.strip()) and is_digits(step.strip())):
            raise click.BadParameter(f"{value!r} is not ROBOT@STEP (e.g. 3@500)", ctx, param)
        out.append((int(robot), int(step)))
    return tuple(out)


@click.command()
@click.argument("structpath", type=click.Path(allow_dash=True, path_type=str))
@robots_option(f"Number of robots (at most {MAX_ROBOTS:,}).", highest=MAX_ROBOTS)
@click.option("--cache-distance", "-L", "cache_distance", type=click.IntRange(min=1),
              default=10, show_default=True,
              help="Steps for the round trip to the block cache.")
@click.option("--seed", type=click.IntRange(min=0), default=0, show_default=True,
              help="Seed of the random choices at splits.")
@click.option("--max-steps", type=click.IntRange(min=0), default=None,
              help="Stop after this many steps (exit 4). Default: a generous multiple of what "
                   "one robot needs.")
@click.option("--report", "report_path",
              type=click.Path(allow_dash=True, path_type=str), default=None,
              help="Also write the JSON report to this file (- for stdout).")
@click.option("--json", "as_json", is_flag=True, help="The JSON report alone on stdout.")
@click.option("--animate", "animate_path",
              type=click.Path(allow_dash=True, path_type=str), default=None,
              help="Write an animation of the run: .gif, .webp, or .mp4/.webm where ffmpeg "
                   "is installed (- for a GIF on stdout), or .html: the 3D viewer with the "
                   "run to replay.")
@click.option("--record", "record_path",
              type=click.Path(dir_okay=False, allow_dash=True, path_type=str), default=None,
              help="Write the run as a recording (JSON: the heights' changes and the robots, "
                   "frame by frame) for `termesc render PLAN -o PLAN.html --replay FILE`.")
@click.option("--animate-px", "animate_px", type=click.IntRange(min=16, max=8192),
              default=None, help="Longer side of the animation's grid in pixels (default: "
                                 "about 480; 1200 or more for a talk).")
@click.option("--frame-every", type=click.IntRange(min=1), default=None,
              help="Steps between the frames of --animate and --record (default: about 300 "
                   "frames in all).")
@click.option("--controller", type=click.Choice(["built-in", "reference"]), default="built-in",
              show_default=True,
              help="Who decides the robots' moves: the simulator's own rules, or the "
                   "reference robot's program reading only the plan's robot table and what "
                   "each robot senses (Python, slower; the same runs).")
@DROP_STEEP
@click.option("--handover", type=click.Choice(["barrier", "sensed"]), default=None,
              help="Run a staged structpath or a removal plan under this hand-over instead of "
                   "the document's (a barrier plan run sensed sweeps after every stage).")
@click.option("--fail", "fail", multiple=True, metavar="ROBOT@STEP", callback=_failures,
              help="Robot ROBOT (numbered from 1) stops at step STEP; repeatable.")
@click.option("--fail-mode", type=click.Choice(["off", "stay"]), default=None,
              help="A failed robot is taken off with what it carries (off, the default) or "
                   "stays where it stopped, blocking its cell (stay).")
@common_options
@report_errors
def simulate(structpath: str, robots: int, cache_distance: int, seed: int,
             max_steps: int | None, report_path: str | None, as_json: bool,
             animate_path: str | None, record_path: str | None, animate_px: int | None,
             frame_every: int | None, controller: str, drop_steep: bool,
             handover: str | None, fail: tuple[tuple[int, int], ...],
             fail_mode: str | None) -> None:
    """Simulate ROBOTS robots building the structure of STRUCTPATH by the robot rule.

    STRUCTPATH is a structpath's JSON or a plan graph (.pkl, the TERMES group's pickled
    networkx.DiGraph, read without unpickling). It may be - to read standard input;
    --report -, --animate - and --record - write standard output (the summary then goes to
    stderr).

    Staged structpaths and removal plans run as one plan: every robot keeps the stage it
    believes is current and switches by the document's hand-over (the sensed rule of the
    documentation page "The sensed hand-over", or the barrier), or by --handover. --fail
    makes robots stop (a plan run also for a plain structpath); the run then finishes or says
    why it stalled.

    Exit codes: 0 finished with no violation, 1 a violation, deadlock or stall was seen (robots
    that waited a long time are reported but do not fail a finished run), 3 the file cannot be
    used or an output cannot be written (checked before the run; with --json the error is also
    printed on stdout as {"error": {...}}), 4 --max-steps ran out first.

    \b
    Examples:
      termesc simulate fig1c.structpath.json --robots 5 --seed 1
      termesc simulate wall.structpath.json -k 20 --report run.json --animate run.gif
      termesc simulate plan.pkl -k 4 --controller reference
      termesc simulate wall.structpath.json -k 5 --animate wall.html
      termesc simulate wall.structpath.json -k 5 --record run.json
      termesc simulate staged.structpath.json -k 10 --handover barrier
      termesc simulate staged.structpath.json -k 10 --fail 3@500 --fail-mode stay
    """
    from termesc.cli.info import json_errors
    from termesc.cli.plans import read_plan
    from termesc.simulate import check_failures

    if fail_mode is not None and not fail:
        raise UsageError("E503", "--fail-mode only makes sense with --fail")
    failures = check_failures(fail, fail_mode or "off", robots)

    if frame_every is not None and animate_path is None and record_path is None:
        raise UsageError("E503", "--frame-every only makes sense with --animate or --record")
    if animate_px is not None and animate_path is None:
        raise UsageError("E503", "--animate-px only makes sense with --animate")
    animation_fmt = None
    with json_errors(as_json):
        to_stdout = one_stdout(json="-" if as_json else None, report=report_path,
                               animate=animate_path, record=record_path)
        check_output(report_path, "report")
        check_output(animate_path, "animation")
        check_output(record_path, "recording")
        if animate_path is not None:
            animation_fmt = _animation_format(animate_path, animate_px)
        plan = read_plan(structpath, "STRUCTPATH", drop_steep=drop_steep)
        structpath = shown(structpath)
        document = plan.document
        wants_frames = animate_path is not None or record_path is not None
        report = _run(document, structpath, robots, cache_distance, seed, max_steps,
                      wants_frames, frame_every, plan.text, controller,
                      _Plan(handover, failures))
        if report_path is not None:
            write_output(report_path, report.dumps().encode("utf-8"))
        if record_path is not None:
            from termesc.simulate.recording import dumps_recording, recording

            write_output(record_path, dumps_recording(recording(report, document))
                         .encode("utf-8"))
            if not as_json:
                note(f"recording: {shown_output(record_path)} ({len(report.frames)} frames)")
        if animate_path is not None and animation_fmt == "html":
            from termesc.render.html import viewer_html
            from termesc.simulate.recording import recording

            write_output(animate_path, viewer_html(document, recording(report, document)))
            if not as_json:
                note(f"viewer: {shown_output(animate_path)} ({len(report.frames)} frames)")
        elif animate_path is not None and animation_fmt is not None:
            from termesc.render.animate import animation_bytes
            from termesc.simulate.recording import TARGET_FRAMES

            stage_steps = [int(e["steps"]) for e in report.stages["each"]] \
                if report.stages is not None else None
            movie, written = animation_bytes(report.frames, document, animation_fmt,
                                             size_px=animate_px, robot_count=robots,
                                             max_frames=None if frame_every else TARGET_FRAMES,
                                             stage_steps=stage_steps)
            write_output(animate_path, movie)
            if not as_json:
                note(f"animation: {shown_output(animate_path)} ({written} frames)")
    if as_json:
        click.echo(report.dumps(), nl=False)
    else:
        rate = report.robot_steps / report.wall_time_s if report.wall_time_s > 0 else 0.0
        k = len(report.robots)
        click.echo(report.summary(), err=to_stdout is not None)
        note(f"simulated {report.steps_run:,} steps x {k} robot{'s' * (k != 1)} in "
             f"{report.wall_time_s:.3f} s ({rate:,.0f} robot-steps/s)",
             err=to_stdout is not None)
    sys.exit(exit_code(report))


def _animation_format(animate_path: str, animate_px: int | None) -> str:
    """The format of ``--animate`` (E006 for one termesc cannot write), checked before the
    run; html is the 3D viewer, which has no pixel size."""
    from termesc.render.animate import animation_format

    if not is_stdio(animate_path) and Path(animate_path).suffix.lower() == ".html":
        if animate_px is not None:
            raise UsageError("E503", "--animate-px sets the size of a GIF or video: the .html "
                             "viewer is zoomed in the browser")
        return "html"
    refuse_binary_on_terminal(animate_path, "an animation")
    return "gif" if is_stdio(animate_path) else animation_format(animate_path)


def _run(document: dict[str, Any], structpath: str, robots: int, cache_distance: int,
         seed: int, max_steps: int | None, wants_frames: bool,
         frame_every: int | None, text: str | None, controller: str,
         plan: _Plan) -> SimulationReport:
    """The run, with frames when an animation or a recording wants them. Without
    --frame-every, a first run without frames measures the run's length: the second, with
    frames, is the same run (the same seed), taken in about 300 frames (as
    :func:`termesc.simulate.recording.record_run` does)."""
    from termesc.simulate import build_world, simulate_world
    from termesc.simulate.recording import frame_every_for
    from termesc.verify.document import parse_document

    staged = document.get("kind") == "stages"
    progress = None
    if sys.stderr.isatty():
        what = "blocks placed and removed" if staged else "blocks placed"

        def progress(done: int, total: int) -> None:
            click.echo(f"\r{what} {done}/{total}", nl=False, err=True)
    try:
        program = None
        if controller == "reference":
            from termesc.simulate.reference import reference_program

            rule = plan.handover or (document.get("removal") or {}).get("handover")
            if staged or plan.failures or rule == "sensed":
                raise UsageError("E503", "--controller reference runs plain structpaths and "
                                 "staircases under the barrier: a staged plan, the sensed "
                                 "hand-over and --fail are run by the built-in robots (or "
                                 "compile with --handover barrier)")
            program = reference_program(document, structpath)
        if staged:
            from termesc.simulate import simulate_plan
            from termesc.simulate.plan_world import plan_of_stages

            staged_plan = plan_of_stages(document)

            def once(every: int | None) -> SimulationReport:
                return simulate_plan(staged_plan, robots=robots,
                                     cache_distance_steps=cache_distance, seed=seed,
                                     max_steps=max_steps, frame_every=every,
                                     progress=progress, handover=plan.handover,
                                     failures=plan.failures)
        else:
            # read_plan has just checked this document against the schema: parse it once
            world = build_world(document, parse_document(document, schema_checked=True))

            def once(every: int | None) -> SimulationReport:
                return simulate_world(world, robots=robots, cache_distance_steps=cache_distance,
                                      seed=seed, max_steps=max_steps, frame_every=every,
                                      progress=progress, program=program,
                                      handover=plan.handover, failures=plan.failures)
        if wants_frames and frame_every is None:
            frame_every = frame_every_for(once(None).steps_run)
        report = once(frame_every if wants_frames else None)
        if progress is not None:
            click.echo("", err=True)
    except InputError as err:
        from termesc.verify.document import placed_in_file

        err.with_path(structpath)
        raise (err if text is None else placed_in_file(err, structpath, text)) from None
    return report


COMMANDS: list[click.Command] = [simulate]
