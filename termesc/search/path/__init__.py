"""Single-path compilation: static proofs, then engines from a registry, one interface.

Every engine is a function ``(problem, time_limit_s, options) -> EngineOutcome`` registered by
name in :data:`ENGINES` (looked up lazily, so that only ``cpsat`` imports ortools, and only when
used). ``solver="auto"`` runs the static proofs, the constructive orders, the DFS with a share of
the time, then CP-SAT with the rest. Every path an engine offers is checked with
:func:`~termesc.search.rules.path_violation` before it is returned.

>>> from termesc.search import CompileOptions
>>> from termesc.structure import Structure
>>> r = compile_path(Structure.from_rows([[1, 1, 1]]), CompileOptions(mode="path"))
>>> r.status, r.engine, r.structpath.path
('found', 'constructive', ((0, 0), (1, 0), (2, 0)))
>>> compile_path(Structure.from_rows([[2, 1, 2]]), CompileOptions(mode="path")).reason[:20]
'no site can be last:'
"""

from __future__ import annotations

import importlib
import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING, Any, cast

from termesc.errors import TermescError, UsageError
from termesc.search.path.checks import CHEAP_CHECKS, DIRECTED_CHECKS, first_proof
from termesc.search.rules import PathProblem, path_violation

if TYPE_CHECKING:
    from termesc.search import CompileOptions, CompileResult, Status
    from termesc.structure import Structure

#: In auto mode the DFS may use this share of the time left, and at most four times
#: ``AUTO_DFS_BASE_S + AUTO_DFS_PER_SITE_S * sites``, before CP-SAT takes over (the backward
#: DFS settles most structures; CP-SAT is the second opinion for what it cannot finish).
AUTO_DFS_SHARE = 0.6
AUTO_DFS_BASE_S = 0.3
AUTO_DFS_PER_SITE_S = 0.001
#: ... and at most this many nodes (plus ``AUTO_DFS_NODES_PER_SITE`` per site): a work bound
#: gives the same answer on a busy machine, the time bound only guards a slow one.
AUTO_DFS_NODES = 100_000
AUTO_DFS_NODES_PER_SITE = 400


@dataclass(frozen=True)
class EngineOutcome:
    """What one engine concluded. ``path`` is a list of site indices of the problem."""

    status: str  # "found", "infeasible" (a proof), or "gave_up"
    path: tuple[int, ...] | None = None
    reason: str = ""
    stats: dict[str, Any] = field(default_factory=dict)


Engine = Callable[[PathProblem, float, "CompileOptions"], EngineOutcome]

#: engine name -> "module:function" (imported on first use)
ENGINES: dict[str, str] = {
    "constructive": "termesc.search.path:run_constructive",
    "dfs": "termesc.search.path:run_dfs_engine",
    "cpsat": "termesc.search.path.cpsat:run_cpsat",
}
SOLVERS: tuple[str, ...] = ("auto", *ENGINES)


def engine(name: str) -> Engine:
    """The engine registered as ``name``; :class:`UsageError` (E503) for an unknown one."""
    if name not in ENGINES:
        raise UsageError("E503", f"unknown solver {name!r}; choose one of {', '.join(SOLVERS)}")
    module, func = ENGINES[name].split(":")
    found: Engine = getattr(importlib.import_module(module), func)
    return found


def run_constructive(problem: PathProblem, time_limit_s: float,
                     options: CompileOptions) -> EngineOutcome:
    """Serpentines and other fixed orders, the first one that keeps every rule."""
    from termesc.search.path.constructive import candidates

    tried = 0
    structure = problem.structure
    for family, order in candidates(structure):
        tried += 1
        if path_violation(structure, order, problem.fixed_entry, problem.fixed_exit) is None:
            return EngineOutcome("found", tuple(problem.index[s] for s in order),
                                 f"{family} order", {"candidates": tried, "family": family})
    return EngineOutcome("gave_up", None, f"constructive: none of {tried} serpentine or ring "
                         "orders keeps every rule", {"candidates": tried})


def run_dfs_engine(problem: PathProblem, time_limit_s: float,
                   options: CompileOptions) -> EngineOutcome:
    """The restarting depth-first search of :mod:`termesc.search.path.dfs`."""
    from termesc.search.path.dfs import run_dfs

    max_nodes = None
    if options.solver == "auto":
        max_nodes = AUTO_DFS_NODES + AUTO_DFS_NODES_PER_SITE * problem.n
    out = run_dfs(problem, time_limit_s, seed=options.seed, max_nodes=max_nodes)
    if out.status == "found":
        return EngineOutcome("found", out.path, "", out.stats)
    if out.status == "infeasible":
        where = ("backwards from every possible exit"
                 if out.stats.get("proof_direction") == "reverse"
                 else "from every possible entry")
        return EngineOutcome("infeasible", None,
                             f"exhaustive search {where} ({out.nodes} nodes): no partial path "
                             "completes without breaking a rule", out.stats)
    return EngineOutcome("gave_up", None, f"DFS: {out.nodes} nodes in {out.restarts + 1} runs "
                         "without a path", out.stats)


