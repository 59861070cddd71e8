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

from termesc.cli import common_options, detail, note, note_ignored, report_errors, robots_option
from termesc.cli.info import FORMAT_CHOICE
from termesc.cli.reading import reader_options
from termesc.cli.streams import (
    check_output,
    is_stdio,
    shown,
    too_long_for_the_terminal,
    write_output,
)
from termesc.errors import (
    EXIT_GAVE_UP,
    EXIT_OK,
    EXIT_REJECTED,
    SearchGaveUp,
    UsageError,
    excerpt,
)
from termesc.formats.options import ReadOptions
from termesc.wording import is_digits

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
    if len(parts) != 2 or not all(is_digits(p.lstrip("-")) and len(p) <= 12 for p in parts):
        raise UsageError("E503", f"{option} takes X,Y (two integers), not {excerpt(text)}")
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
@click.argument("file", type=click.Path(allow_dash=True))
@click.option("-o", "--output", "output", type=click.Path(allow_dash=True),
              default=None, help="Write the structpath JSON here (- for stdout; without -o it "
                                 "goes to stdout unless that is a terminal it would scroll off).")
@click.option("--mode", type=click.Choice(["auto", "path", "graph"]), default="auto",
              show_default=True, help="A single path, a branching graph, or (auto) the design "
                                      "robots build fastest by the estimate.")
@click.option("--solver", default="auto", show_default=True,
              help="Engine: auto, constructive, dfs or cpsat (path mode); auto, constructive or "
                   "cpsat (graph mode).")
@click.option("--time-limit", "time_limit_s", type=float, default=None,
              help="Overall time limit in seconds.  [default: 60; 600 with --scaffold auto "
                   "or --stages auto, or (without --optimize) for a design of 2,000 sites or "
                   "more: their plans of hundreds of stages take minutes]")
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
@click.option("--scaffold", type=click.Choice(["off", "auto"]), default="off",
              show_default=True,
              help="Where no single structpath exists: first temporary blocks that bridge the "
                   "cliffs the proof names (kept only if a build path and its removal are "
                   "found, format 1.1), else stages as --stages auto; --json lists every "
                   "candidate tried and why it failed.")
@click.option("--stages", type=click.Choice(["off", "auto"]), default="off", show_default=True,
              help="Multi-stage construction: where no single structpath builds the "
                   "structure, build it level by level in stages (a staged structpath, "
                   "format 1.2).")
@click.option("--strict", is_flag=True,
              help="A plain structpath only: where none exists, say so (exit 1 with the proof, "
                   "or 4) instead of planning with temporary blocks and stages (for CI that "
                   "must flag designs needing help).")
@click.option("--handover", type=click.Choice(["sensed", "barrier"]), default="sensed",
              show_default=True,
              help="How robots switch phases in plans with stages or temporary blocks: by what "
                   "they sense on the structure and at a signal station beside the marker (the "
                   "sensed hand-over), or the barrier, for robots that can count one another.")
@click.option("--json", "as_json", is_flag=True,
              help="Print a machine-readable summary on stdout (the structpath needs -o).")
@click.option("--format", "fmt", type=FORMAT_CHOICE, default=None,
              help="Force the input format instead of sniffing it.")
@click.option("--optimize", "objective", type=click.Choice(["build-time"]), default=None,
              help="Search for the structpath that --robots robots build fastest, judged by "
                   "simulation (slower to compile).")
@robots_option("Robots the build is optimised for (with --optimize), and the default "
               "design is ranked for by its estimated build time.")
@click.option("--cache-distance", "-L", "cache_distance", type=click.IntRange(min=1),
              default=10, show_default=True,
              help="Steps of the round trip to the block cache (for --optimize and the "
                   "default's estimate).")
