"""The static rules of the sensed hand-over (docs/handover.md), for staged structpaths.

Stages joined by immediate switches form a *block*; a sweep ends one. Checked here, exactly as
the theorem of docs/handover.md needs them:

- E650: every stage of a block that a sweep ends is a single path or a removal (a sweeper
  behind everyone on one path is behind every robot on it);
- E651 (C3): every edge of every route of a block stays walkable (a step of at most 1) in every
  state of every later stage of the block, the steps between the ground and an entry, an exit
  or a removal path's end included (those sites stay at most 1 high); a stage moves each site
  from the height it starts from to the height it leaves, so the heights a site can have
  during a stage lie between the two, and the check takes the worst pair;
- E652 (C4): the edges of all routes of a block have no directed cycle;
- E653: a switch between a build stage and a removal stage is a sweep;
- E654: every build stage enters at the marker, or away from it only once the plan's whole
  footprint stands (every cell any stage raises is at least 1 high when the stage starts): robots
  find such an entry from the station by walking round the footprint, and a build only raises,
  so the outline they follow is the same until the block ends.
- E655: every removal path starts on the marker's part of the structure: its start is joined
  to the marker, cell by cell, through cells at least 1 high as its stage begins and that no
  other path of the stage takes to the ground (robots find a start as they find an entry, by
  walking round the part the marker stands in; another path's cells may go first).

The per-stage rules (:mod:`termesc.verify.stage_rules`) apply as for the barrier.
"""

from __future__ import annotations

import heapq
from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt

from termesc.structure import Site
from termesc.verify.report import RULES, Violation

if TYPE_CHECKING:
    from termesc.verify.stages import StagePlan, StageSpec

IntArray = npt.NDArray[np.int64]
#: Violations of one kind reported at most (the first ones name the place to look).
SHOWN = 4


def _fmt(site: Site) -> str:
    return f"({site[0]},{site[1]})"


def route_edges(stage: StageSpec) -> list[tuple[Site, Site]]:
    """The edges robots walk in a stage: its structpath's, or each removal path's steps."""
    if stage.is_build:
        return list(stage.edges)
    edges: list[tuple[Site, Site]] = []
    for route in stage.routes:
        edges += [(route[i], route[i + 1]) for i in range(len(route) - 1)]
    return edges


def ground_ends(stage: StageSpec) -> list[Site]:
    """The sites robots of a stage step onto from the ground or off to it: a build stage's
    entry and exits, each removal path's two ends."""
    if stage.is_build:
        return [*([stage.entry] if stage.entry is not None else []), *stage.exits]
    return [c for route in stage.routes for c in (route[0], route[-1])]


def blocks(switches: Sequence[str], count: int) -> list[list[int]]:
    """The stage indices (0-based) of each block: runs joined by immediate switches."""
    out: list[list[int]] = [[0]] if count else []
    for k in range(1, count):
        if switches[k - 1] == "sweep":
            out.append([k])
        else:
            out[-1].append(k)
    return out


