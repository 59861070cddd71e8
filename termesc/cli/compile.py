"""CLI command: ``termesc compile``, a structure file in, a verified structpath out.

Exit codes: 0 a structpath was found (and verified), 1 proven impossible (the reason on
stderr), 4 gave up within the time limit (what was tried on stderr), 3 input errors, 2 usage.
"""

from __future__ import annotations

import json
import sys
import threading
import time
from typing import TYPE_CHECKING, Any

import click

from termesc.cli import report_errors
from termesc.cli.reading import reader_options
from termesc.errors import EXIT_GAVE_UP, EXIT_OK, EXIT_REJECTED, UsageError
from termesc.formats.options import ReadOptions

if TYPE_CHECKING:
    from termesc.structure import Site


def parse_site(text: str | None, option: str) -> Site | None:
    """``"3,4"`` -> ``(3, 4)``; a :class:`UsageError` for anything else.

    >>> parse_site("3,4", "--entry")
    (3, 4)
    """
    if text is None:
        return None
    parts = text.replace(" ", "").split(",")
    if len(parts) != 2 or not all(p.lstrip("-").isdigit() for p in parts):
        raise UsageError("E503", f"{option} takes X,Y (two integers), not {text!r}")
    return int(parts[0]), int(parts[1])


class _Progress:
    """A ticking elapsed-time line on stderr while the search runs (only on a terminal)."""

    def __init__(self, enabled: bool, label: str) -> None:
        self.enabled = enabled
        self.label = label
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    def __enter__(self) -> _Progress:
        if self.enabled:
            self._thread = threading.Thread(target=self._tick, daemon=True)
            self._thread.start()
        return self

    def _tick(self) -> None:
        start = time.perf_counter()
        while not self._stop.wait(0.5):
            click.echo(f"\r{self.label}: searching, {time.perf_counter() - start:.1f} s",
                       err=True, nl=False)

    def __exit__(self, *exc: object) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join()
            click.echo("\r\033[K", err=True, nl=False)


@click.command("compile")
@click.argument("file", type=click.Path(dir_okay=False))
@click.option("-o", "--output", "output", type=click.Path(dir_okay=False), default=None,
              help="Write the structpath JSON here (default: stdout).")
@click.option("--mode", type=click.Choice(["auto", "path", "graph"]), default="auto",
              show_default=True, help="A single path, a branching graph, or whichever works.")
@click.option("--solver", default="auto", show_default=True,
              help="Engine: auto, constructive, dfs or cpsat (path mode); auto, constructive or "
                   "cpsat (graph mode).")
@click.option("--time-limit", "time_limit_s", type=float, default=60.0, show_default=True,
              help="Overall time limit in seconds.")
@click.option("--seed", type=int, default=0, show_default=True, help="Random seed.")
@click.option("--entry", "entry_text", default=None, help="Fixed entry site X,Y.")
@click.option("--exit", "exit_text", default=None, help="Fixed exit site X,Y (a single path only).")
@click.option("--workers", type=int, default=1, show_default=True,
              help="CP-SAT worker threads (a path found by several is solved again by one, so "
                   "output stays deterministic).")
@click.option("--staircase", type=click.Choice(["marked", "auto"]), default="marked",
              show_default=True,
              help="Temporary staircases: only the blocks the file marks, or, where it marks "
                   "none and parts are out of reach, place the fewest that make it buildable "
                   "and removable (the grid grows to hold them).")
@click.option("--json", "as_json", is_flag=True,
              help="Print a machine-readable summary on stdout (the structpath needs -o).")
@click.option("--format", "fmt", default=None, help="Input format (default: detected).")
@click.option("--optimize", "objective", type=click.Choice(["build-time"]), default=None,
              help="Search for the structpath that --robots robots build fastest, judged by "
                   "simulation (slower to compile).")
@click.option("--robots", "-k", type=click.IntRange(min=1), default=5, show_default=True,
              help="Robots the build is optimised for (with --optimize).")
@click.option("--cache-distance", "-L", "cache_distance", type=click.IntRange(min=1),
              default=10, show_default=True,
              help="Steps of the round trip to the block cache (with --optimize).")