@common_options
@report_errors
@reader_options
def compile_command(file: str, output: str | None, mode: str, solver: str,
                    time_limit_s: float | None, seed: int, entry_text: str | None,
                    exit_text: str | None, workers: int, staircase: str, scaffold: str,
                    stages: str, strict: bool, handover: str, as_json: bool, fmt: str | None,
                    objective: str | None, robots: int, cache_distance: int,
                    reading: ReadOptions) -> None:
    """Compile FILE into a structpath, verify it, and write it.

    FILE may be - to read standard input, and -o - writes standard output.

    Where no plain structpath exists (a tower with no way up, parts out of reach, a
    footprint in several parts, an order no single structpath keeps), the plan gets the help
    it needs: temporary staircases and bridges, construction in stages, their removal; the
    output says how many temporary blocks (against the lower bound), stages and sweeps it
    holds. --strict keeps to plain structpaths.

    By default (--mode auto) it writes the design robots finish fastest by an analytic
    estimate among those it finds cheaply (a wavefront with split probabilities, or a single
    path), and says which with its estimated build time; --mode path writes the paper's single
    path. With --optimize build-time the search goes further: it tries other entries,
    orientations and split probabilities and keeps the one --robots robots finish fastest in
    simulation (the median of a few seeded runs), reported with the lower bound.

    Exit codes: 0 found and verified, 1 no structpath exists (E501, with the proof; E506-E508
    for temporary staircases that cannot be removed or placed; E550-E551 for stages), 2 bad
    options (E503), 3 FILE cannot be read or -o cannot be written (E005: a folder, or one that
    cannot be made; said before the search), 4 the search gave up (E502, or E530: too big for
    the memory at hand).

    \b
    Examples:
      termesc compile samples/fig1c.hmap -o fig1c.structpath.json
      termesc compile wall.csv --mode graph --time-limit 120 -o wall.structpath.json
      termesc compile tower.yaml --json -o tower.structpath.json | jq .status
    """
    from termesc.cli.info import json_errors, read_structure
    from termesc.plans.structpath import dump_bytes
    from termesc.search import CompileOptions, compile_structure

    with json_errors(as_json):
        if workers < 1:
            raise UsageError("E503", "--workers must be at least 1")
        if as_json and is_stdio(output):
            raise UsageError("E503", "--json and -o - both write to standard output: "
                                     "choose one")
        entry = parse_site(entry_text, "--entry")
        exit_site = parse_site(exit_text, "--exit")
        check_output(output, "structpath")
        loaded = read_structure(file, fmt, reading, parts=True)
        if loaded.parts_error is not None and strict:
            raise loaded.parts_error
        structure = loaded.structure
        file = shown(file)
        if objective is None:
            note_ignored(file, ("robots", "cache_distance"), "without --optimize")
        if solver in ("constructive", "dfs"):
            note_ignored(file, ("workers",), f"with --solver {solver} (CP-SAT only)")
        options = CompileOptions(mode=mode, solver=solver,  # type: ignore[arg-type]
                                 time_limit_s=_time_limit(time_limit_s, scaffold, stages,
                                                          structure.site_count
                                                          if objective is None else 0),
                                 seed=seed, entry=entry,
                                 exit=exit_site, workers=workers,
                                 show_progress=sys.stderr.isatty(), optimize=objective,
                                 robots=robots, cache_distance=cache_distance,
                                 staircase=staircase,  # type: ignore[arg-type]
                                 stages=stages, scaffold=scaffold,  # type: ignore[arg-type]
                                 handover=handover, strict=strict)  # type: ignore[arg-type]
        with _Progress(options.show_progress, file):
            try:
                result = compile_structure(structure, options)
            except SearchGaveUp as err:  # refused before the work (E530): name the file
                raise err.with_path(file) from None
    summary: dict[str, Any] = {"file": file, **result.to_json()}
    if result.status == "found" and result.staged is not None:
        code = _write_staged(result, file, output, as_json, summary)
    elif result.status == "found" and result.structpath is not None:
        data = dump_bytes(result.structpath)  # formatted once, written as it is
        held_back = _emit(data, output, as_json, summary)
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
        if result.stats.get("help") == "bridges":
            st = result.stats
            wide = " (bridges and parts made two wide, for a single build path)" \
                if st.get("widened") else ""
            grown += (f"; {st['temporary_blocks']} temporary blocks placed and taken away: "
                      f"{st['bridges']} bridge{'s' * (st['bridges'] != 1)} joining the "
                      f"{st['bridges'] + 1} parts of the footprint{wide}")
        if sp.removal is not None:
            grown += "; " + _removal_line(sp.removal.handover, sp.kind)
        where = f"; written to {output}" if output and not is_stdio(output) else ""
        note(f"{file}: {sp.kind} over {sp.structure.site_count} sites found by "
             f"{result.engine} in {result.seconds:.3f} s, verified{grown}{where}")
        if "optimize" in result.stats:
            note(f"{file}: {_optimized(result.stats['optimize'])}")
        elif "choice" in result.stats:
            note(f"{file}: {_chosen(result.stats['choice'])}")
        detail(f"{file}: tried {', '.join(result.tried)}")
        if held_back:
            _held_back_note(file, "structpath", data)
        code = EXIT_OK
    elif result.status == "infeasible":
        if result.code:  # a staircase's own reason: it says what cannot be done and where
            click.echo(f"{file}: error[{result.code}]: {result.reason}", err=True)
        else:
            click.echo(f"{file}: error[E501]: no structpath exists: {result.reason}", err=True)
        if result.remedy:
            note(f"{file}: hint: {result.remedy}")
        code = EXIT_REJECTED
    else:
        click.echo(f"{file}: error[{result.code or 'E502'}]: search gave up: {result.reason}",
                   err=True)
        if result.remedy:
            note(f"{file}: hint: {result.remedy}")
        code = EXIT_GAVE_UP
    if as_json:
        click.echo(json.dumps(summary, indent=2, sort_keys=True))
    sys.exit(code)


