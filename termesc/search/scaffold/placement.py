"""Placing temporary staircases where parts of a structure are out of reach (beyond the paper,
which leaves this to future work).

A site is *reachable* when robots can walk to it from the ground over the permanent structure
(steps of at most 1 from a height-1 outer-perimeter site). Each part out of reach gets a
two-lane staircase (Sec. VI, Fig. 7): two lanes of cells side by side at the top, each touching
a site of the part, rising one block per cell from a base robots can walk to (bare ground, or
permanent blocks of one height that are reachable) up to one below the site it touches. A lane
of ``L`` cells on base ``b`` holds ``L (L + 1) / 2`` temporary blocks, so a staircase up to
height ``H`` holds ``(H - b)(H - b - 1)``: the lower bound of docs/robot-model.md, met by every
staircase made here. Lanes may turn once; they may run beyond the structure's grid, which then
grows to hold them.

Staircases are chosen part by part, tallest part first; a staircase that also brings other parts
within reach (a lane running along a wall) serves them too. Candidates are tried in order of
cost, then shape (straight lanes leading away from the part first), and a set is kept when the
full structure has a single build path and every staircase a removal path.
"""

from __future__ import annotations

import itertools
from collections import deque
from collections.abc import Iterator, Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from termesc.search.rules import trench_site
from termesc.structure import OFFSETS, Site, Structure

IntArray = npt.NDArray[np.int64]
#: Candidate staircases considered per part (cheapest and plainest first).
CANDIDATES_PER_PART = 400


@dataclass(frozen=True)
class Staircase:
    """Two lanes, in the grown grid: ``up`` from its foot to its top, ``down`` from its top to
    its foot; each lane's blocks stand on permanent height ``base`` (0: the ground)."""

    up: tuple[Site, ...]
    down: tuple[Site, ...]
    base: int
    #: the sites of the part the two tops touch
    joins: tuple[Site, Site]
    turns: int = 0

    @property
    def cells(self) -> tuple[Site, ...]:
        return self.up + self.down

    @property
    def blocks(self) -> int:
        up, down = len(self.up), len(self.down)
        return up * (up + 1) // 2 + down * (down + 1) // 2


@dataclass(frozen=True)
class Part:
    """A set of sites robots cannot walk to over the permanent structure, walkable among
    themselves; ``height`` is the lowest height of its sites beside another cell."""

    sites: tuple[Site, ...]
    height: int


@dataclass(frozen=True)
class Reach:
    """What robots can walk to over the permanent structure, and the parts out of reach."""

    reachable: frozenset[Site]
    parts: tuple[Part, ...]
    #: the highest permanent height robots can walk to (0: only the ground)
    base: int


def reach(structure: Structure) -> Reach:
    """The reachable sites of ``structure`` (its permanent heights only) and the parts out of
    reach, tallest first.

    >>> r = reach(Structure.from_rows([[1, 1, 4, 4]]))
    >>> sorted(r.reachable), [p.sites for p in r.parts], r.base
    ([(0, 0), (1, 0)], [((2, 0), (3, 0))], 1)
    """
    permanent = Structure(heights=structure.heights)
    h = permanent.heights
    seen: set[Site] = set(permanent.entry_candidates)
    queue = deque(seen)
    while queue:
        s = queue.popleft()
        for n in permanent.neighbours(s):
            if n not in seen and abs(int(h[n[1], n[0]]) - int(h[s[1], s[0]])) <= 1:
                seen.add(n)
                queue.append(n)
    rest = [s for s in permanent.sites if s not in seen]
    left = set(rest)
    parts: list[Part] = []
    for s in rest:
        if s not in left:
            continue
        group = [s]
        left.discard(s)
        stack = [s]
        while stack:
            a = stack.pop()
            for n in permanent.neighbours(a):
                if n in left and abs(int(h[n[1], n[0]]) - int(h[a[1], a[0]])) <= 1:
                    left.discard(n)
                    group.append(n)
                    stack.append(n)
        edge = [g for g in group if any(n not in group for n in _around(g))]
        parts.append(Part(tuple(sorted(group, key=lambda c: (c[1], c[0]))),
                          min(int(h[y, x]) for x, y in (edge or group))))
    parts.sort(key=lambda p: (-max(int(h[y, x]) for x, y in p.sites), p.sites[0][1],
                              p.sites[0][0]))
    base = max((int(h[y, x]) for x, y in seen), default=0)
    return Reach(frozenset(seen), tuple(parts), base)


