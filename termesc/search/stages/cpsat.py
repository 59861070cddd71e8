"""An exact CP-SAT model of one layer stage: orient the sites a stage raises by one block.

Every site of the stage gets one block at the same level, so every pair of neighbours in it is
walkable, and (as for graph structpaths, docs/graph-mode.md) a structpath exists if one exists
with every such pair an edge, along a topological order. The model has a boolean per pair (its
direction) and a rank per site:

* acyclic: a direction orders the ranks;
* one sink, the given last site ``sink``: every other site has a successor in the stage (else
  a robot could leave the stage from it and find the stage complete with the sink unfinished);
* a site without a predecessor in the stage must be one the walkway can feed;
* the no-sandwich rule: of two opposite neighbours at the level, not both may come first. A
  neighbour raised in an earlier stage comes first, one raised in a later stage comes last.

INFEASIBLE is a proof that no layer stage over these sites ends at ``sink``.
"""

from __future__ import annotations

from collections.abc import Collection
from typing import Any

from ortools.sat.python import cp_model

from termesc.search.interruptible import solve_interruptibly
from termesc.search.stages.tour import parity_allows
from termesc.search.stages.walkway import axes
from termesc.structure import Site, steps_within

#: Work limit of one solve in CP-SAT's deterministic time units (about seconds on a fast
#: machine; deterministic, so the same input gives the same answer on any machine).
DETERMINISTIC_LIMIT = 20.0


def orient_layer(sites: Collection[Site], *, sink: Site, before: Collection[Site],
                 later: Collection[Site], feedable: Collection[Site], seed: int = 0,
                 work_limit: float = DETERMINISTIC_LIMIT
                 ) -> tuple[str, dict[Site, list[Site]] | None]:
    """Orient the layer ``sites`` (one 4-connected set) to end at ``sink``.

    ``before``: sites already at the level (a neighbour there comes first); ``later``: sites
    that get their block at this level in a later stage (a neighbour there comes last);
    ``feedable``: sites the walkway can feed (the only ones that may lack a predecessor).
    Returns ("found", successors within the stage), ("infeasible", None) or ("gave_up", None).
    """
    inside = set(sites)
    order = sorted(inside, key=lambda s: (s[1], s[0]))
    index = {s: i for i, s in enumerate(order)}
    n = len(order)
    model = cp_model.CpModel()
    edge: dict[tuple[Site, Site], Any] = {}
    for s in order:
        for t in ((s[0] + 1, s[1]), (s[0], s[1] + 1)):
            if t in inside:
                lit = model.new_bool_var("")
                edge[(s, t)] = lit
                edge[(t, s)] = lit.negated()
    rank = [model.new_int_var(0, max(n - 1, 0), "") for _ in order]
    for (a, b), lit in edge.items():
        model.add(rank[index[a]] < rank[index[b]]).only_enforce_if(lit)
    dist = steps_within(inside, sink)
    for s in order:
        near = [t for t in _four(s) if t in inside]
        preds = [edge[(t, s)] for t in near]
        succs = [edge[(s, t)] for t in near]
        if s == sink:
            for lit in succs:
                model.add(lit == 0)
        else:
            if not succs:
                return "infeasible", None
            model.add_bool_or(succs)
        if s not in feedable:
            if not preds:
                return "infeasible", None
            model.add_bool_or(preds)
        pairs = _sandwich_pairs(s, inside, before, later)
        if pairs is None:
            return "infeasible", None
        for a, b, sides in pairs:
            if sides[0] == "before":
                model.add_bool_or([edge[(s, b)]])
            elif sides[1] == "before":
                model.add_bool_or([edge[(s, a)]])
            else:
                model.add_bool_or([edge[(s, a)], edge[(s, b)]])
    for (a, b), lit in edge.items():
        if a < b:  # hint: flow towards the sink
            model.add_hint(lit, dist.get(a, 0) > dist.get(b, 0))
    solver = _solver(work_limit, seed)
    status = solve_interruptibly(solver, model)
    if status in (cp_model.OPTIMAL, cp_model.FEASIBLE):
        succ: dict[Site, list[Site]] = {s: [] for s in order}
        for (a, b), lit in edge.items():
            if a < b:
                if solver.boolean_value(lit):
                    succ[a].append(b)
                else:
                    succ[b].append(a)
        return "found", succ
    if status == cp_model.INFEASIBLE:
        return "infeasible", None
    return "gave_up", None


def _four(s: Site) -> tuple[Site, Site, Site, Site]:
    x, y = s
    return ((x, y - 1), (x + 1, y), (x, y + 1), (x - 1, y))