def _result(structure: Structure, options: CompileOptions, status: str, *, engine_name: str,
            path: tuple[int, ...] | None, problem: PathProblem, reason: str, tried: list[str],
            start: float, stats: dict[str, Any]) -> CompileResult:
    from termesc import __version__
    from termesc.search import CompileResult
    from termesc.structpath import CompilerInfo, Structpath

    seconds = time.perf_counter() - start
    structpath = None
    if path is not None:
        sites = problem.to_sites(path)
        violation = path_violation(structure, sites, problem.fixed_entry, problem.fixed_exit)
        if violation is not None:
            raise TermescError("E609", f"internal error: engine {engine_name} offered a path "
                               f"that breaks a rule: {violation}")
        info_options: dict[str, Any] = {"mode": "path", "solver": options.solver}
        if problem.fixed_entry is not None:
            info_options["entry"] = list(problem.fixed_entry)
        if problem.fixed_exit is not None:
            info_options["exit"] = list(problem.fixed_exit)
        info = CompilerInfo(__version__, engine_name, seconds, options.seed, info_options)
        structpath = Structpath.from_path(structure, sites, info)
    return CompileResult(cast("Status", status), structpath, reason, engine_name, tried,
                         seconds, stats)


def compile_path(structure: Structure, options: CompileOptions) -> CompileResult:
    """Find a single path for ``structure``, prove that none exists, or say what was tried."""
    start = time.perf_counter()
    deadline = start + options.time_limit_s
    if options.solver not in SOLVERS:
        engine(options.solver)  # raises the usage error
    problem = PathProblem.build(structure, options.entry, options.exit)
    tried = ["static"]
    stats: dict[str, Any] = {"sites": problem.n}
    proof = first_proof(problem, CHEAP_CHECKS)
    if proof is not None:
        return _result(structure, options, "infeasible", engine_name="static", path=None,
                       problem=problem, reason=proof, tried=tried, start=start, stats=stats)
    names = list(ENGINES) if options.solver == "auto" else [options.solver]
    notes: list[str] = []
    directed_checked = False
    for name in names:
        if name != "constructive" and not directed_checked:
            # the proofs over directed steps cost more; a constructive path makes them moot
            directed_checked = True
            proof = first_proof(problem, DIRECTED_CHECKS)
            if proof is not None:
                return _result(structure, options, "infeasible", engine_name="static",
                               path=None, problem=problem, reason=proof, tried=tried,
                               start=start, stats=stats)
        left = deadline - time.perf_counter()
        if left <= 0:
            notes.append(f"{name}: not run, no time left")
            break
        budget = left
        if options.solver == "auto" and name == "dfs":
            # the node bound decides; this time bound is generous and only guards slow machines
            budget = max(0.05, min(left * AUTO_DFS_SHARE,
                                   4 * (AUTO_DFS_BASE_S + AUTO_DFS_PER_SITE_S * problem.n)))
        tried.append(name)
        out = engine(name)(problem, budget, options)
        stats[name] = out.stats
        if out.status in ("found", "infeasible"):
            return _result(structure, options, out.status, engine_name=name, path=out.path,
                           problem=problem, reason=out.reason, tried=tried, start=start,
                           stats=stats)
        notes.append(out.reason)
    left = deadline - time.perf_counter()
    if options.solver == "auto" and "dfs" in tried and left > AUTO_DFS_BASE_S:
        # CP-SAT gave up early (or was not run on a huge model): the DFS gets the rest
        tried.append("dfs")
        out = run_dfs_engine(problem, left, replace(options, seed=options.seed + 1,
                                                    solver="dfs"))
        stats["dfs_again"] = out.stats
        if out.status in ("found", "infeasible"):
            return _result(structure, options, out.status, engine_name="dfs", path=out.path,
                           problem=problem, reason=out.reason, tried=tried, start=start,
                           stats=stats)
        notes.append(out.reason.replace("DFS:", "DFS again:"))
    if not directed_checked:
        proof = first_proof(problem, DIRECTED_CHECKS)
        if proof is not None:
            return _result(structure, options, "infeasible", engine_name="static", path=None,
                           problem=problem, reason=proof, tried=tried, start=start,
                           stats=stats)
    reason = (f"no path found within {options.time_limit_s:g} s: static proofs found nothing; "
              + "; ".join(notes))
    return _result(structure, options, "gave_up", engine_name=tried[-1], path=None,
                   problem=problem, reason=reason, tried=tried, start=start, stats=stats)
