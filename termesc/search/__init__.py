"""Compiling a structure into a structpath: one entry point, engines behind it.

:func:`compile_structure` picks the mode (a single path, a branching graph, or auto), runs the
engines of :mod:`termesc.search.path` or :mod:`termesc.search.graph`, and checks what they found
with the independent verifier before returning it. Only ``termesc.search.path.cpsat`` (and the graph
CP-SAT model) import ortools.
"""

from __future__ import annotations

import math
import time
from dataclasses import replace
from typing import Any

from termesc.errors import TermescError, UsageError
from termesc.plans.structpath import Structpath
from termesc.search.limits import TimeLimitReached, check_memory, hard_time_limit, time_cut
from termesc.search.options import (
    CHOICES,
    EXHAUSTIVE_MAX_BLOCKS,
    HANDOVERS,
    HARD_LIMIT_GRACE_S,
    MODES,
    STAGES,
    STAIRCASES,
    VERIFY_MAX_SHARE,
    VERIFY_MAX_STATES,
    VERIFY_ROBOTS,
    VERIFY_S_PER_SITE,
    CompileOptions,
    CompileResult,
    Mode,
    StagesOption,
    Staircase,
    Status,
)
from termesc.structure import Structure

__all__ = ["EXHAUSTIVE_MAX_BLOCKS", "MODES", "STAGES", "STAIRCASES", "CompileOptions",
           "CompileResult", "Mode", "StagesOption", "Staircase", "Status", "compile_structure"]


def _check_options(structure: Structure, options: CompileOptions) -> None:
    if options.mode not in MODES:
        raise UsageError("E503", f"unknown mode {options.mode!r}; choose one of {MODES}")
    if options.stages not in STAGES:
        raise UsageError("E503", f"unknown stages option {options.stages!r}; choose one of "
                                 f"{STAGES}")
    if options.scaffold not in STAGES:
        raise UsageError("E503", f"unknown scaffold option {options.scaffold!r}; choose one of "
                                 f"{STAGES}")
    if options.handover not in HANDOVERS:
        raise UsageError("E503", f"unknown hand-over {options.handover!r}; choose one of "
                                 f"{HANDOVERS}")
    if options.choose not in CHOICES:
        raise UsageError("E503", f"unknown choice {options.choose!r}; choose one of {CHOICES}")
    if options.staircase not in STAIRCASES:
        raise UsageError("E503", f"unknown staircase option {options.staircase!r}; choose one "
                                 f"of {STAIRCASES}")
    if not math.isfinite(options.time_limit_s) or options.time_limit_s <= 0:
        raise UsageError("E503", f"time limit must be a positive number of seconds, "
                                 f"not {options.time_limit_s}")
    if options.optimize is not None:
        from termesc.search.optimize import OBJECTIVES

        if options.optimize not in OBJECTIVES:
            raise UsageError("E503", f"unknown objective {options.optimize!r}; choose one of "
                             f"{', '.join(OBJECTIVES)}")
    for name, value in (("robots", options.robots), ("cache distance", options.cache_distance)):
        if not isinstance(value, int) or isinstance(value, bool) or value < 1:
            raise UsageError("E503", f"{name} must be a positive integer, not {value!r}")
    for label, site in (("entry", options.entry), ("exit", options.exit)):
        if site is not None and site not in structure.entry_candidates:
            from termesc.search.remedies import entry_sites_text

            valid = entry_sites_text(structure) or "none: the structure has no such site"
            why = "is not a height-1 site on the outer perimeter"
            if structure.in_bounds(site) and structure.height(site) == 1 \
                    and site in structure.outer_perimeter:
                why = ("stands where robots reach it only through a trench (every ground cell "
                       "beside it lies between two cells 3 or more high, or leads out only "
                       "through one: E624)")
            raise UsageError("E503", f"--{label} {site[0]},{site[1]} {why}; the {label} can "
                             f"be: {valid}")


