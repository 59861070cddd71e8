"""Depth-first search for a single path, with strong pruning and restarts.

The search grows the path from an entry, one site at a time, iteratively (no recursion limit):

- the ordering rule is checked incrementally (:class:`~termesc.search.rules.OrderingTracker`);
- *forced moves*: an unvisited site with no free neighbour left must come next and last; one
  with a single free neighbour must be the exit, and only one site can be;
- the unvisited sites must stay connected to the current end (a breadth-first search, skipped
  when the old end was not a local cut point) and must still hold a site that can be last;
- candidates are tried fewest-onward-moves first (Warnsdorff), ties broken by a seeded shuffle;
- runs restart with node limits that grow fourfold, alternating direction: a forward run
  grows from an entry, a reverse run from an exit. Backwards the rule needs no pending pairs
  (:class:`~termesc.search.rules.ReverseTracker`: whether X may precede what is built is known
  at once), which prunes earlier on flat and terraced shapes. A run that finishes within its
  limit has seen every path, so "none found" is then a proof.

>>> from termesc.structure import Structure
>>> from termesc.search.rules import PathProblem
>>> out = run_dfs(PathProblem.build(Structure.from_rows([[1, 1], [1, 1]])), deadline_s=5.0)
>>> out.status, len(out.path or ())
('found', 4)
"""

from __future__ import annotations

import random
import time
from collections import deque
from dataclasses import dataclass, field
from typing import Any

from termesc.search.rules import OrderingTracker, PathProblem, ReverseTracker

FIRST_NODE_LIMIT = 4_000
GROWTH = 4


@dataclass(frozen=True)
class DfsOutcome:
    """``found`` (``path`` as site indices), ``infeasible`` (exhaustive), or ``gave_up``."""

    status: str
    path: tuple[int, ...] | None = None
    nodes: int = 0
    restarts: int = 0
    stats: dict[str, Any] = field(default_factory=dict)


class _Run:
    """One depth-first run with a node limit."""

    def __init__(self, problem: PathProblem, rank: list[float], node_limit: int | None,
                 deadline: float, reverse: bool = False) -> None:
        self.p = problem
        self.n = problem.n
        self.moves = problem.moves
        # a reverse run grows the path from its exit: steps go against the arcs, the rule is
        # checked by ReverseTracker, and the run ends at a possible entry
        self.reverse = reverse
        self.succ = [frozenset(v) for v in (problem.pred if reverse else problem.succ)]
        self.rank = rank
        self.node_limit = node_limit
        self.deadline = deadline
        self.tracker: OrderingTracker | ReverseTracker = (
            ReverseTracker if reverse else OrderingTracker)(self.n, problem.targets, problem.pairs)
        self.visited = [False] * self.n
        self.free = [len(m) for m in self.moves]  # unvisited walkable neighbours
        finals = problem.starts if reverse else problem.ends
        self.is_end = [False] * self.n
        for i in finals:
            self.is_end[i] = True
        self.ends_left = len(finals)
        # unvisited sites with at most one free neighbour (each must be next to the head, or last)
        self.low = sum(1 for f in self.free if f <= 1)
        self.path: list[int] = []
        self.nodes = 0
        self.hit_limit = False
        self.timed_out = False
        self.sites = problem.sites
        self.index = problem.index
        # each site's 3x3 neighbourhood (without itself), for the local cut-point test
        self.around: list[list[int]] = []
        for ox, oy in problem.sites:
            ring = [problem.index.get((ox + dx, oy + dy)) for dy in (-1, 0, 1)
                    for dx in (-1, 0, 1) if dx or dy]
            self.around.append([j for j in ring if j is not None])

    # -- state changes ----------------------------------------------------------------------
    def place(self, v: int) -> bool:
        if not self.tracker.place(v):
            return False
        free, visited = self.free, self.visited
        if free[v] <= 1:
            self.low -= 1
        visited[v] = True
        for u in self.moves[v]:
            free[u] -= 1
            if free[u] == 1 and not visited[u]:
                self.low += 1
        if self.is_end[v]:
            self.ends_left -= 1
        self.path.append(v)
        return True

    def unplace(self) -> None:
        v = self.path.pop()
        self.tracker.undo()
        free, visited = self.free, self.visited
        for u in self.moves[v]:
            if free[u] == 1 and not visited[u]:
                self.low -= 1
            free[u] += 1
        visited[v] = False
        if free[v] <= 1:
            self.low += 1
        if self.is_end[v]:
            self.ends_left += 1

    # -- pruning ----------------------------------------------------------------------------
    def viable(self) -> bool:
        """Whether the current partial path can still be completed (necessary conditions)."""
        head = self.path[-1]
        left = self.n - len(self.path)
        if left == 0:
            return self.is_end[head]
        if self.ends_left == 0:
            return False
        visited, free, moves, is_end = self.visited, self.free, self.moves, self.is_end
        near = 0
        for u in moves[head]:
            if not visited[u] and free[u] <= 1:
                # u can only be entered from the head: next, and then last unless it has a way on
                if free[u] == 0 and left > 1:
                    return False
                near += 1
        dead = self.low - near
        if dead > 1:
            return False
        if len(self.path) >= 2:
            old = self.path[-2]
            head_moves = moves[head]
            for u in moves[old]:
                # stranded (no way in) or a dead end that cannot be the exit
                if not visited[u] and free[u] <= 1 and u not in head_moves \
                        and (free[u] == 0 or not is_end[u]):
                    return False
            if not self._old_head_safe(old):
                return self._connected(head, left)
        return True

    def _old_head_safe(self, old: int) -> bool:
        """Removing the previous end cannot disconnect what is left if its unvisited
        neighbours (with the new end) are joined inside its 3x3 neighbourhood."""
        visited = self.visited
        head = self.path[-1]
        nbrs = [u for u in self.moves[old] if not visited[u] or u == head]
        if len(nbrs) <= 1:
            return True
        local = {j for j in self.around[old] if not visited[j] or j == head}
        seen = {nbrs[0]}
        stack = [nbrs[0]]
        while stack:
            u = stack.pop()
            for w in self.moves[u]:
                if w in local and w not in seen:
                    seen.add(w)
                    stack.append(w)
        return all(u in seen for u in nbrs)

    def _connected(self, head: int, left: int) -> bool:
        """Every unvisited site is reachable from the head through unvisited sites."""
        visited, moves = self.visited, self.moves
        seen = {head}
        queue = deque([head])
        count = 0
        while queue:
            u = queue.popleft()
            for w in moves[u]:
                if not visited[w] and w not in seen:
                    seen.add(w)
                    count += 1
                    queue.append(w)
        return count == left

    def order(self, head: int) -> list[int]:
        visited, free, rank = self.visited, self.free, self.rank
        cands = [u for u in self.moves[head] if not visited[u]]
        near = [u for u in cands if free[u] <= 1]
        allowed = self.succ[head]
        # a site that would be stranded must be taken now; so must a dead end beside the head
        # when another dead end already claims the exit
        for u in near:
            if free[u] == 0:
                return [u] if u in allowed else []
        if self.low - len(near) >= 1 and near:
            return near if len(near) == 1 and near[0] in allowed else []
        cands = [u for u in cands if u in allowed]
        tracker = self.tracker
        if isinstance(tracker, OrderingTracker):
            status, flanks = tracker.status, tracker.flanks

            def settles(u: int) -> int:
                """How many pending pairs placing u would settle (closing them keeps options)."""
                return sum(1 for pid in flanks[u] if status[pid] == 1)

            cands.sort(key=lambda u: (free[u], -settles(u), rank[u]))
        else:
            cands.sort(key=lambda u: (free[u], rank[u]))
        return cands

    # -- the search -------------------------------------------------------------------------
    def run(self, roots: list[int]) -> list[int] | None:
        frames: list[list[int]] = [roots]
        index = [0]
        tick = 0
        while frames:
            cands = frames[-1]
            i = index[-1]
            if i >= len(cands):
                frames.pop()
                index.pop()
                if self.path:
                    self.unplace()
                continue
            index[-1] = i + 1
            v = cands[i]
            self.nodes += 1
            tick += 1
            if tick >= 1024:
                tick = 0
                if time.perf_counter() > self.deadline:
                    self.timed_out = True
                    return None
            if self.node_limit is not None and self.nodes > self.node_limit:
                self.hit_limit = True
                return None
            if not self.place(v):
                continue
            if len(self.path) == self.n:
                if self.is_end[v]:
                    return list(self.path)
                self.unplace()
                continue
            if not self.viable():
                self.unplace()
                continue
            frames.append(self.order(v))
            index.append(0)
        return None