@report_errors
@reader_options
def compile_command(file: str, output: str | None, mode: str, solver: str, time_limit_s: float,
                    seed: int, entry_text: str | None, exit_text: str | None, workers: int,
                    staircase: str, as_json: bool, fmt: str | None, objective: str | None,
                    robots: int, cache_distance: int, reading: ReadOptions) -> None:
    """Compile FILE into a structpath, verify it, and write it.

    With --optimize build-time the search goes on past the first structpath: it tries other
    entries, orientations and split probabilities and keeps the one --robots robots finish
    fastest in simulation (the median of a few seeded runs), reported with the lower bound.

    Exit codes: 0 found and verified, 1 no structpath exists (E501, with the proof; E506-E508
    for temporary staircases that cannot be removed or placed), 2 bad
    options (E503), 3 FILE cannot be read, 4 the search gave up (E502).
    """
    from termesc.cli.info import json_errors
    from termesc.cli.reading import ignored_note
    from termesc.fileio import atomic_write_bytes
    from termesc.formats import read_file
    from termesc.search import CompileOptions, compile_structure
    from termesc.structpath import dump_bytes

    with json_errors(as_json):
        if workers < 1:
            raise UsageError("E503", "--workers must be at least 1")
        entry = parse_site(entry_text, "--entry")
        exit_site = parse_site(exit_text, "--exit")
        loaded = read_file(file, format=fmt, options=reading)
        note = ignored_note(file, loaded.format, loaded.ignored)
        if note:
            click.echo(note, err=True)
        structure = loaded.structure
        options = CompileOptions(mode=mode, solver=solver,  # type: ignore[arg-type]
                                 time_limit_s=time_limit_s, seed=seed, entry=entry,
                                 exit=exit_site, workers=workers,
                                 show_progress=sys.stderr.isatty(), optimize=objective,
                                 robots=robots, cache_distance=cache_distance,
                                 staircase=staircase)  # type: ignore[arg-type]
        with _Progress(options.show_progress, file):
            result = compile_structure(structure, options)
    summary: dict[str, Any] = {"file": file, **result.to_json()}
    if result.status == "found" and result.structpath is not None:
        data = dump_bytes(result.structpath)  # formatted once, written as it is
        if output is not None:
            with json_errors(as_json):
                atomic_write_bytes(output, data)
            summary["output"] = output
        elif not as_json:
            click.echo(data.decode("ascii"), nl=False)
        sp = result.structpath
        grown = ""
        if result.stats.get("staircase") == "auto" and result.stats.get("temporary_blocks"):
            st = result.stats
            grown = (f"; {st['temporary_blocks']} temporary blocks placed in "
                     f"{st['staircases']} staircase{'s' * (st['staircases'] != 1)} (lower bound "
                     f"{st['lower_bound']}, gap {st['gap']}), the grid now "
                     f"{sp.structure.width} x {sp.structure.depth}")
            sim = st.get("simulated")
            if sim:
                grown += (f"; simulated with {sim['robots']} robots: build {sim['build_steps']}"
                          f" steps, removal {sim['removal_steps']}, {sim['extra_steps']} steps "
                          "after the last permanent block")
        click.echo(f"{file}: {sp.kind} over {sp.structure.site_count} sites found by "
                   f"{result.engine} in {result.seconds:.3f} s, verified{grown}"
                   + (f"; written to {output}" if output else ""), err=True)
        if "optimize" in result.stats:
            click.echo(f"{file}: {_optimized(result.stats['optimize'])}", err=True)
        code = EXIT_OK
    elif result.status == "infeasible":
        if result.code:  # a staircase's own reason: it says what cannot be done and where
            click.echo(f"{file}: error[{result.code}]: {result.reason}", err=True)
        else:
            click.echo(f"{file}: error[E501]: no structpath exists: {result.reason}", err=True)
        code = EXIT_REJECTED
    else:
        click.echo(f"{file}: error[E502]: search gave up: {result.reason}", err=True)
        code = EXIT_GAVE_UP
    if as_json:
        click.echo(json.dumps(summary, indent=2, sort_keys=True))
    sys.exit(code)


def _optimized(found: dict[str, Any]) -> str:
    """One line on what --optimize found."""
    k = found["robots"]
    steps, base = found["simulated_steps"], found["baseline"]["simulated_steps"]
    if steps is None:
        return (f"no design finished in simulation with {k} robot{'s' * (k != 1)}; the "
                "default design was kept")
    line = (f"{found['design']}: {k} robot{'s' * (k != 1)} finish in {steps} steps "
            f"(median of {found['runs_per_design']} runs; lower bound {found['lower_bound_steps']} "
            f"for this structpath, {found['structure_lower_bound_steps']} for any)")
    if base is None:
        return line + "; the default design did not finish in simulation"
    return line + f"; the default design takes {base} steps ({found['speedup_over_baseline']}x)"


COMMANDS: list[click.Command] = [compile_command]