def verify_result(structure: Structure, structpath: Structpath,
                  options: CompileOptions) -> dict[str, Any]:
    """Run the independent verifier on the document the writer writes.

    The document is :meth:`Structpath.to_json` with its big arrays as numpy arrays: the values
    :func:`termesc.plans.structpath.dumps` formats, checked without a text round trip (the
    tests hold the two routes to the same verdict). Raises an internal error if the verifier
    refuses it: the engines are built to offer only structpaths the verifier accepts, so a
    refusal is a bug in termesc, never a user's problem.
    """
    from termesc.verify import verify

    document = structpath.to_json(include_time=False, arrays=True)
    exhaustive = structure.block_count + structure.temporary_count \
        <= options.verify_exhaustive_max_blocks
    # build, hand-over and removal with 1 and 2 explicit robots: a third multiplies the states
    # by eight (a 5 x 5 stepped pyramid with one temporary block: 96,178 of 109,578 states,
    # a second of the compile); `termesc verify --exhaustive` explores three
    report = verify(structure, document, exhaustive=exhaustive, max_states=VERIFY_MAX_STATES,
                    robots=VERIFY_ROBOTS)
    if exhaustive and report.verdict == "budget_exhausted":
        # wide parallel branches can outgrow enumeration; the confluence method decides the
        # same question with one run per site and level (and the static hand-over rules decide
        # the removal, which they do exactly for a single build path)
        report = verify(structure, document, exhaustive=True, method="confluence", robots=0)
    if not report.is_safe:
        raise _refused(report, "structpath")
    return report.to_json()


def _refused(report: Any, what: str) -> TermescError:
    """The internal error for a compiled document the verifier refuses."""
    first = report.violations[0] if report.violations else None
    why = first.message if first is not None else report.verdict
    return TermescError("E609" if first is None else first.code,
                        f"internal error: the compiler produced a {what} the verifier "
                        f"refuses ({why})")


def verify_staged_result(staged: Any, options: CompileOptions) -> dict[str, Any]:
    """Run the independent verifier on the staged structpath's JSON text (an internal error
    if it refuses it). Stages of at most ``verify_exhaustive_max_blocks`` blocks are also
    explored with explicit robots."""
    import json

    from termesc.collector import gc_paused
    from termesc.plans.staged import dumps_staged
    from termesc.verify import verify

    with gc_paused():  # a plan of thousands of stages: millions of small lists
        document = json.loads(dumps_staged(staged))
        heights = staged.structure.heights
        small = (int(heights.sum()) + staged.temporary_blocks
                 <= options.verify_exhaustive_max_blocks)
        report = verify(staged.structure, document, exhaustive=small,
                        max_states=VERIFY_MAX_STATES)
    if not report.is_safe and report.verdict != "budget_exhausted":
        # a budget that runs out leaves the exact per-stage rules, which passed, deciding
        raise _refused(report, "staged structpath")
    return report.to_json()


