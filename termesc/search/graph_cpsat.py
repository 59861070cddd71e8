"""An exact CP-SAT model of graph structpaths, for hard small cases and proofs of infeasibility.

Variables: two booleans per walkable pair (an edge either way, or none) and an integer rank per
site. Constraints, each exactly a rule of MODEL.md:

* acyclic: an edge ``u -> v`` forces ``rank[u] < rank[v]`` (every DAG has such a numbering);
* one entry (fixed, or one height-1 outer-perimeter site chosen), the only site without a
  predecessor; it follows that every site is reachable from it, since a DAG's sites are reachable
  from its sources;
* every site without a successor is a height-1 outer-perimeter site;
* the no-sandwich rule, for every site ``X`` and opposite sites ``A``, ``B``: with
  ``m = min(t[X], t[A], t[B])``, booleans ``R[v]`` mark sites reachable from ``X`` through sites
  of target at least ``m``; ``R[v]`` needs a supporting predecessor ``u`` with ``R[u]`` and the
  edge ``u -> v``; since ranks fall along supports, a true ``R[v]`` is truly reachable, and any
  truly reachable site can be marked. ``R[A] or R[B]`` is required.

The trench rule does not depend on the structpath and is proved before the model is built. So
INFEASIBLE from this model is a proof that no graph structpath exists.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from ortools.sat.python import cp_model

from termesc.search.graph_rules import AXES, BoolArray, SiteGrid


@dataclass
class CpsatOutcome:
    """The orientation found, or the status and why."""

    status: str  # "found", "infeasible", "gave_up"
    out: BoolArray | None = None
    entry: int | None = None
    reason: str = ""
    stats: dict[str, Any] = field(default_factory=dict)


def _level_component(grid: SiteGrid, start: int, level: int) -> list[int]:
    """Sites walkably connected to ``start`` through sites of target at least ``level``."""
    seen = {start}
    stack = [start]
    nbr = grid.nbr
    while stack:
        cur = stack.pop()
        for d in range(4):
            nb = int(nbr[d, cur])
            if nb >= 0 and grid.walkable[d, cur] and nb not in seen \
                    and int(grid.height[nb]) >= level:
                seen.add(nb)
                stack.append(nb)
    return sorted(seen)


#: The model is not built when its no-sandwich conditions would need more reachability
#: booleans than this (the encoding grows with the square of the size).
MAX_REACH_BOOLEANS = 250_000


def _queries(grid: SiteGrid) -> list[tuple[int, tuple[int, int], int, list[int]]]:
    """Every no-sandwich condition: site, opposite pair, level, and the region it lives in."""
    found = []
    for i in range(grid.size):
        for a, b in AXES:
            ia, ib = int(grid.nbr[a, i]), int(grid.nbr[b, i])
            if ia < 0 or ib < 0:
                continue
            level = int(min(grid.height[i], grid.height[ia], grid.height[ib]))
            found.append((i, (ia, ib), level, _level_component(grid, i, level)))
    return found


def solve_cpsat(grid: SiteGrid, fixed_entry: int | None, *, time_limit_s: float,
                seed: int = 0, workers: int = 1) -> CpsatOutcome:
    """Solve the exact model; ``workers`` above 1 may change which structpath is found."""
    n = grid.size
    queries = _queries(grid)
    size = sum(len(q[3]) for q in queries)
    if size > MAX_REACH_BOOLEANS:
        return CpsatOutcome("gave_up", reason=f"CP-SAT not run: the exact model would need "
                            f"{size} reachability booleans (limit {MAX_REACH_BOOLEANS})",
                            stats={"reach_booleans": size})
    model = cp_model.CpModel()
    edge: dict[tuple[int, int], cp_model.IntVar] = {}
    for d in range(4):
        for i in np.flatnonzero(grid.walkable[d]).tolist():
            j = int(grid.nbr[d, i])
            edge[(i, j)] = model.new_bool_var(f"e{i}_{j}")
    for (i, j), var in edge.items():
        if i < j:
            model.add_bool_or([var.negated(), edge[(j, i)].negated()])
    rank = [model.new_int_var(0, max(n - 1, 0), f"r{i}") for i in range(n)]
    for (i, j), var in edge.items():
        model.add(rank[i] + 1 <= rank[j]).only_enforce_if(var)
    preds: list[list[cp_model.IntVar]] = [[] for _ in range(n)]
    succs: list[list[cp_model.IntVar]] = [[] for _ in range(n)]
    for (i, j), var in edge.items():
        succs[i].append(var)
        preds[j].append(var)
    cands = np.flatnonzero(grid.is_candidate).tolist()
    is_entry: dict[int, Any] = {}
    if fixed_entry is not None:
        is_entry[fixed_entry] = model.new_constant(1)
    else:
        for c in cands:
            is_entry[c] = model.new_bool_var(f"s{c}")
        model.add_exactly_one(list(is_entry.values()))
    for i in range(n):
        s = is_entry.get(i)
        if s is None:
            model.add_bool_or(preds[i])
        else:
            model.add_bool_or([*preds[i], s])
            for p in preds[i]:
                model.add_implication(s, p.negated())
        if not grid.is_candidate[i]:
            model.add_bool_or(succs[i])
    for i, goals, _, region in queries:
        _add_reachability(model, edge, grid, i, goals, region)
    solver = cp_model.CpSolver()
    solver.parameters.max_time_in_seconds = float(time_limit_s)
    solver.parameters.random_seed = int(seed)
    solver.parameters.num_workers = max(1, int(workers))
    status = solver.solve(model)
    stats = {"status": solver.status_name(status), "booleans": len(edge),
             "queries": len(queries), "reach_booleans": size,
             "wall_s": round(solver.wall_time, 3)}
    if status in (cp_model.OPTIMAL, cp_model.FEASIBLE):
        out = np.zeros((4, n), dtype=bool)
        for d in range(4):
            for i in np.flatnonzero(grid.walkable[d]).tolist():
                j = int(grid.nbr[d, i])
                out[d, i] = bool(solver.value(edge[(i, j)]))
        entry = fixed_entry
        if entry is None:
            entry = next(c for c, v in is_entry.items() if solver.value(v))
        return CpsatOutcome("found", out, entry, "", stats)
    if status == cp_model.INFEASIBLE:
        where = "with the fixed entry" if fixed_entry is not None else "from any entry"
        return CpsatOutcome("infeasible", None, None,
                            f"CP-SAT proved that no graph structpath exists {where} (exact model: "
                            f"{len(edge)} edge choices, {len(queries)} no-sandwich conditions)",
                            stats)
    return CpsatOutcome("gave_up", None, None,
                        f"CP-SAT: {solver.status_name(status)} after {solver.wall_time:.1f} s",
                        stats)


def _add_reachability(model: cp_model.CpModel, edge: dict[tuple[int, int], cp_model.IntVar],
                      grid: SiteGrid, x: int, goals: tuple[int, int], region: list[int]) -> None:
    """Require a goal reachable from ``x`` within ``region`` (the sites at or above the level
    that are walkably connected to ``x``)."""
    inside = set(region)
    direct = [edge[(x, g)] for g in goals if (x, g) in edge]
    reach: dict[int, Any] = {x: model.new_constant(1)}
    for v in region:
        if v != x:
            reach[v] = model.new_bool_var("")
    for v in region:
        if v == x:
            continue
        supports = []
        for d in range(4):
            u = int(grid.nbr[d, v])
            if u < 0 or u not in inside or (u, v) not in edge:
                continue
            if u == x:
                supports.append(edge[(u, v)])
                continue
            z = model.new_bool_var("")
            model.add_implication(z, reach[u])
            model.add_implication(z, edge[(u, v)])
            supports.append(z)
        model.add_bool_or(supports).only_enforce_if(reach[v])
    goal_lits = [reach[g] for g in goals if g in reach]
    model.add_bool_or([*direct, *goal_lits])

