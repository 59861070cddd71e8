"""Multi-stage construction: a structure built over an ordered list of stages.

Where no structpath builds a structure in one go (the proofs of docs/graph-mode.md name the
obstacle: a site that every safe order must fill between two neighbours already built), the
order can still be made safe by building in *stages*, each from the heights the one before it
left, with the barrier hand-over between them (docs/stages.md). This compiler builds level by
level: stage after stage raises a 4-connected part of one level (:mod:`.layer`), so the
no-sandwich rule only ever compares neighbours at one level, and the order across levels is
the order of the stages. Every stage written is a DAG with one entry, one exit and one last
site that every route passes, so that no robot can find a stage complete before it is.
"""

from __future__ import annotations

import time
from collections.abc import Collection
from dataclasses import replace
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

from termesc.plans.staged import Handover, Stage, StagedStructpath
from termesc.search.stages.layer import LayerPlanner, LayerStage, NoLayerStage, Stuck
from termesc.search.stages.runs import plan_by_runs
from termesc.search.stages.switches import (
    choose_switches,
    entries_found,
    marker_only,
    trench_walked,
)
from termesc.structure import Site, Structure

if TYPE_CHECKING:
    from termesc.search.options import Build, CompileOptions, CompileResult

#: At most this many marker sites are tried (each a full plan).
MARKERS_TRIED = 4
#: Share of the time limit that scaffold candidates may take before stages are planned, and
#: at most this many seconds (a long limit is for the stages).
SCAFFOLD_SHARE = 0.35
SCAFFOLD_MAX_S = 30.0


def marker_candidates(structure: Structure) -> list[Site]:
    """Where the marker may stand: a fixed entry, else the height-1 outer-perimeter sites,
    those nearest a corner of the bounding box first (a sweep then starts beside it)."""
    if structure.entry is not None:
        return [structure.entry]
    x0, y0, x1, y1 = structure.bounding_box
    corners = ((x0, y0), (x1, y0), (x0, y1), (x1, y1))
    # a temporary marker (the foot of a staircase) is fine: it goes in the last stage
    found = list(structure.entry_candidates)
    return sorted(found, key=lambda s: (min(abs(s[0] - cx) + abs(s[1] - cy)
                                            for cx, cy in corners), s[1], s[0]))


def plan_levels(structure: Structure, marker: Site, *, seed: int = 0,
                deadline: float | None = None, sensed: bool = False,
                start: npt.NDArray[np.int64] | None = None) -> list[LayerStage]:
    """The layer stages that build ``structure`` (its full target, temporary blocks included)
    level by level from ``marker`` (and ``start``, the heights standing before, where given);
    raises :class:`NoLayerStage` with what was tried where a level cannot be built.
    ``sensed``: stages for the sensed hand-over (see
    :class:`~termesc.search.stages.layer.LayerPlanner`)."""
    target = np.asarray(structure.target, dtype=np.int64)
    heights = np.zeros_like(target) if start is None else start.copy()
    heights[marker[1], marker[0]] = 1

    def over() -> bool:
        return deadline is not None and time.perf_counter() > deadline

    stages: list[LayerStage] = []
    for level in range(1, int(target.max()) + 1):
        planner = LayerPlanner(heights, target, level, structure.open_perimeter, marker, seed,
                               over, sensed)
        stages += planner.plan()
    return stages


def to_staged(structure: Structure, layers: list[LayerStage]) -> StagedStructpath:
    """The planned layer stages as a staged structpath."""
    stages = []
    counts: dict[int, int] = {}
    for layer in layers:
        counts[layer.level] = counts.get(layer.level, 0) + 1
    seen: dict[int, int] = {}
    for layer in layers:
        seen[layer.level] = seen.get(layer.level, 0) + 1
        label = f"level {layer.level}"
        if counts[layer.level] > 1:
            label += f", part {seen[layer.level]} of {counts[layer.level]}"
        kind = "path" if layer.path is not None else "graph"
        stages.append(Stage(kind, tuple((s, layer.level) for s in layer.sites), layer.entry,
                            (layer.exit,), tuple(layer.edges),
                            tuple(layer.path) if layer.path is not None else None,
                            label=label))
    return StagedStructpath(structure, tuple(stages))


