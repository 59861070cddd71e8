"""``termesc simulate``: K robots build a structure from a structpath file.

Without ``--json`` a human summary goes to stdout; with ``--json`` the JSON report alone goes to
stdout. Progress goes to stderr, and only when stderr is a terminal.
"""

from __future__ import annotations

import json
import os
import sys
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any

import click

from termesc.cli import report_errors
from termesc.errors import (
    EXIT_GAVE_UP,
    EXIT_OK,
    EXIT_REJECTED,
    InputError,
    UsageError,
)
from termesc.fileio import atomic_write_text

if TYPE_CHECKING:
    from termesc.simulate import SimulationReport

#: More robots than this would only fill memory (each is simulated): a typo, not a study.
MAX_ROBOTS = 1_000_000
#: Frames an animation aims for when ``--frame-every`` is not given.
TARGET_FRAMES = 300


def read_document(path: str) -> dict[str, Any]:
    """Read and schema-check a structpath file (the verifier's reader when it is there)."""
    try:
        from termesc.verify import load_document
    except ImportError:
        pass
    else:
        return load_document(path)
    try:
        text = Path(path).read_text(encoding="utf-8")
    except FileNotFoundError as exc:
        raise InputError("E001", "structpath file not found", path=path) from exc
    except UnicodeDecodeError as exc:
        raise InputError("E004", f"not UTF-8 text (byte {exc.start})", path=path) from exc
    except OSError as exc:
        raise InputError("E002", f"cannot read structpath file: {exc.strerror or exc}",
                         path=path) from exc
    try:
        document = json.loads(text)
    except json.JSONDecodeError as exc:
        raise InputError("E401", f"not valid JSON: {exc.msg}", path=path, line=exc.lineno,
                         col=exc.colno) from exc
    if not isinstance(document, dict):
        raise InputError("E402", "the document must be a JSON object", path=path)
    return document


def check_output_folder(path: str) -> None:
    """E005 now, rather than after a long run, when ``path`` cannot be written."""
    folder = Path(path).parent
    if not folder.is_dir():
        raise InputError("E005", f"cannot write here: the folder {str(folder)!r} does not "
                         "exist", path=path)
    if not os.access(folder, os.W_OK | os.X_OK):
        raise InputError("E005", f"cannot write here: the folder {str(folder)!r} is not "
                         "writable", path=path)


def exit_code(report: SimulationReport) -> int:
    """0 built cleanly, 1 a violation or deadlock was seen, 4 the steps ran out first."""
    from termesc.simulate.report import STEP_LIMIT

    if report.violations_total:
        return EXIT_REJECTED
    if report.is_finished:
        return EXIT_OK
    return EXIT_GAVE_UP if report.stop_reason == STEP_LIMIT else EXIT_REJECTED


def _auto_frame_every(document: dict[str, Any], robots: int, cache_distance: int) -> int:
    from termesc.simulate import build_world
    from termesc.simulate.engine import default_step_limit

    world = build_world(document)
    # One robot alone needs about a quarter of the default limit; K robots share the work.
    estimate = default_step_limit(world, robots, cache_distance) // (4 * robots)
    return max(1, estimate // TARGET_FRAMES)


@click.command()
@click.argument("structpath", type=click.Path(dir_okay=False, path_type=str))
@click.option("--robots", "-k", type=click.IntRange(min=1, max=MAX_ROBOTS), default=1,
              show_default=True, help=f"Number of robots (at most {MAX_ROBOTS:,}).")
@click.option("--cache-distance", "-L", "cache_distance", type=click.IntRange(min=1),
              default=10, show_default=True,
              help="Steps for the round trip to the block cache.")
@click.option("--seed", type=click.IntRange(min=0), default=0, show_default=True,
              help="Seed of the random choices at splits.")
@click.option("--max-steps", type=click.IntRange(min=0), default=None,
              help="Stop after this many steps (exit 4). Default: a generous multiple of what "
                   "one robot needs.")
@click.option("--report", "report_path", type=click.Path(dir_okay=False, path_type=str),
              default=None, help="Also write the JSON report to this file.")
@click.option("--json", "as_json", is_flag=True, help="The JSON report alone on stdout.")
@click.option("--animate", "animate_path", type=click.Path(dir_okay=False, path_type=str),
              default=None, help="Write an animated GIF of the run.")
@click.option("--frame-every", type=click.IntRange(min=1), default=None,
              help="Steps between animation frames (default: about 300 frames in all).")
@report_errors
def simulate(structpath: str, robots: int, cache_distance: int, seed: int,
             max_steps: int | None, report_path: str | None, as_json: bool,
             animate_path: str | None, frame_every: int | None) -> None:
    """Simulate ROBOTS robots building the structure of STRUCTPATH by the robot rule.

    Exit codes: 0 finished with no violation, 1 a violation or deadlock was seen (robots that
    waited a long time are reported but do not fail a finished run), 3 the file cannot be used
    or an output cannot be written (checked before the run; with --json the error is also
    printed on stdout as {"error": {...}}), 4 --max-steps ran out first.
    """
    from termesc.cli.info import json_errors

    if frame_every is not None and animate_path is None:
        raise UsageError("E503", "--frame-every only makes sense with --animate")
    write_gif: Callable[..., int] | None = None
    if animate_path is not None:
        try:
            from termesc.render import animate
        except ImportError as exc:
            raise UsageError("E503", "--animate needs termesc.render.animate, which this "
                             "installation does not have") from exc
        write_gif = animate.write_gif
    with json_errors(as_json):
        for output in (report_path, animate_path):
            if output is not None:
                check_output_folder(output)
        document = read_document(structpath)
        report = _run(document, structpath, robots, cache_distance, seed, max_steps,
                      animate_path, frame_every)
        if report_path is not None:
            atomic_write_text(report_path, report.dumps())
        if animate_path is not None and write_gif is not None:
            written = write_gif(report.frames, document, animate_path)
            if not as_json:
                click.echo(f"animation: {animate_path} ({written} frames)", err=True)
    if as_json:
        click.echo(report.dumps(), nl=False)
    else:
        click.echo(report.summary())
        rate = report.robot_steps / report.wall_time_s if report.wall_time_s > 0 else 0.0
        k = len(report.robots)
        click.echo(f"simulated {report.steps_run} steps x {k} robot{'s' * (k != 1)} in "
                   f"{report.wall_time_s:.2f} s ({rate:,.0f} robot-steps/s)")
    sys.exit(exit_code(report))


def _run(document: dict[str, Any], structpath: str, robots: int, cache_distance: int,
         seed: int, max_steps: int | None, animate_path: str | None,
         frame_every: int | None) -> SimulationReport:
    from termesc.simulate import simulate as run_simulation

    try:
        if animate_path is not None and frame_every is None:
            frame_every = _auto_frame_every(document, robots, cache_distance)
        progress = None
        if sys.stderr.isatty():
            def progress(done: int, total: int) -> None:
                click.echo(f"\rblocks placed {done}/{total}", nl=False, err=True)
        report = run_simulation(document, robots=robots, cache_distance_steps=cache_distance,
                                seed=seed, max_steps=max_steps,
                                frame_every=frame_every if animate_path else None,
                                progress=progress)
        if progress is not None:
            click.echo("", err=True)
    except InputError as err:
        from termesc.verify.document import placed_in_file

        raise placed_in_file(err.with_path(structpath), structpath) from None
    return report


COMMANDS: list[click.Command] = [simulate]
