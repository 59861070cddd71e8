"""The rules a compiled path must satisfy, and the shared helpers the engines search with.

The robot model's no-sandwich rule, for a site X with opposite neighbours A and B (both sites) and
``m = min(t[X], t[A], t[B])``: one of A, B must be reachable from X through sites whose targets
are all at least ``m``. On a single path "reachable" means *later on the path, with no site lower
than m in between*. This module gives three views of that one rule:

- :func:`opposite_pairs` lists the (X, A, B, m) constraints of a structure;
- :func:`path_violation` checks a whole path (vectorised; used on every candidate an engine
  offers, and on 10,000-site paths in milliseconds);
- :class:`OrderingTracker` checks it incrementally while a path grows site by site and can undo
  the last step (the DFS uses it; a graph search can too).

:class:`PathProblem` indexes a structure once (sites as integers, walkable neighbours, the pairs,
the sites where a path may start and end) so that engines do not touch numpy in inner loops.

>>> from termesc.structure import Structure
>>> s = Structure.from_rows([[1, 1, 1], [1, 1, 1]])
>>> path_violation(s, [(0, 0), (1, 0), (2, 0), (2, 1), (1, 1), (0, 1)]) is None
True
>>> path_violation(s, [(0, 0), (0, 1), (1, 1), (2, 1), (2, 0), (1, 0)])
'site (1,0) is placed after both (0,0) and (2,0) at level 1 (no-sandwich rule)'
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from termesc.structure import Site, Structure

#: One constraint of the no-sandwich rule: site X, its opposite neighbours A and B, level m.
Pair = tuple[int, int, int, int]


def fmt(site: Site) -> str:
    """``(x,y)``, the way reasons and messages name a site."""
    return f"({site[0]},{site[1]})"


def can_step(structure: Structure, a: Site, b: Site) -> bool:
    """Whether a path may go from ``a`` to ``b``: 4-adjacent sites whose targets differ by <= 1."""
    if abs(a[0] - b[0]) + abs(a[1] - b[1]) != 1:
        return False
    if not (structure.is_site(a) and structure.is_site(b)):
        return False
    return abs(structure.height(a) - structure.height(b)) <= 1


def opposite_pairs(structure: Structure) -> list[tuple[Site, Site, Site, int]]:
    """Every (X, A, B, m): A and B opposite site neighbours of X, m the lowest of the three targets.

    >>> opposite_pairs(Structure.from_rows([[1, 2, 1]]))
    [((1, 0), (0, 0), (2, 0), 1)]
    """
    t = structure.target.tolist()
    depth, width = structure.depth, structure.width
    out: list[tuple[Site, Site, Site, int]] = []
    for x, y in structure.sites:
        h = t[y][x]
        if 0 < y < depth - 1 and t[y - 1][x] > 0 and t[y + 1][x] > 0:
            out.append(((x, y), (x, y - 1), (x, y + 1), min(h, t[y - 1][x], t[y + 1][x])))
        if 0 < x < width - 1 and t[y][x - 1] > 0 and t[y][x + 1] > 0:
            out.append(((x, y), (x - 1, y), (x + 1, y), min(h, t[y][x - 1], t[y][x + 1])))
    return out


def has_opposite_sites(structure: Structure, site: Site) -> bool:
    """Whether ``site`` has sites on two opposite sides (then it can never be the last site)."""
    x, y = site
    return (structure.is_site((x, y - 1)) and structure.is_site((x, y + 1))) or (
        structure.is_site((x - 1, y)) and structure.is_site((x + 1, y))
    )


def can_end(structure: Structure, site: Site) -> bool:
    """Whether a single path may end at ``site``: a height-1 outer-perimeter site that is not
    flanked on opposite sides (the last site would be placed after both of its flankers)."""
    if site not in structure.entry_candidates:
        return False
    return structure.site_count == 1 or not has_opposite_sites(structure, site)


def path_violation(structure: Structure, path: Sequence[Site],
                   entry: Site | None = None, exit: Site | None = None) -> str | None:
    """The first rule a single path breaks, as a sentence, or None when it satisfies them all.

    Checks: every site exactly once, 4-adjacent steps with |dh| <= 1, a height-1 outer-perimeter
    start and end (and the fixed ``entry``/``exit`` if given), no trench, the no-sandwich rule.
    """
    sites = structure.sites
    n = len(sites)
    if len(path) != n:
        return f"the path has {len(path)} sites, the structure {n}"
    target = structure.target
    pos = np.full(target.shape, -1, dtype=np.int64)
    arr = np.asarray(path, dtype=np.int64).reshape(n, 2)
    xs, ys = arr[:, 0], arr[:, 1]
    if (xs < 0).any() or (ys < 0).any() or (xs >= structure.width).any() \
            or (ys >= structure.depth).any():
        return "the path leaves the height map"
    t_path = target[ys, xs]
    if (t_path <= 0).any():
        i = int(np.argmax(t_path <= 0))
        return f"{fmt(path[i])} is not a site"
    pos[ys, xs] = np.arange(n)
    if int((pos >= 0).sum()) != n:
        return "the path visits a site twice"
    if n > 1:
        step = np.abs(np.diff(xs)) + np.abs(np.diff(ys))
        if (step != 1).any():
            i = int(np.argmax(step != 1))
            return f"{fmt(path[i])} and {fmt(path[i + 1])} are not 4-adjacent"
        dh = np.abs(np.diff(t_path))
        if (dh > 1).any():
            i = int(np.argmax(dh > 1))
            return f"height step of {int(dh[i])} from {fmt(path[i])} to {fmt(path[i + 1])}"
    first, last = (int(xs[0]), int(ys[0])), (int(xs[-1]), int(ys[-1]))
    if first not in structure.entry_candidates:
        return f"the path starts at {fmt(first)}, not a height-1 outer-perimeter site"
    if last not in structure.entry_candidates:
        return f"the path ends at {fmt(last)}, not a height-1 outer-perimeter site"
    if entry is not None and first != entry:
        return f"the path starts at {fmt(first)}, not at the fixed entry {fmt(entry)}"
    if exit is not None and last != exit:
        return f"the path ends at {fmt(last)}, not at the fixed exit {fmt(exit)}"
    trench = trench_site(structure)
    if trench is not None:
        return trench
    return _sandwich_violation(structure, path, pos, t_path)


def _sandwich_violation(structure: Structure, path: Sequence[Site],
                        pos: np.ndarray, t_path: np.ndarray) -> str | None:
    target = structure.target
    pad_t = np.pad(target, 1)
    pad_pos = np.pad(pos, 1, constant_values=-1)
    lows: dict[int, np.ndarray] = {}
    core = (slice(1, -1), slice(1, -1))
    for (ay, ax), (by, bx) in (((0, 1), (2, 1)), ((1, 0), (1, 2))):
        a_pos = pad_pos[ay:ay + target.shape[0], ax:ax + target.shape[1]]
        b_pos = pad_pos[by:by + target.shape[0], bx:bx + target.shape[1]]
        a_t = pad_t[ay:ay + target.shape[0], ax:ax + target.shape[1]]
        b_t = pad_t[by:by + target.shape[0], bx:bx + target.shape[1]]
        mask = (pad_pos[core] >= 0) & (a_pos >= 0) & (b_pos >= 0)
        if not mask.any():
            continue
        x_pos = pos[mask]
        pa, pb = a_pos[mask], b_pos[mask]
        m = np.minimum(np.minimum(target[mask], a_t[mask]), b_t[mask])
        ok = np.zeros(len(x_pos), dtype=bool)
        for level in np.unique(m).tolist():
            sel = m == level
            if level not in lows:
                lows[level] = np.cumsum(t_path < level)
            low = lows[level]
            xp, ap, bp = x_pos[sel], pa[sel], pb[sel]
            reach_a = (ap > xp) & (low[ap] == low[xp])
            reach_b = (bp > xp) & (low[bp] == low[xp])
            ok[sel] = reach_a | reach_b
        if not ok.all():
            i = int(np.argmax(~ok))
            xp, ap, bp, level = int(x_pos[i]), int(pa[i]), int(pb[i]), int(m[i])
            x_site, a_site, b_site = path[xp], path[ap], path[bp]
            if ap < xp and bp < xp:
                return (f"site {fmt(x_site)} is placed after both {fmt(a_site)} and "
                        f"{fmt(b_site)} at level {level} (no-sandwich rule)")
            return (f"site {fmt(x_site)} reaches neither {fmt(a_site)} nor {fmt(b_site)} along "
                    f"the path without dipping below level {level} (no-sandwich rule)")
    return None


def trench_site(structure: Structure) -> str | None:
    """A trench (a site flanked on opposite sides by sites more than 2 higher), or None.

    >>> trench_site(Structure.from_rows([[4, 1, 4]]))
    'trench at (1,0): flanked by (0,0) and (2,0) 3 and 3 higher'
    """
    t = np.pad(structure.target, 1)
    core = t[1:-1, 1:-1]
    for (dx, dy) in ((0, 1), (1, 0)):
        before = t[1 - dy:t.shape[0] - 1 - dy, 1 - dx:t.shape[1] - 1 - dx]
        after = t[1 + dy:t.shape[0] - 1 + dy or None, 1 + dx:t.shape[1] - 1 + dx or None]
        mask = (core > 0) & (before > 0) & (after > 0) & (before - core > 2) & (after - core > 2)
        if mask.any():
            ys, xs = np.nonzero(mask)
            x, y = int(xs[0]), int(ys[0])
            a, b = (x - dx, y - dy), (x + dx, y + dy)
            h = int(core[y, x])
            return (f"trench at {fmt((x, y))}: flanked by {fmt(a)} and {fmt(b)} "
                    f"{structure.height(a) - h} and {structure.height(b) - h} higher")
    return None


@dataclass(frozen=True, eq=False)
class PathProblem:
    """A structure indexed for search: sites 0..n-1 in row-major order.

    ``moves[i]``: walkable neighbours of site i (4-adjacent, |dh| <= 1), in N, E, S, W order.
    ``succ[i]``/``pred[i]``: the directed steps the rule allows (:func:`step_allowed`).
    ``starts``/``ends``: sites a path may begin/end at (fixed entry and exit honoured).
    ``pairs``: the no-sandwich constraints as (x, a, b, m) site indices.
    """

    structure: Structure
    sites: tuple[Site, ...]
    index: dict[Site, int]
    targets: tuple[int, ...]
    moves: tuple[tuple[int, ...], ...]
    pairs: tuple[Pair, ...]
    starts: tuple[int, ...]
    ends: tuple[int, ...]
    fixed_entry: Site | None
    fixed_exit: Site | None

    @classmethod
    def build(cls, structure: Structure, entry: Site | None = None,
              exit: Site | None = None) -> PathProblem:
        sites = structure.sites
        index = {s: i for i, s in enumerate(sites)}
        grid = structure.target.tolist()
        targets = tuple(grid[y][x] for x, y in sites)
        depth, width = structure.depth, structure.width
        move_lists: list[tuple[int, ...]] = []
        for i, (x, y) in enumerate(sites):
            h = targets[i]
            near = []
            for dx, dy in ((0, -1), (1, 0), (0, 1), (-1, 0)):
                nx, ny = x + dx, y + dy
                if 0 <= nx < width and 0 <= ny < depth and grid[ny][nx] > 0 \
                        and abs(grid[ny][nx] - h) <= 1:
                    near.append(index[(nx, ny)])
            move_lists.append(tuple(near))
        moves = tuple(move_lists)
        pairs = tuple((index[x], index[a], index[b], m)
                      for x, a, b, m in opposite_pairs(structure))
        entry = entry if entry is not None else structure.entry
        candidates = structure.entry_candidates
        starts = tuple(i for i, s in enumerate(sites)
                       if s in candidates and (entry is None or s == entry))
        ends = tuple(i for i, s in enumerate(sites)
                     if s in candidates and can_end(structure, s) and (exit is None or s == exit))
        return cls(structure, sites, index, targets, moves, pairs, starts, ends, entry, exit)

    @cached_property
    def succ(self) -> tuple[tuple[int, ...], ...]:
        """For each site, the sites a path may step to next (:func:`step_allowed`)."""
        own: list[list[Pair]] = [[] for _ in self.sites]
        for pair in self.pairs:
            own[pair[0]].append(pair)
        targets, moves = self.targets, self.moves
        out = []
        for u in range(len(self.sites)):
            pairs_u = own[u]
            if not pairs_u or all(p[3] <= 1 for p in pairs_u):
                out.append(moves[u])  # nothing above level 1 to strand
            else:
                out.append(tuple(v for v in moves[u] if step_allowed(pairs_u, targets, v)))
        return tuple(out)

    @cached_property
    def pred(self) -> tuple[tuple[int, ...], ...]:
        """For each site, the sites a path may come from (the reverse of :attr:`succ`)."""
        lists: list[list[int]] = [[] for _ in self.sites]
        for u, vs in enumerate(self.succ):
            for v in vs:
                lists[v].append(u)
        return tuple(tuple(p) for p in lists)

    @property
    def n(self) -> int:
        return len(self.sites)

    def to_sites(self, order: Sequence[int]) -> list[Site]:
        return [self.sites[i] for i in order]


def step_allowed(own_pairs: Sequence[Pair], targets: Sequence[int], v: int) -> bool:
    """Whether a path may step from X (whose pairs are ``own_pairs``) straight to ``v``.

    Stepping to a site lower than m ends X's run at level m: a pair (X, A, B, m) of X that
    ``v`` does not settle (v is neither A nor B) can then never be settled. So a path leaves X
    downwards only across the pair that v belongs to, or where every other pair is low enough.

    >>> step_allowed([(0, 1, 2, 2), (0, 3, 4, 2)], [2, 2, 2, 1, 2], 3)
    False
    >>> step_allowed([(0, 1, 2, 1), (0, 3, 4, 1)], [2, 1, 2, 1, 2], 3)
    True
    """
    t = targets[v]
    return all(m <= t or v in (a, b) for _, a, b, m in own_pairs)


class OrderingTracker:
    """The no-sandwich rule checked while a path grows; :meth:`place` then :meth:`undo`.

    A pair (X, A, B, m) becomes *pending* when X is placed and is *settled* when A or B is placed
    later with no site lower than m in between. Placing a site lower than m while the pair is
    pending, or placing X after both A and B, breaks the rule: :meth:`place` refuses it.

    >>> t = OrderingTracker(3, (1, 1, 1), [(1, 0, 2, 1)])
    >>> t.place(0), t.place(2), t.place(1)
    (True, True, False)
    """

    def __init__(self, n: int, targets: Sequence[int], pairs: Sequence[Pair]) -> None:
        self.targets = list(targets)
        self.pairs = list(pairs)
        self.top = max(self.targets, default=0)
        self.own: list[list[int]] = [[] for _ in range(n)]
        self.flanks: list[list[int]] = [[] for _ in range(n)]
        for pid, (x, a, b, _) in enumerate(self.pairs):
            self.own[x].append(pid)
            self.flanks[a].append(pid)
            self.flanks[b].append(pid)
        self.status = [0] * len(self.pairs)  # 0 not started, 1 pending, 2 settled
        self.pending_at = [0] * (self.top + 2)
        self.placed = [False] * n
        self._log: list[tuple[int, list[int]]] = []

    def allows(self, v: int) -> bool:
        """Whether placing ``v`` next keeps the rule (without placing it)."""
        t = self.targets[v]
        pending_at = self.pending_at
        for level in range(t + 1, self.top + 1):
            if pending_at[level]:
                return False
        placed = self.placed
        for pid in self.own[v]:
            _, a, b, _ = self.pairs[pid]
            if placed[a] and placed[b]:
                return False
        return True

    def place(self, v: int) -> bool:
        """Place ``v`` next if the rule allows it; return whether it did."""
        if not self.allows(v):
            return False
        status, pending_at, pairs = self.status, self.pending_at, self.pairs
        settled = [pid for pid in self.flanks[v] if status[pid] == 1]
        for pid in settled:
            status[pid] = 2
            pending_at[pairs[pid][3]] -= 1
        for pid in self.own[v]:
            status[pid] = 1
            pending_at[pairs[pid][3]] += 1
        self.placed[v] = True
        self._log.append((v, settled))
        return True

    def undo(self) -> int:
        """Take back the last placement; return the site."""
        v, settled = self._log.pop()
        status, pending_at, pairs = self.status, self.pending_at, self.pairs
        for pid in self.own[v]:
            status[pid] = 0
            pending_at[pairs[pid][3]] -= 1
        for pid in settled:
            status[pid] = 1
            pending_at[pairs[pid][3]] += 1
        self.placed[v] = False
        return v

    def pending_count(self) -> int:
        return sum(self.pending_at)


class ReverseTracker:
    """The no-sandwich rule checked while a path grows backwards, from its exit.

    Placing X before the part already built is allowed when, for each pair (X, A, B, m), A or B
    is already placed and no site lower than m was placed after it: everything is decided from
    what is already placed, so nothing stays pending (unlike :class:`OrderingTracker`).

    >>> t = ReverseTracker(3, (1, 1, 1), [(1, 0, 2, 1)])
    >>> t.place(1), t.place(0), t.place(1)
    (False, True, True)
    """

    def __init__(self, n: int, targets: Sequence[int], pairs: Sequence[Pair]) -> None:
        self.targets = list(targets)
        self.top = max(self.targets, default=0)
        self.own: list[list[Pair]] = [[] for _ in range(n)]
        for pair in pairs:
            self.own[pair[0]].append(pair)
        self.placed_at = [-1] * n
        #: per level, the index of the last placed site lower than that level (-1: none)
        self.last_low = [-1] * (self.top + 2)
        self.count = 0
        self._log: list[tuple[int, list[int]]] = []

    def allows(self, v: int) -> bool:
        placed_at, last_low = self.placed_at, self.last_low
        for _, a, b, m in self.own[v]:
            if not (placed_at[a] > last_low[m] or placed_at[b] > last_low[m]):
                return False
        return True

    def place(self, v: int) -> bool:
        if self.placed_at[v] >= 0 or not self.allows(v):
            return False
        index = self.count
        self.placed_at[v] = index
        self.count += 1
        t = self.targets[v]
        saved = self.last_low[t + 1:]
        for level in range(t + 1, self.top + 2):
            self.last_low[level] = index
        self._log.append((v, saved))
        return True

    def undo(self) -> int:
        v, saved = self._log.pop()
        t = self.targets[v]
        self.last_low[t + 1:] = saved
        self.placed_at[v] = -1
        self.count -= 1
        return v

    def pending_count(self) -> int:
        return 0