def run_dfs(problem: PathProblem, deadline_s: float, seed: int = 0,
            first_node_limit: int = FIRST_NODE_LIMIT,
            max_nodes: int | None = None,
            directions: tuple[bool, ...] = (True, False)) -> DfsOutcome:
    """Search with restarts until a path is found, the search is exhaustive, or time is up.

    ``max_nodes`` bounds the total work: unlike the time limit it gives the same answer on a
    loaded machine, so callers that want reproducible output set it (the time limit then only
    guards against slow machines). ``directions`` lists the run directions in turn (False:
    forward from an entry, True: backwards from an exit).
    """
    deadline = time.perf_counter() + deadline_s
    rng = random.Random(seed)
    limit: int | None = first_node_limit
    total = 0
    restarts = 0
    if problem.n == 1:
        return DfsOutcome("found" if problem.ends and problem.starts else "infeasible",
                          (0,) if problem.ends and problem.starts else None)
    while True:
        rank = [rng.random() for _ in range(problem.n)]
        reverse = directions[restarts % len(directions)]
        firsts = problem.ends if reverse else problem.starts
        roots = sorted(firsts, key=lambda i: (len(problem.moves[i]), rank[i]))
        assert limit is not None
        # forward runs are the weaker direction (the rule waits on the future there), so
        # they get a quarter of the limit
        run_limit = limit if reverse or len(set(directions)) == 1 \
            else max(first_node_limit, limit // GROWTH)
        if max_nodes is not None:
            run_limit = min(run_limit, max_nodes - total)
            if run_limit <= 0:
                return DfsOutcome("gave_up", None, total, restarts,
                                  {"nodes": total, "restarts": restarts})
        run = _Run(problem, rank, run_limit, deadline, reverse=reverse)
        path = run.run(roots)
        if path is not None and reverse:
            path.reverse()
        total += run.nodes
        stats: dict[str, Any] = {"nodes": total, "restarts": restarts}
        if path is not None:
            return DfsOutcome("found", tuple(path), total, restarts, stats)
        if run.timed_out:
            return DfsOutcome("gave_up", None, total, restarts, {**stats, "timed_out": True})
        if not run.hit_limit:
            stats["proof_direction"] = "reverse" if reverse else "forward"
            return DfsOutcome("infeasible", None, total, restarts, stats)
        restarts += 1
        assert limit is not None
        if restarts % len(directions) == 0:  # every direction had this limit
            limit *= GROWTH
