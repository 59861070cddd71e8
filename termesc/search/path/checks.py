"""Cheap static proofs that no single path exists; each returns a reason, or None.

They run before any search. Every one is a necessary condition of docs/robot-model.md's rules, so a
reason is a proof. :func:`first_proof` runs them in order, cheapest first.

>>> from termesc.structure import Structure
>>> from termesc.search.rules import PathProblem
>>> first_proof(PathProblem.build(Structure.from_rows([[1, 3, 1]])))[:56]
'the |dh|<=1 graph is disconnected: sites (0,0) and (1,0)'
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable

from termesc.search.rules import PathProblem, fmt, has_opposite_sites, trench_site

Check = Callable[[PathProblem], "str | None"]


def _colour(problem: PathProblem, i: int) -> int:
    x, y = problem.sites[i]
    return (x + y) % 2


def no_entry(problem: PathProblem) -> str | None:
    """No height-1 outer-perimeter site (or the fixed entry cannot start a path)."""
    if not problem.structure.entry_candidates:
        return problem.structure.no_entry_text()
    if not problem.starts:
        return f"the fixed entry {fmt(problem.fixed_entry or (0, 0))} cannot start a path"
    return None


def trench(problem: PathProblem) -> str | None:
    """A trench makes every structpath unsafe (condition 5)."""
    return trench_site(problem.structure)


def disconnected(problem: PathProblem) -> str | None:
    """The walkable graph (4-adjacent, |dh| <= 1) must be connected."""
    n = problem.n
    seen = [False] * n
    seen[0] = True
    queue = deque([0])
    while queue:
        u = queue.popleft()
        for v in problem.moves[u]:
            if not seen[v]:
                seen[v] = True
                queue.append(v)
    if all(seen):
        return None
    # name a cliff between the two parts: adjacent sites, one reached and one not
    structure = problem.structure
    for i, s in enumerate(problem.sites):
        if not seen[i]:
            continue
        for nb in structure.neighbours(s):
            j = problem.index[nb]
            if not seen[j]:
                gap = abs(problem.targets[i] - problem.targets[j])
                return (f"the |dh|<=1 graph is disconnected: sites {fmt(s)} and {fmt(nb)} are "
                        f"neighbours {gap} apart in height, and no walkable route joins them")
    unseen = problem.sites[seen.index(False)]
    return f"the |dh|<=1 graph is disconnected: {fmt(unseen)} cannot be reached"


def no_last_site(problem: PathProblem) -> str | None:
    """The last site is placed after all its neighbours: it must not be flanked."""
    if problem.ends:
        return None
    if problem.fixed_exit is not None:
        site = problem.fixed_exit
        if site not in problem.structure.entry_candidates:
            return f"the fixed exit {fmt(site)} is not a height-1 outer-perimeter site"
        return (f"the fixed exit {fmt(site)} cannot be last: it is flanked on opposite sides, "
                "and the last site is placed after both flankers")
    return ("no site can be last: every height-1 outer-perimeter site is flanked on opposite "
            "sides, and the last site of a path is placed after both flankers")


def single_site_ends(problem: PathProblem) -> str | None:
    """A path of two or more sites needs distinct start and end sites."""
    if problem.n == 1:
        return None
    if len(problem.starts) == 1 and set(problem.ends) == set(problem.starts):
        site = problem.sites[problem.starts[0]]
        return f"only {fmt(site)} can begin or end the path, and a path needs both"
    return None


def chessboard(problem: PathProblem) -> str | None:
    """Consecutive sites alternate colours, so counts differ by <= 1 and the ends match."""
    n = problem.n
    if n == 1:
        return None
    dark = sum(1 for i in range(n) if _colour(problem, i) == 0)
    light = n - dark
    if abs(dark - light) > 1:
        return (f"chessboard colours: {dark} dark vs {light} light sites, a path needs a "
                "difference of at most 1")
    if dark != light:
        major = 0 if dark > light else 1
        name = "dark" if major == 0 else "light"
        counts = f"chessboard colours: {max(dark, light)} {name} vs {min(dark, light)} others"
        if not any(_colour(problem, i) == major for i in problem.starts):
            if problem.fixed_entry is not None:
                return (f"{counts}, so the path must start on a {name} site, and the fixed "
                        f"entry {fmt(problem.fixed_entry)} is not one")
            return (f"{counts}, so the path must start on a {name} site, and no possible "
                    "entry is one")
        if not any(_colour(problem, i) == major for i in problem.ends):
            if problem.fixed_exit is not None:
                return (f"{counts}, so the path must end on a {name} site, and the fixed exit "
                        f"{fmt(problem.fixed_exit)} is not one")
            return (f"{counts}, so the path must end on a {name} site, and no site that can be "
                    "last is one")
        return None
    start_colours = {_colour(problem, i) for i in problem.starts}
    end_colours = {_colour(problem, i) for i in problem.ends}
    if not any(1 - c in end_colours for c in start_colours):
        fixed = [f"{label} {fmt(site)}" for label, site in
                 (("fixed entry", problem.fixed_entry), ("fixed exit", problem.fixed_exit))
                 if site is not None]
        which = f" (with the {' and '.join(fixed)})" if fixed else ""
        return (f"chessboard colours: {dark} dark and {light} light sites, so the ends must "
                f"differ in colour, and every possible entry and exit{which} has the same "
                "colour")
    return None


def dead_ends(problem: PathProblem) -> str | None:
    """A site with one walkable neighbour must be an end of the path; there are two ends."""
    if problem.n == 1:
        return None
    forced = [i for i in range(problem.n) if len(problem.moves[i]) == 1]
    starts, ends = set(problem.starts), set(problem.ends)
    for i in forced:
        if i not in starts and i not in ends:
            site = problem.sites[i]
            nb = problem.sites[problem.moves[i][0]]
            return (f"dead end at {fmt(site)}: its only walkable neighbour is {fmt(nb)}, so the "
                    f"path must begin or end there, and {_why_not_end(problem, i)}")
    if len(forced) > 2:
        named = ", ".join(fmt(problem.sites[i]) for i in forced[:4])
        return (f"{len(forced)} dead ends ({named}{', ...' if len(forced) > 4 else ''}): each "
                "has one walkable neighbour and must be an end, and a path has two ends")
    if len(forced) == 2:
        a, b = forced
        if not ((a in starts and b in ends) or (b in starts and a in ends)):
            return (f"dead ends at {fmt(problem.sites[a])} and {fmt(problem.sites[b])} must be "
                    "the two ends, and they cannot be an entry and an exit")
    return None


def _why_not_end(problem: PathProblem, i: int) -> str:
    site = problem.sites[i]
    structure = problem.structure
    if site not in structure.entry_candidates:
        return "it is not a height-1 outer-perimeter site"
    if has_opposite_sites(structure, site):
        return "it cannot be the entry (fixed elsewhere) nor last (flanked on opposite sides)"
    return "the fixed entry and exit are elsewhere"


def cut_sites(problem: PathProblem) -> str | None:
    """A path passes a cut site once: removing it may leave at most two parts, and then each
    part must hold one end of the path."""
    n = problem.n
    if n <= 2:
        return None
    moves = problem.moves
    disc = [-1] * n
    low = [0] * n
    finish = [0] * n
    parent = [-1] * n
    order: list[int] = []
    clock = 0
    disc[0] = low[0] = clock
    order.append(0)
    stack: list[tuple[int, int]] = [(0, 0)]
    while stack:  # iterative depth-first search with discovery and finish times
        u, i = stack[-1]
        if i < len(moves[u]):
            stack[-1] = (u, i + 1)
            v = moves[u][i]
            if disc[v] < 0:
                clock += 1
                disc[v] = low[v] = clock
                parent[v] = u
                order.append(v)
                stack.append((v, 0))
            elif v != parent[u]:
                low[u] = min(low[u], disc[v])
        else:
            stack.pop()
            finish[u] = clock
            if parent[u] >= 0:
                low[parent[u]] = min(low[parent[u]], low[u])
    starts_before = [0] * (n + 1)
    ends_before = [0] * (n + 1)
    is_start, is_end = set(problem.starts), set(problem.ends)
    for k, u in enumerate(order):  # ends counted along discovery order, for subtree sums
        starts_before[k + 1] = starts_before[k] + (u in is_start)
        ends_before[k + 1] = ends_before[k] + (u in is_end)
    total_starts, total_ends = starts_before[n], ends_before[n]

    def in_subtree(c: int) -> tuple[int, int]:
        return (starts_before[finish[c] + 1] - starts_before[disc[c]],
                ends_before[finish[c] + 1] - ends_before[disc[c]])

    children: list[list[int]] = [[] for _ in range(n)]
    for v in range(n):
        if parent[v] >= 0:
            children[parent[v]].append(v)
    for u in range(n):
        if parent[u] < 0:
            cut_children = children[u]
        else:
            cut_children = [c for c in children[u] if low[c] >= disc[u]]
        parts = [in_subtree(c) for c in cut_children]
        if parent[u] >= 0 and cut_children:
            inside = [sum(p[0] for p in parts), sum(p[1] for p in parts)]
            rest = (total_starts - inside[0] - (u in is_start),
                    total_ends - inside[1] - (u in is_end))
            parts.append(rest)
        if len(parts) < 2:
            continue
        site = fmt(problem.sites[u])
        if len(parts) > 2:
            return (f"cut site {site}: removing it leaves {len(parts)} separate parts, and a "
                    "path passes through it once, so it can join only two")
        (s1, e1), (s2, e2) = parts
        if not ((s1 and e2) or (s2 and e1)):
            return (f"cut site {site}: the path crosses it once, so one of the two parts it "
                    "separates holds the entry and the other the exit, and no such pair of "
                    "sites exists")
    return None


def forced_steps(problem: PathProblem) -> str | None:
    """Directed steps (:func:`~termesc.search.rules.step_allowed`), propagated to a fixpoint.

    A site that cannot end the path needs a successor; if only one step leaves it, that step is
    taken, so no other site can step to the same successor (and the same for predecessors).
    A site left with no way out, or no way in, proves that no path exists.
    """
    n = problem.n
    if n == 1:
        return None
    succ = [set(v) for v in problem.succ]
    pred = [set(v) for v in problem.pred]
    can_start, can_end = set(problem.starts), set(problem.ends)
    forced = False
    work = list(range(n))
    queued = [True] * n
    while work:
        x = work.pop()
        queued[x] = False
        site = problem.sites[x]
        if not succ[x] and x not in can_end:
            how = "once the forced steps are followed" if forced else "at all"
            return (f"{fmt(site)} cannot be left {how}: every step from it breaks the height or "
                    "no-sandwich rule, and it cannot be last")
        if not pred[x] and x not in can_start:
            how = "once the forced steps are followed" if forced else "at all"
            return (f"{fmt(site)} cannot be entered {how}: every step into it breaks the height "
                    "or no-sandwich rule, and it cannot be the entry")
        changed: set[int] = set()
        if len(succ[x]) == 1 and x not in can_end:
            (y,) = succ[x]
            if len(pred[y]) > 1:
                for z in pred[y] - {x}:
                    succ[z].discard(y)
                    changed.add(z)
                pred[y] = {x}
                changed.add(y)
            if x in succ[y] and n > 2:  # a two-site cycle
                succ[y].discard(x)
                pred[x].discard(y)
                changed.update((x, y))
        if len(pred[x]) == 1 and x not in can_start:
            (w,) = pred[x]
            if len(succ[w]) > 1:
                for z in succ[w] - {x}:
                    pred[z].discard(w)
                    changed.add(z)
                succ[w] = {x}
                changed.add(w)
            if x in pred[w] and n > 2:
                pred[w].discard(x)
                succ[x].discard(w)
                changed.update((x, w))
        if changed:
            forced = True
        for z in changed:
            if not queued[z]:
                queued[z] = True
                work.append(z)
    return None


#: The cheap proofs, run before anything else.
CHEAP_CHECKS: tuple[Check, ...] = (no_entry, trench, disconnected, no_last_site,
                                   single_site_ends, chessboard, dead_ends, cut_sites)
#: Proofs that need the directed steps; run after the constructive orders had their chance.
DIRECTED_CHECKS: tuple[Check, ...] = (forced_steps,)
CHECKS: tuple[Check, ...] = CHEAP_CHECKS + DIRECTED_CHECKS


def first_proof(problem: PathProblem, checks: tuple[Check, ...] = CHECKS) -> str | None:
    """The reason from the first check that proves no single path exists, or None."""
    for check in checks:
        reason = check(problem)
        if reason is not None:
            return reason
    return None