def _around(site: Site) -> Iterator[Site]:
    x, y = site
    for dx, dy in OFFSETS:
        yield (x + dx, y + dy)


def lower_bound(structure: Structure, found: Reach | None = None) -> tuple[int, list[int]]:
    """A lower bound on the temporary blocks any staircases need, and each part's own bound.

    A part whose lowest edge site stands at ``H`` needs two lanes up to ``H - 1``; their blocks
    stand on permanent blocks no higher than the highest reachable height ``b``, so the part
    needs at least ``(H - b)(H - b - 1)``. One staircase may serve several parts, so the bound
    is the largest of these, not their sum.
    """
    r = found if found is not None else reach(structure)
    each = [max(0, (p.height - r.base) * (p.height - r.base - 1)) for p in r.parts]
    return (max(each, default=0), each)


class Grid:
    """The permanent heights padded by a margin, where staircases may stand."""

    def __init__(self, structure: Structure, margin: int, found: Reach) -> None:
        self.margin = margin
        self.p = np.pad(structure.heights, margin)
        self.depth, self.width = self.p.shape
        empty = self.p == 0
        # ground robots walk on: empty cells connected to the outside of the padded box
        outside = np.zeros_like(empty)
        stack = [(0, 0)]
        outside[0, 0] = True
        while stack:
            x, y = stack.pop()
            for dx, dy in OFFSETS:
                nx, ny = x + dx, y + dy
                if 0 <= nx < self.width and 0 <= ny < self.depth and empty[ny, nx] \
                        and not outside[ny, nx]:
                    outside[ny, nx] = True
                    stack.append((nx, ny))
        self.ground = outside
        self.beside_ground = _beside(outside)  # (within the padded box)
        self.reachable = {(x + margin, y + margin) for x, y in found.reachable}

    @property
    def reachable(self) -> set[Site]:
        """The permanent sites (in the padded grid) that lanes may stand on."""
        return self._reachable

    @reachable.setter
    def reachable(self, sites: set[Site]) -> None:
        self._reachable = sites
        self._bases: dict[Site, int] | None = None

    def inside(self, c: Site) -> bool:
        return bool(0 <= c[0] < self.width and 0 <= c[1] < self.depth)

    def base_of(self, c: Site) -> int | None:
        """The permanent height a lane block at ``c`` would stand on, or None (no lane here)."""
        if self._bases is None:
            # read at every step of every lane: worked out once per set of reachable sites
            bases = {(int(x), int(y)): 0 for y, x in np.argwhere(self.ground).tolist()}
            for x, y in self._reachable:
                if self.inside((x, y)) and not self.ground[y, x]:
                    bases[(x, y)] = int(self.p[y, x])
            self._bases = bases
        return self._bases.get(c)


