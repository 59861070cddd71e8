"""The rules of one stage of a staged structpath, decided exactly.

A build stage is a DAG over the sites robots walk in it: the sites it raises (*working* sites)
and finished sites they walk over. From start heights ``s`` to end heights ``t``:

- structure: edges join 4-adjacent sites (E601) walkable both at ``s`` and at ``t`` (E607); a
  DAG (E603) with one source, the entry, at height 1 from start to end on the outer perimeter
  (E604); its sinks the declared exits, at height 1 at the end, on the outer perimeter (E605);
  every working site on it (E602) and every site reachable (E606); kind "path" a simple path
  (E612); no robot on it ever in a trench of the current heights (E608: a site of the stage
  at its lowest, ``s``, while both neighbours on one axis stand more than 2 higher at their
  highest, ``t``: the seed's rule against carrying blocks down narrow corridors, applied to
  the heights robots meet, not to the design).
- Walkability holds all through: an attachment by the rule keeps every edge's step at most 1
  (a predecessor is level or one above, or finished and one below), so edges walkable at the
  start stay walkable.
- The rule is persistent from any start (docs/verify.md), so the stage is confluent: one run
  decides deadlock (E610), one run per working site and level held below that level decides the
  no-sandwich rule (E609, with the run as witness), and one run per working site held below its
  top decides a premature switch (E618: a route from the entry to an exit over finished sites
  while something is unfinished, which is when a builder can walk it holding its block and find
  the stage complete too early).
- A *layer* stage, where every working site gets one block at the same level ``l``, is decided
  without runs: there a working site takes its block exactly when every working predecessor has
  its own, so the run holding X leaves unfinished exactly X and its working descendants. The
  no-sandwich rule then asks, for each opposite pair, one neighbour that is a working descendant
  of X (or never reaches ``l``), and E618 asks every entry-to-exit route to meet the working
  descendants of every working site.

A removal stage is Alg. 2 over its removal paths with full heights ``s`` and permanent heights
``t`` (R0-R3 of :mod:`termesc.verify.removal`).
"""

from __future__ import annotations

import functools
import itertools
from collections import deque
from collections.abc import Collection, Sequence

import numpy as np

from termesc.structure import OFFSETS, Site, Structure
from termesc.verify.confluence import run_rule
from termesc.verify.explore import Model
from termesc.verify.removal import removal_violations, way_out
from termesc.verify.report import RULES, Violation
from termesc.verify.stages import StageSpec
from termesc.verify.static import MAX_PER_CODE

#: Structural codes after which a stage's process is not defined (nothing dynamic is checked).
STRUCTURAL = frozenset({"E601", "E602", "E603", "E604", "E605", "E606", "E607", "E612"})


def _fmt(site: Site) -> str:
    return f"({site[0]},{site[1]})"


class _Found:
    def __init__(self) -> None:
        self.items: list[Violation] = []
        self.counts: dict[str, int] = {}

    def add(self, code: str, message: str, sites: Sequence[Site],
            witness: Sequence[Site] | None = None) -> None:
        self.counts[code] = self.counts.get(code, 0) + 1
        if self.counts[code] <= MAX_PER_CODE:
            self.items.append(Violation(code, RULES[code], message, list(sites),
                                        None if witness is None else list(witness)))


def outer_perimeter(heights: np.ndarray) -> frozenset[Site]:
    """The outer-perimeter sites of the footprint of ``heights`` (they depend on the footprint
    alone, which most stages of a plan leave as it was: worked out once per footprint)."""
    occupied = np.asarray(heights) > 0
    return _perimeter_of(occupied.shape, np.packbits(occupied).tobytes())


@functools.lru_cache(maxsize=64)
def _perimeter_of(shape: tuple[int, ...], packed: bytes) -> frozenset[Site]:
    count = int(np.prod(shape))
    occupied = np.unpackbits(np.frombuffer(packed, dtype=np.uint8), count=count).reshape(shape)
    return Structure(heights=occupied.astype(np.int64)).outer_perimeter