def build_stages(structure: Structure, options: CompileOptions,
                 prefer: tuple[str, int] | None = None, not_markers: Collection[Site] = (),
                 stuck: list[Stuck] | None = None, weigh: bool = True,
                 start: npt.NDArray[np.int64] | None = None
                 ) -> tuple[list[Stage], Site, str] | str:
    """The build stages of ``structure``'s full target (design and any temporary blocks),
    level by level: ``(stages, marker, note)``, or what was tried when none were found.

    With ``options.handover == "sensed"`` they are planned for the sensed hand-over
    (:func:`~termesc.search.stages.runs.plan_by_runs`: single paths from the marker whose steps
    stay walkable at the target heights); where that fails, by the layer planner for the
    barrier, and ``note`` says why. ``prefer``: the flow and parity the run planner tries
    first (the sweep pads were placed for, :mod:`termesc.search.stages.outlets`);
    ``not_markers``: sites the marker may not stand on (those pads: ways down, not in);
    ``stuck``: where given, told of each level and its sites that the sensed planner found no
    order for (from the first marker that had such a level); ``weigh``: whether the run
    planner's levels are weighed against the layer planner's (:func:`_quicker_of`, not where
    ``start`` is given); ``start``: the heights the build starts from, with the marker block
    (a later phase of a plan), where not the marker alone.
    """
    deadline = time.perf_counter() + options.time_limit_s
    tried: list[str] = []
    candidates = marker_candidates(structure)
    markers = [m for m in candidates if m not in not_markers]
    if candidates and not markers:
        return ("every height-1 site on the outer perimeter is a pad for the second level's "
                "ways down, and the marker may not stand on one")
    if not markers:
        return (f"{structure.no_entry_text()} for the marker, which must stay in sight at "
                "height 1 while stages remain")
    # sensed: stages entering at the marker on every marker first, then stages that may enter
    # away from it above the first level; last the barrier's layer planner
    modes = [(True, False), (True, True), (False, False)]
    for sensed, away in (modes if options.handover == "sensed" else modes[2:]):
        for marker in markers[:MARKERS_TRIED]:
            try:
                if sensed:
                    _, layers = plan_by_runs(np.asarray(structure.target), marker,
                                             structure.open_perimeter, deadline=deadline,
                                             prefer=prefer, stop_when_stuck=stuck is not None,
                                             away=away, start=start)
                else:
                    layers = plan_levels(structure, marker, seed=options.seed,
                                         deadline=deadline, start=start)
            except NoLayerStage as failure:
                if stuck is not None and failure.stuck is not None and not stuck:
                    stuck.append(failure.stuck)
                how = " (sensed, entering elsewhere too)" if away else " (sensed)" * sensed
                tried.append(f"marker at ({marker[0]},{marker[1]}){how}: {failure.reason}")
                if time.perf_counter() > deadline or (stuck and sensed):
                    # with ``stuck`` told, the caller adds ways down and asks again
                    return "; ".join(tried)
                continue
            if sensed and weigh and start is None:
                # the layer planner's levels get WEIGH_SHARE times as long as the run planner
                # took, at least WEIGH_MIN_S: a level it has not planned by then keeps the runs
                now_s = time.perf_counter()
                begun = deadline - options.time_limit_s
                layers = _quicker_of(structure, layers, marker, options.seed,
                                     min(deadline, now_s + max(WEIGH_SHARE * (now_s - begun),
                                                               WEIGH_MIN_S)))
            stages = list(to_staged(structure, layers).stages)
            first = marker_only(structure.target, marker) if start is None else start
            walked = trench_walked(first, stages)
            if walked:
                tried.append(f"marker at ({marker[0]},{marker[1]}): {walked}")
                continue
            note = "" if sensed or options.handover != "sensed" else _barrier_note(
                structure, stages, marker, tried[0])
            return stages, marker, note
    return tried[0] + (f" (and {len(tried) - 1} other attempt{'s' * (len(tried) != 2)})"
                       if len(tried) > 1 else "")


#: Whether the run planner's levels are weighed against the layer planner's (off: the run
#: planner's alone, for a benchmark that measures what the weighing gains).
WEIGH_LAYERS = True
#: The least time the layer planner's levels get for the weighing (on the castle they take
#: 0.7 s, and a second cut some of them off on a loaded machine).
WEIGH_MIN_S = 3.0
#: How many times the run planner's time the weighing gets (within the stages' deadline).
#: Once as long cut samurai's weighing short after the walkways got faster (611 stages,
#: 269,592 simulated steps with 10 robots, compiled in 12.9 s); twice, 416 stages and 226,930
#: steps in 17.6 s; three times, 81 stages and 148,104 steps in 23.9 s (one run each).
WEIGH_SHARE = 3.0