def _lanes(grid: Grid, top: Site, length: int, base: int, blocked: set[Site],
           max_turns: int) -> list[tuple[tuple[Site, ...], int]]:
    """Lanes of ``length`` cells from ``top`` over cells of ``base`` turning at most
    ``max_turns`` times, as (cells from the top down, turns), fewest turns first."""
    if length < 1 or grid.base_of(top) != base or top in blocked:
        return []
    found: list[tuple[tuple[Site, ...], int]] = []
    cells = [top]

    bases = grid.base_of
    on = {top}

    def straight(d: Site, turns: int) -> None:
        # no turn left: the lane can only go on straight, or end
        x, y = cells[-1]
        more = length - len(cells)
        ahead = [(x + d[0] * k, y + d[1] * k) for k in range(1, more + 1)]
        if all(bases(c) == base and c not in blocked and c not in on for c in ahead):
            found.append((tuple(cells) + tuple(ahead), turns))

    def grow(heading: Site | None, turns: int) -> None:
        if len(cells) == length:
            found.append((tuple(cells), turns))
            return
        if heading is not None and turns == max_turns:
            straight(heading, turns)
            return
        x, y = cells[-1]
        for d in OFFSETS:
            if heading is not None and d == (-heading[0], -heading[1]):
                continue
            more = turns + int(heading is not None and d != heading)
            if more > max_turns:
                continue
            c = (x + d[0], y + d[1])
            if bases(c) != base or c in blocked or c in on:
                continue
            cells.append(c)
            on.add(c)
            grow(d, more)
            on.discard(c)
            cells.pop()

    grow(None, 0)
    found.sort(key=lambda item: item[1])
    return found


def candidates(grid: Grid, part: Part, heights: IntArray, used: set[Site],
               max_turns: int = 1) -> list[Staircase]:
    """Staircases reaching ``part`` whose lanes turn at most ``max_turns`` times each,
    cheapest first, then plainest (lanes along the rim of a base, fewest turns, lanes leading
    straight away from the part)."""
    members = {(x + grid.margin, y + grid.margin) for x, y in part.sites}
    tops: list[tuple[Site, Site, int, int]] = []  # (top cell, part site, base, lane length)
    for s in sorted(members, key=lambda c: (c[1], c[0])):
        for c in _around(s):
            base = grid.base_of(c)
            if base is None or c in used or c in members:
                continue
            length = int(heights[s[1], s[0]]) - 1 - base
            if length >= 1:
                tops.append((c, s, base, length))
    found: list[tuple[tuple[int, ...], Staircase]] = []
    for (ta, sa, base_a, la), (tb, sb, base_b, lb) in itertools.combinations(tops, 2):
        if base_a != base_b or sa == sb or abs(ta[0] - tb[0]) + abs(ta[1] - tb[1]) != 1:
            continue
        away_a = (ta[0] - sa[0], ta[1] - sa[1])
        away_b = (tb[0] - sb[0], tb[1] - sb[1])
        per_rung = 0
        for lane_a, turns_a in _lanes(grid, ta, la, base_a, used | members | {tb}, max_turns):
            if per_rung >= CANDIDATES_PER_PART:
                break
            blocked = used | members | set(lane_a)
            for lane_b, turns_b in _lanes(grid, tb, lb, base_b, blocked, max_turns):
                per_rung += 1
                stair = Staircase(tuple(reversed(lane_a)), lane_b, base_a, (sa, sb),
                                  turns_a + turns_b)
                straight_away = int(not (_heads(lane_a, away_a) and _heads(lane_b, away_b)))
                key = (stair.blocks, _inner_cells(grid, stair), turns_a + turns_b,
                       straight_away, _outside_cells(grid, stair))
                found.append((key, stair))
    found.sort(key=lambda item: item[0])
    return [stair for _, stair in found[:CANDIDATES_PER_PART]]


def _heads(lane: Sequence[Site], direction: Site) -> bool:
    return len(lane) < 2 or (lane[1][0] - lane[0][0], lane[1][1] - lane[0][1]) == direction


def _inner_cells(grid: Grid, stair: Staircase) -> int:
    """Lane cells with no ground beside them: lanes across a base cut it up, lanes along its
    rim leave it whole for the build path."""
    xs, ys = np.array(stair.cells).T
    return int(np.count_nonzero(~grid.beside_ground[ys, xs]))


def _outside_cells(grid: Grid, stair: Staircase) -> int:
    """Cells of the staircase beyond the original grid (the grid would grow for them)."""
    m = grid.margin
    xs, ys = np.array(stair.cells).T
    return int(np.count_nonzero((xs < m) | (xs >= grid.width - m) | (ys < m)
                                | (ys >= grid.depth - m)))