def build_stage_violations(stage: StageSpec) -> list[Violation]:
    """Every rule of a build stage (see the module docstring)."""
    found = _Found()
    s, t = stage.start, stage.end
    entry = stage.entry
    assert entry is not None

    def h(a: np.ndarray, c: Site) -> int:
        return int(a[c[1], c[0]])

    succ: dict[Site, list[Site]] = {entry: []}
    pred: dict[Site, list[Site]] = {entry: []}
    # the heights at both ends of every edge, read at once (a plan has thousands of stages);
    # the edges one by one only where some edge breaks a rule, for its message
    ends = np.array(stage.edges, dtype=np.int64).reshape(-1, 4)
    ta, tb = t[ends[:, 1], ends[:, 0]], t[ends[:, 3], ends[:, 2]]
    sa, sb = s[ends[:, 1], ends[:, 0]], s[ends[:, 3], ends[:, 2]]
    apart = np.abs(ends[:, 0] - ends[:, 2]) + np.abs(ends[:, 1] - ends[:, 3])
    broken = set(np.flatnonzero((apart != 1) | (ta == 0) | (tb == 0) | (np.abs(ta - tb) > 1)
                                | (np.abs(sa - sb) > 1)).tolist())
    for i, (a, b) in enumerate(stage.edges):
        if i in broken:
            if apart[i] != 1 or ta[i] == 0 or tb[i] == 0:
                what = ("sites that are not 4-adjacent" if ta[i] and tb[i]
                        else "a cell that is no site at the end of the stage")
                found.add("E601", f"edge {_fmt(a)} -> {_fmt(b)} joins {what}", [a, b])
                continue
            for label, from_a, from_b in (("it starts from", sa, sb), ("it leaves", ta, tb)):
                step = abs(int(from_a[i]) - int(from_b[i]))
                if step > 1:
                    found.add("E607", f"edge {_fmt(a)} -> {_fmt(b)} has a step of {step} at "
                              f"the heights {label} ({from_a[i]} to {from_b[i]})", [a, b])
        succ.setdefault(a, []).append(b)
        succ.setdefault(b, [])
        pred.setdefault(b, []).append(a)
        pred.setdefault(a, [])
    sites = sorted(succ, key=lambda c: (c[1], c[0]))
    perimeter = outer_perimeter(t)
    if h(s, entry) != 1 or h(t, entry) != 1:
        found.add("E604", f"entry {_fmt(entry)} is at {h(s, entry)} at the start and "
                  f"{h(t, entry)} at the end: robots climb onto it from the ground, so it "
                  "stays at height 1", [entry])
    if entry not in perimeter:
        found.add("E604", f"entry {_fmt(entry)} is not on the outer perimeter", [entry])
    elif h(t, entry) == 1 and not way_out(t, entry):
        found.add("E624", f"entry {_fmt(entry)} is reached only through a trench at the "
                  "heights the stage ends at: every ground cell beside it lies between two "
                  "cells 3 or more high, or leads off the grid only through one, and robots "
                  "carry their blocks to it", [entry])
    if pred[entry]:
        found.add("E604", f"entry {_fmt(entry)} has a predecessor", [entry, *pred[entry]])
    for c in sites:
        if c != entry and not pred[c]:
            found.add("E604", f"site {_fmt(c)} has no predecessor but is not the entry "
                      f"{_fmt(entry)}", [c])
    sinks = {c for c in sites if not succ[c]}
    declared = set(stage.exits)
    for c in sorted(sinks - declared, key=lambda c: (c[1], c[0])):
        found.add("E605", f"site {_fmt(c)} has no successor but is not a declared exit", [c])
    for c in sorted(declared - sinks, key=lambda c: (c[1], c[0])):
        found.add("E605", f"declared exit {_fmt(c)} "
                  f"{'has a successor' if c in succ else 'is not on the structpath'}", [c])
    for c in sorted(sinks & declared, key=lambda c: (c[1], c[0])):
        if h(t, c) != 1 or h(s, c) > 1:
            found.add("E605", f"exit {_fmt(c)} goes from {h(s, c)} to {h(t, c)}: robots step "
                      "off it to the ground, so it ends at height 1", [c])
        if c not in perimeter:
            found.add("E605", f"exit {_fmt(c)} is not on the outer perimeter", [c])
        elif h(t, c) == 1 and not way_out(t, c):
            found.add("E624", f"exit {_fmt(c)} is left only through a trench at the heights the "
                      "stage ends at: every ground cell beside it lies between two cells 3 or "
                      "more high, or leads off the grid only through one, and the robot that "
                      "finds the stage complete steps off it holding its block", [c])
    working = stage.changed()
    for c in working:
        if c not in succ:
            found.add("E602", f"site {_fmt(c)} is raised from {h(s, c)} to {h(t, c)} but is not "
                      "on the stage's structpath", [c])
    order = _topological(sites, succ)
    if order is None:
        found.add("E603", "the stage's structpath has a cycle", [])
    else:
        reached = {entry}
        queue = deque([entry])
        while queue:
            c = queue.popleft()
            for n in succ[c]:
                if n not in reached:
                    reached.add(n)
                    queue.append(n)
        for c in sites:
            if c not in reached:
                found.add("E606", f"site {_fmt(c)} cannot be reached from the entry", [c])
    if stage.kind == "path":
        _path_shape(stage, sites, found)
    steps = {frozenset(e) for e in stage.edges}
    for c, na, nb in walked_trenches(sites, low=s, high=t, steps=steps):
        found.add("E608", f"site {_fmt(c)} (height {h(s, c)} or more) lies in a trench between "
                  f"{_fmt(na)} ({h(t, na)}) and {_fmt(nb)} ({h(t, nb)}) while robots walk it",
                  [c, na, nb])
    if any(v.code in STRUCTURAL for v in found.items) or order is None:
        return found.items
    _dynamic(stage, order, succ, pred, found)
    return found.items