def sensed_violations(plan: StagePlan) -> list[Violation]:
    """E650-E655 and the station's E624 for a plan with the sensed hand-over (none for the
    barrier)."""
    from termesc.verify.removal import way_out

    if plan.handover != "sensed":
        return []
    stages = plan.stages
    found: list[Violation] = []
    marker = plan.marker
    footprint = plan.peak > 0
    for stage in stages:
        if stage.is_build and stage.entry != marker:
            missing = np.argwhere(footprint & (stage.start < 1))
            if len(missing):
                gaps = [(int(x), int(y)) for y, x in missing[:SHOWN]]
                found.append(Violation(
                    "E654", RULES["E654"], f"{stage.label} enters at "
                    f"{_fmt(stage.entry or (0, 0))}, away from the marker "
                    f"{_fmt(marker or (0, 0))}, before the plan's footprint stands "
                    f"({', '.join(map(_fmt, gaps))}{' ...' if len(missing) > SHOWN else ''} "
                    "still on the ground): robots find an entry away from the marker by "
                    "walking round the whole footprint from the station",
                    [stage.entry or (0, 0), *gaps]))
    if marker is not None:
        found += _cut_off_starts(stages, marker)[:SHOWN]
        # builders of every stage come back to the station at the marker's foot holding a
        # block, whatever the stage's own entry
        for stage in stages:
            if stage.is_build and stage.entry != marker and not way_out(stage.end, marker):
                found.append(Violation(
                    "E624", RULES["E624"], f"while {stage.label} runs, the marker {_fmt(marker)} "
                    "is reached only through a trench: every ground cell beside it lies "
                    "between two cells 3 or more high, or leads off the grid only through one, "
                    "and builders bring their blocks back to the station at its foot",
                    [marker]))
                break
    for k in range(len(stages) - 1):
        a, b = stages[k], stages[k + 1]
        if a.is_build != b.is_build and plan.switches[k] != "sweep":
            found.append(Violation(
                "E653", RULES["E653"], f"the switch from {a.label} ({a.kind}) to {b.label} "
                f"({b.kind}) is \"{plan.switches[k]}\": between building and removal it must be "
                "a sweep (a builder would put back a block taken away, a remover would take a "
                "new one)", list(b.changed()[:1])))
    for members in blocks(plan.switches, len(stages)):
        last = members[-1]
        if last < len(stages) - 1:
            for j in members:
                if stages[j].kind == "graph":
                    found.append(Violation(
                        "E650", RULES["E650"], f"{stages[j].label} branches, and the sweep after "
                        f"stage {last + 1} must walk its route behind every robot on it: on a "
                        "branching route a robot can be on another branch", []))
                    break
        found += _walkable_later(plan, members)[:SHOWN]
        cycle = _cycle([e for j in members for e in route_edges(stages[j])])
        if cycle is not None:
            found.append(Violation(
                "E652", RULES["E652"], f"the routes of stages {members[0] + 1}-{last + 1} "
                f"(joined by immediate switches) form the cycle "
                f"{' -> '.join(_fmt(s) for s in cycle)}: robots of different stages on it can "
                "wait for one another for ever", cycle[:-1]))
    return found


def _cut_off_starts(stages: Sequence[StageSpec], marker: Site) -> list[Violation]:
    """E655: the removal paths whose start is not joined to the marker through the cells that
    stand at least 1 high as their stage begins, less those the stage's other paths take to
    the ground (they may go first)."""
    found: list[Violation] = []
    for stage in stages:
        if stage.is_build:
            continue
        standing = stage.start >= 1
        cleared = standing & (stage.end == 0)
        for route in stage.routes:
            start = route[0]
            own = np.zeros_like(cleared)
            for x, y in route:
                own[y, x] = True
            others = cleared & ~own
            if start != marker and not _joined(standing & ~others, start, marker):
                found.append(Violation(
                    "E655", RULES["E655"], f"{stage.label} has a removal path starting at "
                    f"{_fmt(start)}, on a part of the structure cut off from the marker's "
                    f"{_fmt(marker)} as the stage begins or once its other paths have taken "
                    "their blocks: robots find a path's start by walking round the part the "
                    "marker stands in",
                    [start, marker]))
                if len(found) >= SHOWN:
                    return found
    return found


def _joined(standing: npt.NDArray[np.bool_], a: Site, b: Site) -> bool:
    """Whether ``a`` and ``b`` are joined through 4-neighbouring cells of ``standing`` (``a``
    and ``b`` themselves counted as standing): a search led by the distance to ``b``, which on
    a structure mostly standing walks little more than a straight way."""
    depth, width = standing.shape
    seen = {a}
    queue = [(abs(a[0] - b[0]) + abs(a[1] - b[1]), a)]
    while queue:
        _, (x, y) = heapq.heappop(queue)
        for n in ((x + 1, y), (x - 1, y), (x, y + 1), (x, y - 1)):
            if n == b:
                return True
            nx, ny = n
            if 0 <= nx < width and 0 <= ny < depth and n not in seen and standing[ny, nx]:
                seen.add(n)
                heapq.heappush(queue, (abs(nx - b[0]) + abs(ny - b[1]), n))
    return False