#: The time limit when none is given; a staged build gets longer (Vittoria plans in minutes).
DEFAULT_TIME_LIMIT_S = 60.0
STAGED_TIME_LIMIT_S = 600.0


def _time_limit(given: float | None, scaffold: str, stages: str, sites: int) -> float:
    """The time limit given, else the default: the staged one where stages are asked for or
    the design is large (``sites``: 0 where its size should not count, as with --optimize,
    which would use all of it)."""
    from termesc.search.stages.runs import LARGE_SITES

    if given is not None:
        return given
    if "auto" in (scaffold, stages) or sites >= LARGE_SITES:
        return STAGED_TIME_LIMIT_S
    return DEFAULT_TIME_LIMIT_S


def _emit(data: bytes, output: str | None, as_json: bool, summary: dict[str, Any]) -> bool:
    """Write the structpath to ``output``, or print it; True when it is held back from a
    terminal it would scroll off."""
    from termesc.cli.info import json_errors

    held_back = output is None and not as_json and too_long_for_the_terminal(data)
    if output is not None:
        with json_errors(as_json):
            write_output(output, data)
        summary["output"] = output
    elif not as_json and not held_back:
        click.echo(data.decode("ascii"), nl=False)
    return held_back


def _held_back_note(file: str, what: str, data: bytes) -> None:
    lines = data.count(b"\n")
    click.echo(f"{file}: note: the {what} ({lines:,} lines) is not printed on the terminal: "
               "write it with -o FILE.structpath.json (or -o - to print it anyway, or pipe the "
               "output)", err=True)


def _write_staged(result: Any, file: str, output: str | None, as_json: bool,
                  summary: dict[str, Any]) -> int:
    """Write a staged structpath (format 1.2) and say what it is."""
    from termesc.plans.staged import dumps_staged

    staged = result.staged
    data = dumps_staged(staged).encode("ascii")
    held_back = _emit(data, output, as_json, summary)
    st = result.stats
    kinds = [s.kind for s in staged.stages]
    where = f"; written to {output}" if output and not is_stdio(output) else ""
    levels = max((h for s in staged.stages if s.is_build for _, h in s.heights), default=0)
    note(f"{file}: {len(staged.stages)} stages ({kinds.count('path')} single paths, "
         f"{kinds.count('graph')} branching, {kinds.count('removal')} removals) over "
         f"{staged.structure.site_count} sites, {levels} levels, found by "
         f"{_planner_words(result)} in {result.seconds:.3f} s, verified{where}")
    help_line = _help_line(st, staged)
    if help_line:
        note(f"{file}: {help_line}")
    if st.get("one_stage"):
        detail(f"{file}: in one stage: {st['one_stage']}")
    if held_back:
        _held_back_note(file, "staged structpath", data)
    return EXIT_OK


def _planner_words(result: Any) -> str:
    """The planner that found a staged plan, in words: the engine's name is ``helped`` for
    both the helped planner and its last resort, fill and carve (``stats.help`` tells them
    apart); other engines by their names."""
    from termesc.search.stages.fill import FILL_HELP
    from termesc.search.stages.sure import SURE_HELP

    if result.engine != "helped":
        return str(result.engine)
    if result.stats.get("help") == FILL_HELP:
        return "fill and carve"
    if result.stats.get("help") == SURE_HELP:
        return "construction"
    return "the helped planner"