def _topological(sites: list[Site], succ: dict[Site, list[Site]]) -> list[Site] | None:
    indeg = {c: 0 for c in sites}
    for c in sites:
        for n in succ[c]:
            indeg[n] += 1
    order = [c for c in sites if indeg[c] == 0]
    for c in order:
        for n in succ[c]:
            indeg[n] -= 1
            if indeg[n] == 0:
                order.append(n)
    return order if len(order) == len(sites) else None


def _path_shape(stage: StageSpec, sites: list[Site], found: _Found) -> None:
    route = stage.path or ()
    if len(set(route)) != len(route):
        found.add("E612", "the path visits a site twice", [])
    steps = set(itertools.pairwise(route))
    if steps != set(stage.edges):
        found.add("E612", "the path's steps are not exactly the stage's edges", [])
    if route and (route[0] != stage.entry or list(stage.exits) != [route[-1]]):
        found.add("E612", f"the path runs {_fmt(route[0])} .. {_fmt(route[-1])}, not from the "
                  "entry to the exit", [route[0], route[-1]])
    if set(route) != set(sites):
        found.add("E612", "the path does not visit every site of the stage's structpath", [])


class _StageModel:
    """The stage's structpath as integer tables over its sites, with its start heights and
    every working site's opposite neighbours (a site index, or a fixed height off the DAG)."""

    def __init__(self, stage: StageSpec, order: list[Site], succ: dict[Site, list[Site]],
                 pred: dict[Site, list[Site]]) -> None:
        self.sites = order
        index = {c: i for i, c in enumerate(order)}
        self.index = index
        s, t = stage.start, stage.end
        depth, width = s.shape
        self.start = [int(s[y, x]) for x, y in order]
        self.target = tuple(int(t[y, x]) for x, y in order)
        self.model = Model(tuple(order), self.target,
                           tuple(tuple(index[n] for n in succ[c]) for c in order),
                           tuple(tuple(index[n] for n in pred[c]) for c in order),
                           (), index[stage.entry] if stage.entry is not None else 0)
        self.affected = [tuple(sorted({i, *self.model.successors[i],
                                       *self.model.predecessors[i]}))
                         for i in range(len(order))]
        self.working = [i for i in range(len(order)) if self.start[i] < self.target[i]]
        #: per working site, its opposite pairs: (index or -1, fixed height) per side
        self.pairs: dict[int, list[tuple[tuple[int, int], tuple[int, int]]]] = {}
        for i in self.working:
            x, y = order[i]
            pairs = []
            for (ax, ay), (bx, by) in (((0, -1), (0, 1)), ((-1, 0), (1, 0))):
                sides = []
                for c in ((x + ax, y + ay), (x + bx, y + by)):
                    if not (0 <= c[0] < width and 0 <= c[1] < depth):
                        sides.append((-1, 0))
                    else:
                        sides.append((index.get(c, -1), int(t[c[1], c[0]])))
                pairs.append((sides[0], sides[1]))
            self.pairs[i] = pairs

    def run(self, held: int = -1, held_level: int = -1) -> tuple[list[int], list[int]]:
        heights = list(self.start)
        sequence = run_rule(self.model, heights, self.affected, held=held,
                            held_level=held_level)
        return heights, sequence