def _walkable_later(plan: StagePlan, members: list[int]) -> list[Violation]:
    """C3 over one block: the routes of each stage against the states of every later one (no
    step of 2, and no site walked in a trench)."""
    from termesc.verify.stage_rules import walked_trenches

    stages = plan.stages
    width = stages[0].start.shape[1]
    found: list[Violation] = []
    seen: dict[tuple[int, int], int] = {}  # edge (as cell ids) -> the first stage walking it
    tails: list[int] = []
    heads: list[int] = []
    ground_steps: dict[Site, int] = {}  # sites robots step onto or off from the ground
    walked_sites: set[int] = set()  # the cells of the edges in ``seen``, and its steps
    walked_steps: set[frozenset[Site]] = set()
    for j in members:
        stage = stages[j]
        high_end = np.maximum(stage.start, stage.end)
        for c, first in list(ground_steps.items()):
            if int(high_end[c[1], c[0]]) > 1:
                found.append(Violation(
                    "E651", RULES["E651"], f"stage {first + 1} steps between the ground and "
                    f"{_fmt(c)}, and while {stage.label} runs {_fmt(c)} can stand "
                    f"{int(high_end[c[1], c[0]])} high: a robot of stage {first + 1} still on "
                    "its way would be stuck there", [c]))
                del ground_steps[c]
        if found:
            return found
        if tails:
            low = np.minimum(stage.start, stage.end).ravel()
            high = np.maximum(stage.start, stage.end).ravel()
            t = np.asarray(tails)
            h = np.asarray(heads)
            worst = np.maximum(high[t] - low[h], high[h] - low[t])
            for i in np.nonzero(worst > 1)[0][:SHOWN].tolist():
                a = (tails[i] % width, tails[i] // width)
                b = (heads[i] % width, heads[i] // width)
                first = seen[(tails[i], heads[i])]
                found.append(Violation(
                    "E651", RULES["E651"], f"stage {first + 1} walks {_fmt(a)} -> {_fmt(b)}, "
                    f"and while {stage.label} runs the step there can be {int(worst[i])} "
                    f"(heights {int(low[tails[i]])}-{int(high[tails[i]])} and "
                    f"{int(low[heads[i]])}-{int(high[heads[i]])}): a robot of stage "
                    f"{first + 1} still on its way would be stuck", [a, b]))
            cells = [(c % width, c // width) for c in sorted(walked_sites)]
            for c, na, nb in walked_trenches(cells, low=np.minimum(stage.start, stage.end),
                                             high=np.maximum(stage.start, stage.end),
                                             steps=walked_steps)[:SHOWN]:
                found.append(Violation(
                    "E608", RULES["E608"], f"an earlier stage of the block walks {_fmt(c)}, "
                    f"which can lie in a trench between {_fmt(na)} and {_fmt(nb)} while "
                    f"{stage.label} runs: a robot of that stage still on its way would walk "
                    "it", [c, na, nb]))
            if found:
                return found
        for c in ground_ends(stage):
            ground_steps.setdefault(c, j)
        for a, b in route_edges(stage):
            key = (a[1] * width + a[0], b[1] * width + b[0])
            if key not in seen:
                seen[key] = j
                tails.append(key[0])
                heads.append(key[1])
                walked_sites.update(key)
                walked_steps.add(frozenset((a, b)))
    return found


def _cycle(edges: list[tuple[Site, Site]]) -> list[Site] | None:
    """A directed cycle among ``edges`` (its sites, the first repeated at the end), or None."""
    succ: dict[Site, list[Site]] = {}
    indegree: dict[Site, int] = {}
    for a, b in set(edges):
        succ.setdefault(a, []).append(b)
        indegree[b] = indegree.get(b, 0) + 1
        indegree.setdefault(a, 0)
    queue = [s for s, d in indegree.items() if d == 0]
    while queue:
        s = queue.pop()
        for n in succ.get(s, ()):
            indegree[n] -= 1
            if indegree[n] == 0:
                queue.append(n)
    left = {s for s, d in indegree.items() if d > 0}
    if not left:
        return None
    # every site left has a predecessor left: walk backwards from one until a site repeats
    pred: dict[Site, Site] = {}
    for a, b in set(edges):
        if a in left and b in left:
            pred.setdefault(b, a)
    s = min(left, key=lambda c: (c[1], c[0]))
    order: list[Site] = []
    place: dict[Site, int] = {}
    while s not in place:
        place[s] = len(order)
        order.append(s)
        s = pred[s]
    loop = order[place[s]:]
    loop.reverse()
    return [*loop, loop[0]]