def _quicker_of(structure: Structure, layers: list[LayerStage], marker: Site, seed: int,
                deadline: float) -> list[LayerStage]:
    """The run planner's ``layers``, with the levels where the layer planner's stages from the
    same marker promise the quicker build put in their place (:func:`build_cost`), level by
    level from the first. Every level starts from the same heights in both plans (each level
    raises every site of the level), so their levels mix; a level is taken from the layer
    planner only where robots can run the stages so far by the sensed hand-over, and only
    where it planned the level by ``deadline``."""
    if not WEIGH_LAYERS:
        return layers
    first = marker_only(structure.target, marker)
    runs = _by_level(layers)
    chosen: list[LayerStage] = []
    # the switches before the last sweep do not depend on the stages after it: each option
    # is weighed on the open block (from the last sweep on) and itself
    opened, start = 0, first.copy()
    for level in sorted(runs):
        options = [runs[level]]
        rival = _layer_level(structure, marker, level, seed, deadline)
        # single paths only: a block ending in a branching stage can get no sweep after it,
        # and a helped plan's build is always followed by one (its removal)
        if rival is not None and _sites(rival) == _sites(runs[level]) and all(
                layer.path is not None for layer in rival):
            options.append(rival)
        best: tuple[int, list[LayerStage], int] | None = None
        for option in options:
            trial = to_staged(structure, [*chosen[opened:], *option]).stages
            switches = choose_switches(start, trial).switches
            if switches is None or (level == 1 and entries_found(first, trial)) or (
                    option is not runs[level] and trench_walked(start, trial)):
                continue
            cost = len(option) + switches.count("sweep")
            if best is None or cost < best[0]:
                last = max((k + 1 for k, w in enumerate(switches) if w == "sweep"), default=0)
                best = cost, option, last
        if best is None:
            return layers
        _, option, last = best
        chosen += option
        if last:
            # the block opened by the last sweep starts at that stage of the trial
            for layer in chosen[opened:opened + last]:
                _raise(start, layer)
            opened += last
    # the levels were chosen one by one: the mix is kept only where the whole of it is cheaper
    mixed, alone = build_cost(structure, chosen, marker), build_cost(structure, layers, marker)
    return chosen if mixed is not None and (alone is None or mixed < alone) else layers


def _layer_level(structure: Structure, marker: Site, level: int, seed: int, deadline: float
                 ) -> list[LayerStage] | None:
    """The layer planner's stages of ``level`` from the heights every level-by-level plan
    leaves below it, or None where it finds none by ``deadline``."""
    target = np.asarray(structure.target, dtype=np.int64)
    heights = np.minimum(target, level - 1)
    heights[marker[1], marker[0]] = max(int(heights[marker[1], marker[0]]), 1)
    planner = LayerPlanner(heights, target, level, structure.open_perimeter, marker, seed,
                           lambda: time.perf_counter() > deadline)
    try:
        return planner.plan()
    except NoLayerStage:
        return None


def _sites(layers: list[LayerStage]) -> list[Site]:
    return sorted(s for layer in layers for s in layer.sites)


def _raise(heights: npt.NDArray[np.int64], layer: LayerStage) -> None:
    for x, y in layer.sites:
        heights[y, x] = layer.level


def _by_level(layers: list[LayerStage]) -> dict[int, list[LayerStage]]:
    out: dict[int, list[LayerStage]] = {}
    for layer in layers:
        out.setdefault(layer.level, []).append(layer)
    return out


def build_cost(structure: Structure, layers: list[LayerStage], marker: Site) -> int | None:
    """Stages and sweeps of ``layers`` under the sensed hand-over, added up (what makes a
    staged build slow: each stage ends at its last site, which every route passes, and each
    sweep waits for one robot walking behind the others), or None where robots cannot run
    them by it (an entry away from the marker before the footprint stands, or a block with a
    branching stage that a sweep would have to walk)."""
    stages = to_staged(structure, layers).stages
    first = marker_only(structure.target, marker)
    switches = choose_switches(first, stages).switches
    if switches is None or entries_found(first, stages):
        return None
    return switches.count("sweep") + len(stages)


def _barrier_note(structure: Structure, stages: list[Stage], marker: Site, why: str) -> str:
    """Why the layer planner's stages (planned for the barrier, entering anywhere) need the
    barrier, or "" where robots can run them by the sensed hand-over all the same: their
    entries away from the marker come once the footprint stands, and the block rules allow
    switches between them (the layer planner's entries are not tried for the sensed hand-over
    by the run planner)."""
    first = marker_only(structure.target, marker)
    if not entries_found(first, stages) and choose_switches(first, stages).switches is not None:
        return ""
    return ("no plan for the sensed hand-over was found (" + why
            + "): robots must count one another at every switch (the barrier)")


