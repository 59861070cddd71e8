"""Structpaths that K robots build fast: ``compile --optimize build-time --robots K``.

The quality of a structpath is how long K robots take to finish with it. Starting from what
``compile`` writes by default, this search tries other designs (other entries, full
orientations, thinned graphs; :mod:`~termesc.search.optimize.designs`) with split chances that
spread robots over the work (:mod:`~termesc.search.optimize.chances`), ranks them by an analytic
estimate (:mod:`~termesc.search.optimize.estimate`) and judges them by the simulator: the
median completion time of a few seeded runs with K robots and cache distance L. The effort is a
count of designs and runs, not a time, so the same input and seed give the same structpath on
any machine; the time limit only stops the search early (the result says so).

>>> from termesc.search import CompileOptions
>>> from termesc.structure import Structure
>>> field = Structure.from_rows([[1] * 6] * 6)
>>> result = optimize_build_time(field, CompileOptions(optimize="build-time", robots=2))
>>> result.status, result.stats["optimize"]["simulated_steps"] <= \\
...     result.stats["optimize"]["baseline"]["simulated_steps"]
('found', True)
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING, Any

import numpy as np

from termesc.search.grid_rules import SiteGrid
from termesc.search.optimize.chances import Dag
from termesc.search.optimize.designs import (
    Design,
    graph_designs,
    site_weights,
    thinned,
    with_chances,
)
from termesc.search.optimize.estimate import estimated_steps

if TYPE_CHECKING:
    from termesc.search import CompileOptions, CompileResult
    from termesc.structpath import Structpath
    from termesc.structure import Structure

OBJECTIVES: tuple[str, ...] = ("build-time",)
#: Seeded simulator runs per design; the median judges it.
RUNS_PER_DESIGN = 3
#: A design whose estimate is this many times the best simulated time is not simulated.
ESTIMATE_CUTOFF = 3.0
#: Thinned variants are made of this many of the best graph designs.
THIN_BEST = 2
#: Edges tried for removal per thinned variant.
THIN_BUDGET = 400


@dataclass(frozen=True)
class Trial:
    """A design judged: its estimate and the simulated completion times (None: not finished)."""

    name: str
    structpath: Structpath
    estimate_steps: float
    runs: tuple[int | None, ...]
    lower_bound_steps: int

    @property
    def median_steps(self) -> float:
        if not self.runs:
            return math.inf
        times = sorted(math.inf if t is None else float(t) for t in self.runs)
        return times[len(times) // 2]

    def to_json(self) -> dict[str, Any]:
        median = self.median_steps
        return {
            "design": self.name,
            "kind": self.structpath.kind,
            "splits_with_chances": len({a for a, _, _ in self.structpath.probabilities or ()}),
            "estimate_steps": round(self.estimate_steps),
            "simulated_steps": None if math.isinf(median) else int(median),
            "runs": list(self.runs),
            "lower_bound_steps": self.lower_bound_steps,
            "ratio": (None if math.isinf(median) or not self.lower_bound_steps
                      else round(median / self.lower_bound_steps, 4)),
        }


def _judge(design: Design, structure: Structure, grid: SiteGrid, options: CompileOptions,
           best: float) -> Trial:
    """Estimate ``design``, and simulate it unless the estimate says it cannot win."""
    from termesc.simulate import simulate
    from termesc.simulate.bounds import structpath_bound
    from termesc.simulate.world import build_world

    document = design.structpath.to_json()
    world = build_world(document)
    k, big_l = options.robots, options.cache_distance
    bound = structpath_bound(world, robots=k, cache_distance_steps=big_l)
    pairs = np.array([(a, b) for a, ss in enumerate(world.succ) for b in ss],
                     dtype=np.int64).reshape(-1, 2)
    dag = Dag.from_edges(world.sites, pairs, world.entry)
    # the world's site order is row-major, as the grid's: chances map edge for edge
    chances = np.empty(len(dag.src))
    cum = world.cumulative
    for e, (a, b) in enumerate(zip(dag.src.tolist(), dag.dst.tolist(), strict=True)):
        options_at = world.succ[a]
        table = cum[a] if cum else None
        if table is None:
            chances[e] = 1.0 / len(options_at)
        else:
            j = options_at.index(b)
            chances[e] = table[j] - (table[j - 1] if j else 0.0)
    ring = np.zeros(world.sites)
    for x, pos in world.exit_ground_pos.items():
        ring[x] = (world.entry_ground_pos - pos) % len(world.tour)
    weights = site_weights(structure, grid, world.entry)
    estimate = estimated_steps(dag, chances, weights, ring, robots=k,
                               cache_distance_steps=big_l, entry_bound_steps=bound.entry_steps)
    estimate = max(estimate, float(bound.steps))
    if estimate > ESTIMATE_CUTOFF * best:
        return Trial(design.name, design.structpath, estimate, (), bound.steps)
    runs = []
    for i in range(RUNS_PER_DESIGN):
        report = simulate(document, robots=k, cache_distance_steps=big_l, seed=options.seed + i)
        finished = report.is_finished and report.violations_total == 0
        runs.append(report.completion_time_steps if finished else None)
    return Trial(design.name, design.structpath, estimate, tuple(runs), bound.steps)


def optimize_build_time(structure: Structure, options: CompileOptions) -> CompileResult:
    """The fastest structpath found for ``options.robots`` robots (see the module docstring).

    The result's ``stats["optimize"]`` holds the simulated time, the lower bounds and their
    ratios, the baseline (what ``compile`` writes without ``--optimize``) and every design
    judged. Verification is left to :func:`termesc.search.compile_structure`, as for every
    engine.
    """
    from termesc.search import CompileResult, _dispatch
    from termesc.simulate.bounds import structure_bound

    start = time.perf_counter()
    deadline = start + options.time_limit_s
    base = _dispatch(structure, replace(options, optimize=None))
    if base.status != "found" or base.structpath is None:
        return base
    grid = SiteGrid.from_structure(structure)
    trials: list[Trial] = []
    stopped = False

    def best_so_far() -> float:
        finished = [t.median_steps for t in trials if not math.isinf(t.median_steps)]
        return min(finished) if finished else math.inf

    def consider(design: Design) -> None:
        trials.append(_judge(design, structure, grid, options, best_so_far()))

    consider(Design(f"default ({base.engine})", base.structpath))
    if base.structpath.kind == "graph":
        consider(Design(f"default ({base.engine}) with chances",
                        with_chances(structure, grid, base.structpath)))
    for design in graph_designs(structure, grid, robots=options.robots,
                                cache_distance_steps=options.cache_distance,
                                fixed_entry=options.entry, deadline=deadline):
        if time.perf_counter() > deadline:
            stopped = True
            break
        consider(design)
    graphs = sorted((t for t in trials if t.structpath.probabilities is not None),
                    key=lambda t: (t.median_steps, t.estimate_steps))
    for trial in graphs[:THIN_BEST]:
        if time.perf_counter() > deadline:
            stopped = True
            break
        lean = thinned(structure, grid, trial.structpath, budget=THIN_BUDGET)
        if lean is not None:
            consider(Design(f"{trial.name}, thinned", with_chances(structure, grid, lean)))
    baseline = trials[0]
    best = min(trials, key=lambda t: (t.median_steps, t.estimate_steps, trials.index(t)))
    if math.isinf(best.median_steps):
        best = baseline  # nothing finished in simulation: keep what compile writes by default
    bound_any = structure_bound(structure.target, robots=options.robots,
                                cache_distance_steps=options.cache_distance,
                                entry=options.entry)
    median = best.median_steps
    summary: dict[str, Any] = {
        "objective": options.optimize,
        "robots": options.robots,
        "cache_distance_steps": options.cache_distance,
        "runs_per_design": RUNS_PER_DESIGN,
        "design": best.name,
        "simulated_steps": None if math.isinf(median) else int(median),
        "lower_bound_steps": best.lower_bound_steps,
        "ratio": best.to_json()["ratio"],
        "structure_lower_bound_steps": bound_any.steps,
        "structure_ratio": (None if math.isinf(median) or not bound_any.steps
                            else round(median / bound_any.steps, 4)),
        "baseline": baseline.to_json(),
        "speedup_over_baseline": (None if math.isinf(median) or math.isinf(
            baseline.median_steps) else round(baseline.median_steps / median, 4)),
        "designs": [t.to_json() for t in trials],
        "stopped_by_time_limit": stopped,
    }
    stats = dict(base.stats)
    stats["optimize"] = summary
    structpath = _stamped(best.structpath, options, best.name, time.perf_counter() - start)
    return CompileResult("found", structpath, reason="", engine="optimize",
                         tried=[*base.tried, "optimize"], seconds=time.perf_counter() - start,
                         stats=stats)


def _stamped(structpath: Structpath, options: CompileOptions, design: str,
             seconds: float) -> Structpath:
    from termesc import __version__
    from termesc.structpath import CompilerInfo

    info_options: dict[str, Any] = {"optimize": options.optimize, "robots": options.robots,
                                    "cache_distance": options.cache_distance, "design": design}
    if options.entry is not None:
        info_options["entry"] = list(options.entry)
    return replace(structpath, compiler=CompilerInfo(__version__, "optimize", seconds,
                                                     options.seed, info_options))