def compile_structure(structure: Structure, options: CompileOptions | None = None,
                      **overrides: Any) -> CompileResult:
    """Compile ``structure``; the result's structpath (if any) has passed the verifier.

    >>> from termesc.structure import Structure
    >>> result = compile_structure(Structure.from_rows([[1, 1, 1]]), mode="path")
    >>> result.status, result.structpath.kind
    ('found', 'path')
    """
    opts = replace(options or CompileOptions(), **overrides)
    start = time.perf_counter()
    if structure.entry is not None and opts.entry not in (None, structure.entry):
        # the verifier holds a structpath to the file's fixed entry, so another one would be
        # refused by every later `termesc verify` of the same file
        raise UsageError("E503", f"--entry {opts.entry[0]},{opts.entry[1]} contradicts the "
                                 f"fixed entry ({structure.entry[0]},{structure.entry[1]}) of "
                                 f"the structure file; drop --entry or the file's mark")
    if opts.entry is None and structure.entry is not None:
        opts = replace(opts, entry=structure.entry)
    _check_options(structure, opts)
    if opts.optimize is not None and structure.temporary is not None:
        raise UsageError("E503", "--optimize build-time is for structures without temporary "
                                 "blocks; a staircase needs a single build path and its "
                                 "removal (drop --optimize or the staircase)")
    check_memory(structure.site_count)
    stages: list[str] = []
    try:
        with hard_time_limit(opts.time_limit_s - (time.perf_counter() - start)
                             + HARD_LIMIT_GRACE_S):
            # help comes in auto mode: a user who names a mode, an engine or a staircase asks
            # for that kind
            helping = (not opts.strict and structure.temporary is None and opts.optimize is None
                       and opts.mode == "auto" and opts.solver == "auto"
                       and opts.staircase != "auto")
            structure.validate(connected=not helping)
            reserve = min(VERIFY_MAX_SHARE * opts.time_limit_s,
                          VERIFY_S_PER_SITE * structure.site_count)
            search_opts = replace(opts, time_limit_s=max(0.05, opts.time_limit_s - reserve
                                                         - (time.perf_counter() - start)))
            disconnected = len(structure.component_sizes) > 1
            if structure.temporary is None and opts.staircase == "auto":
                from termesc.search.scaffold import compile_auto

                stages.append("placing a temporary staircase")
                result = compile_auto(structure, search_opts, _dispatch)
            elif structure.temporary is not None:
                from termesc.search.scaffold import compile_marked

                stages.append("compiling a marked temporary staircase")
                result = _with_temporary_note(compile_marked(structure, search_opts, _dispatch))
            elif opts.optimize is not None:
                from termesc.search.optimize import optimize_build_time

                stages.append("optimising the build time")
                result = optimize_build_time(structure, search_opts, _default)
            elif disconnected:
                result = CompileResult("infeasible", None, f"the footprint is in "
                                       f"{len(structure.component_sizes)} parts, and one "
                                       "structpath has one entry", "plain", [])
            else:
                plain = replace(search_opts, time_limit_s=search_opts.time_limit_s
                                * (PLAIN_SHARE if helping else 1.0))
                result = _default(structure, plain, stages)
            if ("auto" in (opts.stages, opts.scaffold) and result.status != "found"
                    and structure.temporary is None and not disconnected):
                stages.append("placing scaffolds or planning stages")
                result = _staged(structure, search_opts, result, start)
            if helping and result.status != "found":
                stages.append("planning with temporary blocks and stages")
                result = _helped(structure, search_opts, result, start)
            if result.staged is not None:
                stages.append("verifying the staged structpath found")
                result.verification = verify_staged_result(result.staged, opts)
            if result.structpath is not None:
                stages.append("verifying the structpath found")
                # with --staircase auto the structure is the grown one, with its staircases
                compiled = result.structpath.structure
                result.verification = verify_result(compiled, result.structpath, opts)
        if result.status == "infeasible" and not result.code:
            from termesc.search.remedies import remedy

            result.remedy = remedy(structure, result, opts)
    except TimeLimitReached:
        where = stages[-1] if stages else "reading the structure"
        found = result if where.startswith("verifying") else None
        result = CompileResult("gave_up", reason=f"time limit of {opts.time_limit_s:g} s "
                               f"reached while {where}", tried=[s for s in stages
                                                               if not s.startswith("verify")])
        if found is not None:
            result.reason += _unverified(found)
            # each planner's share grows with the limit, and so does what is left after them
            # (cylinder.stl: found in 55 s of 60, 7,479 stages to verify; 120 s was too short
            # on a loaded machine, 300 s is enough)
            result.remedy = (f"the plan was found but not verified in time: --time-limit "
                             f"{UNVERIFIED_FACTOR * opts.time_limit_s:g} gives every step "
                             f"{UNVERIFIED_FACTOR} times as long")
    result.seconds = time.perf_counter() - start
    return result


#: Share of the time limit the plain search gets when help may follow.
PLAIN_SHARE = 0.5


#: How many times the time limit a hint suggests where a plan was found but not verified.
UNVERIFIED_FACTOR = 5


def _unverified(found: CompileResult) -> str:
    """The plan the time limit cut off while it was being verified, in a few words."""
    if found.staged is not None:
        return f" (a plan of {len(found.staged.stages):,} stages)"
    return ""