def _side_height(side: tuple[int, int], heights: list[int]) -> int:
    index, fixed = side
    return heights[index] if index >= 0 else fixed


def _dynamic(stage: StageSpec, order: list[Site], succ: dict[Site, list[Site]],
             pred: dict[Site, list[Site]], found: _Found) -> None:
    m = _StageModel(stage, order, succ, pred)
    heights, sequence = m.run()
    if tuple(heights) != m.target:
        short = [i for i in range(len(order)) if heights[i] < m.target[i]]
        listing = ", ".join(f"{_fmt(order[i])} at {heights[i]} of {m.target[i]}"
                            for i in short[:8])
        found.add("E610", f"deadlock after {len(sequence)} blocks: nothing can be attached, yet "
                  f"{len(short)} sites are unfinished ({listing})", [order[i] for i in short],
                  [order[i] for i in sequence])
        return
    levels = {m.target[i] for i in m.working}
    layer = all(m.target[i] == m.start[i] + 1 for i in m.working) and len(levels) == 1
    if layer:
        _layer_rules(m, found)
    else:
        _held_rules(m, found)


def _held_rules(m: _StageModel, found: _Found) -> None:
    """No-sandwich and premature switch by held runs (any stage)."""
    order = m.sites
    for x in m.working:
        for level in range(m.start[x] + 1, m.target[x] + 1):
            pairs = [(a, b) for a, b in m.pairs[x]
                     if _side_height(a, list(m.target)) >= level
                     and _side_height(b, list(m.target)) >= level]
            if not pairs:
                continue
            heights, run = m.run(held=x, held_level=level - 1)
            for a, b in pairs:
                if _side_height(a, heights) >= level and _side_height(b, heights) >= level:
                    found.add("E609", f"{_fmt(order[x])} can get its level-{level} block after "
                              f"both its opposite neighbours have theirs (the witness is the "
                              f"attachments before it)", [order[x]], [order[i] for i in run])
                    break
    for z in m.working:
        heights, run = m.run(held=z, held_level=m.target[z] - 1)
        route = _finished_route(m, [heights[i] == m.target[i] for i in range(len(order))])
        if route is not None:
            found.add("E618", _premature_text(m, z, route), [order[z], order[route[-1]]],
                      [order[i] for i in run])
            return


def _layer_rules(m: _StageModel, found: _Found) -> None:
    """No-sandwich and premature switch for a layer stage (descendant sets as bit masks)."""
    order = m.sites
    n = len(order)
    is_working = [False] * n
    for i in m.working:
        is_working[i] = True
    level = m.target[m.working[0]]
    below = [0] * n  # working descendants (not the site itself)
    for i in reversed(range(n)):
        if not is_working[i]:
            continue
        mask = 0
        for j in m.model.successors[i]:
            if is_working[j]:
                mask |= below[j] | (1 << j)
        below[i] = mask
    for x in m.working:
        for a, b in m.pairs[x]:
            if all(_before_possible(side, level, below[x], m) for side in (a, b)):
                _, run = m.run(held=x, held_level=level - 1)
                found.add("E609", f"{_fmt(order[x])} can get its level-{level} block after "
                          "both its opposite neighbours have theirs: neither is a working "
                          "descendant of it", [order[x]], [order[i] for i in run])
                break
    always = _on_every_route(m)
    for z in m.working:
        unfinished = below[z] | (1 << z)
        if unfinished & always:
            continue
        route = _finished_route(m, [not (unfinished >> i) & 1 for i in range(n)])
        if route is not None:
            _, run = m.run(held=z, held_level=level - 1)
            found.add("E618", _premature_text(m, z, route), [order[z], order[route[-1]]],
                      [order[i] for i in run])
            return


def _before_possible(side: tuple[int, int], level: int, below: int, m: _StageModel) -> bool:
    index, fixed = side
    if index < 0 or m.start[index] == m.target[index]:
        return fixed >= level  # off the DAG, or a walkway site: fixed all through the stage
    return not (below >> index) & 1


def _on_every_route(m: _StageModel) -> int:
    """The sites on every route from the entry to an exit, as a bit mask (route counts)."""
    order = m.sites
    n = len(order)
    succ = m.model.successors
    from_entry = [0] * n
    from_entry[m.model.entry] = 1
    for i in range(n):
        for j in succ[i]:
            from_entry[j] += from_entry[i]
    to_exit = [0] * n
    for i in reversed(range(n)):
        to_exit[i] = 1 if not succ[i] else sum(to_exit[j] for j in succ[i])
    total = to_exit[m.model.entry]
    mask = 0
    for i in range(n):
        if from_entry[i] * to_exit[i] == total:
            mask |= 1 << i
    return mask