def _status(c: Site, inside: Collection[Site], before: Collection[Site],
            later: Collection[Site]) -> str:
    if c in inside:
        return "inside"
    if c in before:
        return "before"
    if c in later:
        return "later"
    return "none"




def order_layer(sites: Collection[Site], *, starts: Collection[Site], ends: Collection[Site],
                before: Collection[Site], later: Collection[Site], seed: int = 0,
                work_limit: float = DETERMINISTIC_LIMIT,
                cut: Collection[frozenset[Site]] = ()
                ) -> tuple[str, list[Site] | None]:
    """A single path through the layer ``sites`` (each once), from a site of ``starts`` to a
    site of ``ends``, that keeps the no-sandwich rule: no site comes after both of its
    opposite neighbours (a neighbour in ``before`` comes first, one in ``later`` last), and
    never steps between the two neighbours of a pair in ``cut``.

    A Hamiltonian path model (a circuit through a dummy node) with a position per site.
    Returns ("found", the sites in order), ("infeasible", None) or ("gave_up", None).
    """
    inside = set(sites)
    order = sorted(inside, key=lambda s: (s[1], s[0]))
    index = {s: i for i, s in enumerate(order)}
    n = len(order)
    if not n:
        return "infeasible", None
    if not parity_allows(order, starts, ends):
        return "infeasible", None
    model = cp_model.CpModel()
    dummy = n
    arcs: list[tuple[int, int, Any]] = []
    step: dict[tuple[Site, Site], Any] = {}
    for s in order:
        for t in _four(s):
            if t in inside and (not cut or frozenset((s, t)) not in cut):
                lit = model.new_bool_var("")
                step[(s, t)] = lit
                arcs.append((index[s], index[t], lit))
    first: dict[Site, Any] = {}
    for s in starts:
        if s in inside:
            first[s] = model.new_bool_var("")
            arcs.append((dummy, index[s], first[s]))
    last: dict[Site, Any] = {}
    for s in ends:
        if s in inside:
            last[s] = model.new_bool_var("")
            arcs.append((index[s], dummy, last[s]))
    if not first or not last:
        return "infeasible", None
    if n == 1:
        only = order[0]
        return ("found", [only]) if only in first and only in last else ("infeasible", None)
    model.add_circuit(arcs)
    position = [model.new_int_var(0, n - 1, "") for _ in order]
    for (s, t), lit in step.items():
        model.add(position[index[t]] == position[index[s]] + 1).only_enforce_if(lit)
    for s, lit in first.items():
        model.add(position[index[s]] == 0).only_enforce_if(lit)
    for s in order:
        pairs = _sandwich_pairs(s, inside, before, later)
        if pairs is None:
            return "infeasible", None
        for a, b, sides in pairs:
            earlier: list[Any] = []
            for c, side in zip((a, b), sides, strict=True):
                if side == "before":
                    earlier.append(None)
                    continue
                lit = model.new_bool_var("")
                model.add(position[index[c]] < position[index[s]]).only_enforce_if(lit)
                model.add(position[index[c]] > position[index[s]]).only_enforce_if(lit.negated())
                earlier.append(lit)
            if earlier[0] is None:
                model.add(earlier[1] == 0)
            elif earlier[1] is None:
                model.add(earlier[0] == 0)
            else:
                model.add_bool_or([earlier[0].negated(), earlier[1].negated()])
    solver = _solver(work_limit, seed)
    status = solve_interruptibly(solver, model)
    if status in (cp_model.OPTIMAL, cp_model.FEASIBLE):
        placed = sorted(order, key=lambda s: solver.value(position[index[s]]))
        return "found", placed
    if status == cp_model.INFEASIBLE:
        return "infeasible", None
    return "gave_up", None


def _sandwich_pairs(s: Site, inside: Collection[Site], before: Collection[Site],
                    later: Collection[Site]) -> list[tuple[Site, Site, list[str]]] | None:
    """The opposite pairs of ``s`` the no-sandwich rule constrains, with each side's status;
    None when both sides of a pair come before ``s`` (no order can keep the rule)."""
    pairs = []
    for a, b in axes(s):
        sides = [_status(c, inside, before, later) for c in (a, b)]
        if "later" in sides or "none" in sides:
            continue
        if sides == ["before", "before"]:
            return None
        pairs.append((a, b, sides))
    return pairs


def _solver(work_limit: float, seed: int) -> cp_model.CpSolver:
    solver = cp_model.CpSolver()
    solver.parameters.max_deterministic_time = work_limit
    solver.parameters.num_workers = 1
    solver.parameters.random_seed = int(seed)
    return solver