def _helped(structure: Structure, opts: CompileOptions, plain: CompileResult,
            start: float) -> CompileResult:
    """Where no plain structpath was found: stages alone where everything is within reach
    (the obstacle is the order), else staircases and stages; the plain outcome goes with it
    (docs/helped.md)."""
    from termesc.search.scaffold.placement import reach
    from termesc.search.stages import compile_beyond, marker_candidates
    from termesc.search.stages.helped import compile_helped
    from termesc.search.stages.runs import LARGE_SITES

    begun = time.perf_counter()
    left = max(opts.time_limit_s - (begun - start), 1.0)
    # on a design under the large size, the last share of the time stays for fill and carve,
    # the last resort where the planners below give up
    small = structure.site_count < LARGE_SITES
    end = start + opts.time_limit_s - (FILL_SHARE * left if small else 0.0)
    left = max(end - begun, 1.0)
    rest = replace(opts, time_limit_s=left)
    within_reach = (len(structure.component_sizes) == 1 and not reach(structure).parts
                    and bool(marker_candidates(structure)))
    result: CompileResult | None = None
    # the planners below stop at the end of their share, whatever they are doing, so that
    # fill and carve gets its own
    with time_cut(end - time.perf_counter() if small else math.inf) as cut:
        if len(structure.component_sizes) > 1:
            result = _bridged(structure, rest)
        if result is not None:
            pass
        elif within_reach:
            # stages alone get 54 % of the time (most of it on a large design, where their
            # levels take most of it); where they find nothing, the helped planner (its pads
            # and outlet staircases give levels ways down that stages alone lack) the rest
            share = STAGES_SHARE if small else STAGES_SHARE_LARGE
            result = compile_beyond(structure, replace(rest, stages="auto",
                                                       time_limit_s=left * share), plain,
                                    _dispatch)
            if result.status != "found" and end - time.perf_counter() >= HELPED_AFTER_STAGES_S:
                helped = compile_helped(structure, replace(
                    rest, time_limit_s=end - time.perf_counter()), fill_follows=small)
                if helped.status == "found":
                    result = helped
                else:
                    result.reason = (f"{result.reason}; with staircases and stages: "
                                     f"{helped.reason}")
        else:
            result = compile_helped(structure, replace(
                rest, time_limit_s=max(end - time.perf_counter(), 1.0)), fill_follows=small)
    if result is None or cut[0]:
        result = CompileResult("gave_up", None, "time limit reached while planning with "
                               f"staircases and stages (their {end - begun:.0f} s: the rest "
                               "is kept for fill and carve)", "helped",
                               ["staircases", "stages"], time.perf_counter() - begun, {})
    if result.status != "found" and small:
        from termesc.search.stages.fill import compile_filled

        rest_s = opts.time_limit_s - (time.perf_counter() - start)
        if rest_s >= FILL_MIN_S:
            filled = compile_filled(structure, replace(opts, time_limit_s=rest_s))
            if filled.status == "found":
                result = filled
            else:
                result.reason = f"{result.reason}; {filled.reason}"
    result.stats["plain"] = plain.reason
    if result.status != "found":
        result.reason = f"{result.reason} (without help: {plain.reason})"
        result.tried = [*plain.tried, *result.tried]
    return result


#: Share of the planners' time that stages alone get on a design within reach (0.54 of the
#: 70 % fill and carve leaves: the 3/8 of the time left they had before its share grew; with
#: half, the samurai peer structure's weighing was cut, 325 stages instead of 288), and on a
#: large one (Vittoria's 38 levels take about 290 s of the 600 s: half of the rest left no
#: room for the weighing or a loaded machine).
STAGES_SHARE = 0.54
STAGES_SHARE_LARGE = 0.8
#: The least time left for the helped planner after stages alone found nothing.
HELPED_AFTER_STAGES_S = 2.0
#: Share of the time left after the plain search kept for fill and carve
#: (:mod:`termesc.search.stages.fill`), and the least time it is tried in. A trade at the
#: default 60 s: busted.STL's envelope needs about 16 s of it, parts with gaps' helped plan
#: about 32 s of the rest (35 % made the latter give up on a loaded machine).
FILL_SHARE = 0.3
FILL_MIN_S = 3.0
#: Share of the time left that a disconnected design's single build over its bridges gets.
BRIDGED_SHARE = 0.3


def _bridged(structure: Structure, opts: CompileOptions) -> CompileResult | None:
    """A disconnected design whose parts, joined by bridges one block high, are within reach:
    one structpath over the design and its bridges, and the bridges' removal (as for a marked
    staircase); None where that is not found (the staged planner then tries)."""
    from termesc.search.scaffold import compile_marked
    from termesc.search.scaffold.placement import reach
    from termesc.search.stages.join import bridges, widened

    extra, rows = bridges(structure)
    if len(rows) != len(structure.component_sizes) - 1:
        return None
    if reach(Structure(heights=structure.heights + extra)).parts:
        return None
    # the bridges alone; else bridges and parts two wide, where a single build path (which
    # the hand-over to removal needs) may exist when over one-wide rows none does
    wide = widened(structure, extra, rows)
    for temporary, share in ((extra, BRIDGED_SHARE / 2 if wide is not None else BRIDGED_SHARE),
                             (wide, BRIDGED_SHARE / 2)):
        if temporary is None:
            continue
        joined = Structure(heights=structure.heights, temporary=temporary, name=structure.name,
                           description=structure.description, source=structure.source)
        found = compile_marked(joined, replace(opts, time_limit_s=share * opts.time_limit_s),
                               _dispatch)
        if found.status == "found":
            found.stats.update({"help": "bridges", "bridges": len(rows),
                                "widened": temporary is wide,
                                "temporary_blocks": int(temporary.sum()), "lower_bound": 0})
            return found
    return None