def with_staircases(grid: Grid, staircases: Sequence[Staircase]) -> tuple[IntArray, IntArray]:
    """Permanent and temporary heights of the padded grid with ``staircases`` standing."""
    temporary = np.zeros_like(grid.p)
    for stair in staircases:
        for lane in (stair.up, tuple(reversed(stair.down))):
            for k, (x, y) in enumerate(lane, start=1):
                temporary[y, x] = k
    return grid.p.copy(), temporary


def walkable_links(full: IntArray) -> IntArray:
    """Per cell: how many of its neighbours are sites within a block of its height."""
    padded = np.pad(full, 1)
    core = padded[1:-1, 1:-1]
    count = np.zeros(full.shape, dtype=np.int64)
    for dy, dx in ((-1, 0), (1, 0), (0, -1), (0, 1)):
        other = padded[1 + dy:padded.shape[0] - 1 + dy, 1 + dx:padded.shape[1] - 1 + dx]
        count += (other > 0) & (np.abs(other - core) <= 1)
    return count


def dead_ends(full: IntArray) -> int:
    """Sites with at most one walkable neighbour: each must be an end of a single path."""
    return int(((full > 0) & (walkable_links(full) <= 1)).sum())


def _beside(mask: npt.NDArray[np.bool_]) -> npt.NDArray[np.bool_]:
    """Per cell: is one of its four neighbours in ``mask``?"""
    beside = np.zeros_like(mask)
    beside[1:, :] |= mask[:-1, :]
    beside[:-1, :] |= mask[1:, :]
    beside[:, 1:] |= mask[:, :-1]
    beside[:, :-1] |= mask[:, 1:]
    return beside


def walkable_reach(permanent: IntArray, temporary: IntArray) -> npt.NDArray[np.bool_]:
    """Per cell: can robots walk there from the ground over the full heights? (a flood from
    the height-1 sites beside the ground, across steps of at most 1, whole-array per step)."""
    full = np.pad(permanent + temporary, 1)
    site = full > 0
    outside = np.zeros_like(site)
    outside[0, :] = outside[-1, :] = outside[:, 0] = outside[:, -1] = True
    empty = ~site
    while True:  # empty cells joined to the border
        grown = outside.copy()
        grown[1:, :] |= outside[:-1, :]
        grown[:-1, :] |= outside[1:, :]
        grown[:, 1:] |= outside[:, :-1]
        grown[:, :-1] |= outside[:, 1:]
        grown &= empty
        if (grown == outside).all():
            break
        outside = grown
    seen = site & _beside(outside) & (full == 1)
    # steps of at most 1 between a site and its neighbour below / above / right / left
    down = site[1:, :] & site[:-1, :] & (np.abs(full[1:, :] - full[:-1, :]) <= 1)
    right = site[:, 1:] & site[:, :-1] & (np.abs(full[:, 1:] - full[:, :-1]) <= 1)
    while True:
        grown = seen.copy()
        grown[1:, :] |= seen[:-1, :] & down
        grown[:-1, :] |= seen[1:, :] & down
        grown[:, 1:] |= seen[:, :-1] & right
        grown[:, :-1] |= seen[:, 1:] & right
        if (grown == seen).all():
            found: npt.NDArray[np.bool_] = seen[1:-1, 1:-1]
            return found
        seen = grown


def why_not(structure: Structure, found: Reach) -> str | None:
    """Why staircases cannot help, when that is so (None: they may)."""
    trench = trench_site(Structure(heights=structure.heights))
    if trench is not None:
        return (f"a staircase cannot help: {trench}; the gap stays in the finished structure, "
                "and blocks would have to be carried down it between two walls")
    if not found.parts:
        return ("a staircase cannot help: every site can be walked to from the ground already, "
                "so the obstacle is the order of attachments (or the lack of an entry and exit), "
                "not reach")
    return None