def _help_line(stats: dict[str, Any], staged: Any) -> str:
    """What the help costs, in one line: temporary blocks against the bound, the hand-over."""
    from termesc.wording import count_text

    parts = []
    placed = stats.get("temporary_blocks", staged.temporary_blocks)
    if placed:
        bound = stats.get("lower_bound")
        against = f" (lower bound {count_text(bound)})" if bound is not None else ""
        parts.append(f"{count_text(placed)} temporary blocks placed and taken away{against}")
    if stats.get("help") == "fill and carve":
        shape = {"envelope": "the design's surroundings filled as an envelope with no step of "
                             "more than one block, built level by level",
                 "phases": "in two phases, the insides of its basins first with their rims "
                           "lowered, then the rims, each phase's surroundings filled as an "
                           "envelope, built level by level",
                 "box": "the design's bounding box filled to its top over the open ground, "
                        "built as a plateau",
                 "capped phases": f"in {stats.get('phases', 'several')} capped phases (the "
                                  "design cut at a height, the cells that need help above it "
                                  "at full height first), each phase's bounding box filled to "
                                  "its top, built as a plateau"
                 }.get(stats.get("fill", ""), "the design's surroundings filled to its top, "
                                              "built as a plateau")
        parts.append(f"the last resort, fill and carve: {shape} and taken away layer by layer "
                     "from the top (docs/helped.md#fill-and-carve)")
    if stats.get("fill") == "construction":
        parts.append("the last resort, a plan by construction: the design's surroundings and a "
                     "rectangle of ground filled as an envelope, built row by row and taken "
                     "away layer by layer from the top (docs/helped.md#a-plan-by-construction)")
    if staged.offset != (0, 0):
        parts.append(f"the grid grew to {staged.structure.width} x {staged.structure.depth}, "
                     f"the design's (0,0) at ({staged.offset[0]},{staged.offset[1]})")
    rule = staged.handover.rule
    if rule == "sensed":
        sweeps = staged.handover.switches.count("sweep")
        away = int(stats.get("entries_away", 0))
        parts.append("hand-over sensed by the robots (docs/handover.md)"
                     + (f", {sweeps} sweep{'s' * (sweeps != 1)} ({staged.handover.pads} pads "
                        "at the signal station beside the marker)" if sweeps else "")
                     + (f", {away} build stage{'s' * (away != 1)} entered away from the "
                        "marker (robots walk round the structure from the station to them)"
                        if away else ""))
    else:
        why = stats.get("handover_note", "")
        parts.append("hand-over by the barrier: robots must count one another and wait at "
                     "the cache at every switch" + (f" ({why})" if why else ""))
    return "; ".join(parts)


def _removal_line(rule: str, kind: str) -> str:
    """How robots pass from the build to the removal of its temporary blocks."""
    if rule == "sensed":
        return ("hand-over to removal sensed by the robots: one sweep of the build path, two "
                "pads beside the entry (docs/handover.md)")
    why = (" (the build branches, and the sensed hand-over sweeps one build path)"
           if kind == "graph" else "")
    return ("hand-over to removal by the barrier: robots must count one another and wait at "
            f"the cache{why}")


def _chosen(choice: dict[str, Any]) -> str:
    """One line on the design the default chose and its estimated build time."""
    if choice.get("estimated_steps") is None:
        return f"{choice['design']}: {choice.get('reason', '')}".rstrip(": ")
    times = ", ".join(f"{k} robot{'s' * (k != '1')} {v:,}"
                      for k, v in choice["estimated_steps"].items())
    k = str(choice["ranked_for_robots"])
    others = [f"{c['design']} {c['estimated_steps'][k]:,}" for c in choice["candidates"]
              if c["design"] != choice["design"] and "estimated_steps" in c][:3]
    why = (f"chosen for {k} robots over {'; '.join(others)}" if others
           else "; ".join(choice.get("notes") or []))
    hints = (["--mode path for a single path"] if choice.get("kind") != "path" else []) \
        + ["--optimize build-time to search further"]
    return (f"{choice['design']}: estimated build time (L = {choice['cache_distance_steps']}) "
            f"{times} steps" + (f" ({why})" if why else "") + "; " + ", ".join(hints))


def _optimized(found: dict[str, Any]) -> str:
    """One line on what --optimize found (numbers as :mod:`termesc.wording` writes them)."""
    from termesc.wording import count_text, ratio_text

    k = found["robots"]
    steps, base = found["simulated_steps"], found["baseline"]["simulated_steps"]
    if steps is None:
        return (f"no design finished in simulation with {k} robot{'s' * (k != 1)}; the "
                "default design was kept")
    line = (f"{found['design']}: {k} robot{'s' * (k != 1)} finish in {count_text(steps)} steps "
            f"(median of {found['runs_per_design']} runs; lower bound "
            f"{count_text(found['lower_bound_steps'])} for this structpath, "
            f"{count_text(found['structure_lower_bound_steps'])} for any)")
    cap = found["baseline"].get("step_cap")
    if base is None and cap:
        # the comparison stops a design once it cannot win: not a failure to finish
        at_least = found.get("speedup_over_baseline_at_least")
        line += (f"; the default design was stopped at {count_text(cap)} steps, already slower"
                 + (f" (at least {ratio_text(at_least)})" if at_least else ""))
    elif base is None:
        line += "; the default design did not finish in simulation"
    else:
        line += (f"; the default design takes {count_text(base)} steps "
                 f"({ratio_text(found['speedup_over_baseline'])})")
    if found.get("stopped_by_time_limit"):
        line += "; the time limit cut the search short"
    return line


COMMANDS: list[click.Command] = [compile_command]