def _finished_route(m: _StageModel, finished: list[bool]) -> list[int] | None:
    """A walk from the entry to an exit over finished sites, if there is one."""
    entry = m.model.entry
    if not finished[entry]:
        return None
    came = {entry: -1}
    stack = [entry]
    while stack:
        i = stack.pop()
        if not m.model.successors[i]:
            route = [i]
            while came[route[-1]] >= 0:
                route.append(came[route[-1]])
            return route[::-1]
        for j in m.model.successors[i]:
            if j not in came and finished[j]:
                came[j] = i
                stack.append(j)
    return None


def _premature_text(m: _StageModel, z: int, route: list[int]) -> str:
    order = m.sites
    walk = " -> ".join(_fmt(order[i]) for i in route)
    return (f"while {_fmt(order[z])} still waits for its top block, a builder with a block can "
            f"walk {walk} over finished sites and find the stage complete")


def removal_stage_violations(stage: StageSpec) -> list[Violation]:
    """R0-R3 of a removal stage (full heights its start, permanent heights its end), and no
    remover in a trench of the current heights (E608)."""
    start, end = stage.start, stage.end
    lowered = np.clip(start - end, 0, None)
    found = removal_violations(end.tolist(), lowered.tolist(), [list(r) for r in stage.routes],
                               outer_perimeter(start))
    walked = sorted({c for route in stage.routes for c in route[1:]}, key=lambda c: (c[1], c[0]))
    steps = {frozenset(e) for route in stage.routes for e in itertools.pairwise(route)}
    for c, na, nb in walked_trenches(walked, low=end, high=start, steps=steps)[:MAX_PER_CODE]:
        found.append(Violation("E608", RULES["E608"], f"site {_fmt(c)} (down to "
                               f"{int(end[c[1], c[0]])}) lies in a trench between {_fmt(na)} "
                               f"({int(start[na[1], na[0]])}) and {_fmt(nb)} "
                               f"({int(start[nb[1], nb[0]])}) while removers walk it",
                               [c, na, nb]))
    return found


def walked_trenches(sites: Sequence[Site], *, low: np.ndarray, high: np.ndarray,
                    steps: Collection[frozenset[Site]] = ()) -> list[tuple[Site, Site, Site]]:
    """The sites of ``sites`` that can lie in a trench while robots walk them: at their lowest
    (``low``) with both neighbours on one axis more than 2 higher at their highest (``high``).

    A neighbour joined to the site by one of ``steps`` (a step the route takes) is never more
    than one block from it while robots walk there (the stage's own walkability rules), so a
    pair with such a neighbour is no trench."""
    lo = np.asarray(low, dtype=np.int64)
    hi = np.asarray(high, dtype=np.int64)
    # where a site would stand between two neighbours more than 2 higher, north and south
    # (``across[0]``) and west and east (``across[1]``)
    across = np.zeros((2, *lo.shape), dtype=bool)
    across[0, 1:-1] = (hi[:-2] - lo[1:-1] > 2) & (hi[2:] - lo[1:-1] > 2)
    across[1, :, 1:-1] = (hi[:, :-2] - lo[:, 1:-1] > 2) & (hi[:, 2:] - lo[:, 1:-1] > 2)
    out: list[tuple[Site, Site, Site]] = []
    if not sites:
        return out
    xs = np.fromiter((c[0] for c in sites), dtype=np.int64, count=len(sites))
    ys = np.fromiter((c[1] for c in sites), dtype=np.int64, count=len(sites))
    # the few sites between two higher ones, in the order given, then the route's steps
    hit = across[:, ys, xs]
    for i in np.nonzero(hit[0] | hit[1])[0].tolist():
        c = sites[i]
        x, y = c
        for axis, na, nb in ((0, (x, y - 1), (x, y + 1)), (1, (x - 1, y), (x + 1, y))):
            if (hit[axis, i] and frozenset((c, na)) not in steps
                    and frozenset((c, nb)) not in steps):
                out.append((c, na, nb))
    return out


def neighbours(site: Site) -> list[Site]:
    """The four neighbour cells of ``site`` (N, E, S, W)."""
    return [(site[0] + dx, site[1] + dy) for dx, dy in OFFSETS]