def compile_staged(structure: Structure, options: CompileOptions) -> CompileResult:
    """Build ``structure`` in layer stages; the result's ``staged`` holds the plan.

    With ``options.handover == "sensed"`` the stages are planned for the sensed hand-over and
    the switches between them chosen by
    :func:`~termesc.search.stages.switches.choose_switches`; where no such plan is found the
    barrier plan is written, and the result says why (``stats["handover_note"]``).
    """
    from termesc.plans.structpath import CompilerInfo
    from termesc.search.options import CompileResult

    start = time.perf_counter()
    if not marker_candidates(structure):
        return CompileResult("infeasible", None, f"{structure.no_entry_text()} for the "
                             "marker, which must stay in sight at height 1 while stages "
                             "remain", "stages", ["stages"], time.perf_counter() - start,
                             {"stages": "auto"}, code="E550")
    built = build_stages(structure, options)
    if isinstance(built, str):
        timed_out = time.perf_counter() - start > options.time_limit_s
        # the layer planners are searches that prove nothing when they fail: they give up
        return CompileResult("gave_up", None, "no staged build found: " + built, "stages",
                             ["stages"], time.perf_counter() - start,
                             {"stages": "auto", "stage_cuts_tried": [built]},
                             code="" if timed_out else "E551")
    stages, marker, note = built
    handover = Handover()
    if options.handover == "sensed" and not note:
        first = marker_only(structure.target, marker)
        chosen = choose_switches(first, stages)
        lost = entries_found(first, stages)
        if chosen.switches is not None and not lost:
            handover = Handover("sensed", chosen.switches)
        else:
            note = lost or chosen.reason
    seconds = time.perf_counter() - start
    info = CompilerInfo("stages", seconds, options.seed,
                        {"stages": "auto", "method": "layers", "handover": handover.rule})
    staged = StagedStructpath(structure, tuple(stages), info, handover)
    stats: dict[str, Any] = {
        "stages": len(staged.stages), "levels": int(structure.target.max()),
        "marker": list(marker), "method": "layers",
        "temporary_blocks": staged.temporary_blocks, "handover": handover.rule,
        "sweeps": handover.switches.count("sweep"),
        "entries_away": sum(1 for s in stages if s.is_build and s.entry != marker)}
    if note:
        stats["handover_note"] = note
    result = CompileResult("found", None, "", "stages", ["stages"], seconds, stats)
    result.staged = staged
    return result


def compile_beyond(structure: Structure, options: CompileOptions, one_stage: CompileResult,
                   build: Build) -> CompileResult:
    """Where ``one_stage`` found no structpath: with ``options.scaffold == "auto"`` temporary
    blocks at the proven obstacle first (a single build path and its removal, format 1.1),
    then stages. The result's ``stats["account"]`` says what was tried and why it failed."""
    from termesc.search.options import CompileResult

    start = time.perf_counter()
    account: dict[str, Any] = {"one_stage": one_stage.reason}
    tried = list(one_stage.tried)
    note = ""
    if options.scaffold == "auto":
        from termesc.search.scaffold.ordering import ordering_scaffold

        tried.append("scaffold")
        found = ordering_scaffold(structure, options, build,
                                  start + min(SCAFFOLD_SHARE * options.time_limit_s,
                                              SCAFFOLD_MAX_S))
        outcomes = [c.outcome for c in found.candidates]
        account["scaffold"] = {
            "candidates": [c.to_json() for c in found.candidates],
            "proven_useless": outcomes.count("infeasible"),
            "undecided": outcomes.count("gave_up"), "stopped": found.account}
        if found.check is not None and found.check.structpath is not None:
            sp = found.check.structpath
            stats = {"scaffold": "auto", "temporary_blocks": sp.structure.temporary_count,
                     "account": account, **found.check.stats}
            return CompileResult("found", sp, "", "scaffold", tried,
                                 time.perf_counter() - start, stats)
        note = (f"; scaffolds: {len(found.candidates)} candidates, "
                f"{outcomes.count('infeasible')} proven useless by the exact compiler, "
                f"{outcomes.count('gave_up')} undecided in their time ({found.account})")
    left = max(options.time_limit_s - (time.perf_counter() - start), 1.0)
    staged = compile_staged(structure, replace(options, time_limit_s=left))
    staged.tried = [*tried, *staged.tried]
    account["stage_cuts_tried"] = staged.stats.pop("stage_cuts_tried", [])
    if staged.status != "found":
        staged.reason = f"{staged.reason} (in one stage: {one_stage.reason}{note})"
    staged.stats["one_stage"] = one_stage.reason
    staged.stats["account"] = account
    staged.seconds = time.perf_counter() - start
    return staged