def _staged(structure: Structure, opts: CompileOptions, one_stage: CompileResult,
            start: float) -> CompileResult:
    """Scaffolds at the proven obstacle (with ``scaffold="auto"``), then stages, where one
    structpath was not found; the one-stage outcome goes with it."""
    from termesc.search.stages import compile_beyond

    left = max(opts.time_limit_s - (time.perf_counter() - start), 1.0)
    return compile_beyond(structure, replace(opts, time_limit_s=left), one_stage, _dispatch)


def _default(structure: Structure, opts: CompileOptions,
             stages: list[str] | None = None) -> CompileResult:
    """What ``compile`` writes without ``--optimize``: in auto mode (no fixed exit, a
    structure without temporary blocks) the design robots finish fastest by the estimate
    among those found cheaply (:mod:`termesc.search.optimize.fast`), else :func:`_dispatch`."""
    if opts.mode != "auto" or opts.exit is not None or opts.choose != "fastest" \
            or structure.temporary is not None:
        return _said_why(_dispatch(structure, opts, stages), structure, opts)
    from termesc.search.optimize.fast import compile_fast

    if stages is not None:
        stages.append("choosing the design robots build fastest")
    return compile_fast(structure, opts, _dispatch)


def _with_temporary_note(result: CompileResult) -> CompileResult:
    """Say why a structure with temporary blocks gets no choice of design by build time."""
    if result.structpath is not None:
        single = result.structpath.kind == "path"
        result.stats["choice"] = {
            "design": "single build path" if single else "branching build",
            "reason": ("temporary blocks: robots switch from building to removal at the end of "
                       "the build, " + ("which a single build path makes safe" if single else
                                        "and this branching build's switch was proven safe")
                       + "; the staircase engine's build is kept, not chosen by build time")}
    return result


def _said_why(result: CompileResult, structure: Structure, opts: CompileOptions
              ) -> CompileResult:
    """``result`` with a note (``stats["choice"]``) on why auto mode did not choose among
    designs: a fixed exit or temporary blocks ask for what the engines give."""
    if opts.mode != "auto" or result.structpath is None:
        return result
    why = ("a fixed --exit asks for a single path" if opts.exit is not None else
           "the design was not chosen by build time (choose='first')"
           if opts.choose != "fastest" else None)
    if why is not None:
        result.stats["choice"] = {"design": result.structpath.kind, "reason": why}
    return result


def _dispatch(structure: Structure, opts: CompileOptions,
              stages: list[str] | None = None) -> CompileResult:
    """Run the engines of the mode; ``stages`` records what is running (for a time-out)."""
    if stages is None:
        stages = []
    from termesc.search.graph import compile_graph
    from termesc.search.path import compile_path

    deadline = time.perf_counter() + opts.time_limit_s
    if opts.mode == "path":
        stages.append("searching for a single path")
        return compile_path(structure, opts)
    if opts.mode == "graph":
        if opts.exit is not None:
            raise UsageError("E503", "--exit fixes the end of a single path (--mode path); "
                                     "a graph structpath's exits are the sites it leaves from")
        stages.append("searching for a graph")
        return compile_graph(structure, opts)
    if opts.exit is not None:
        # a fixed exit asks for a single path: a graph would not honour it
        stages.append("searching for a single path")
        result = compile_path(structure, opts)
        if result.status != "found":
            result.reason = f"{result.reason} (a fixed --exit asks for a single path; " \
                            f"graph mode was not tried)"
        return result
    # auto: a single path when one is found within a fixed amount of work, else a graph. The
    # work (node counts, CP-SAT's deterministic time) decides, never the clock, so the choice
    # does not depend on the machine's load; a path search stopped by the clock gives up.
    stages.append("searching for a single path")
    first = compile_path(structure, opts)
    if first.status == "found" or first.stats.get("stopped_by_clock"):
        return first
    stages.append("searching for a graph")
    second = compile_graph(structure, replace(
        opts, solver="auto", time_limit_s=max(0.05, deadline - time.perf_counter())))
    second.tried = [*first.tried, *second.tried]
    if second.status != "found":
        second.reason = f"single path: {first.reason}; graph: {second.reason}"
    return second
