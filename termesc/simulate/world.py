"""The static world of a simulation, read from a structpath document.

Sites are numbered in row-major order; the DAG, its topological order and the ground ring around
the structure (the cells robots walk clockwise on) are computed once here so that the step loop
in :mod:`termesc.simulate.engine` only does list look-ups.

>>> doc = {"format": "termesc.structpath", "format_version": "1.0",
...        "structure": {"name": "line", "width": 3, "depth": 1, "heights": [[1, 1, 1]]},
...        "kind": "graph", "entry": [0, 0], "exits": [[2, 0]],
...        "edges": [[[0, 0], [1, 0]], [[1, 0], [2, 0]]]}
>>> world = build_world(doc)
>>> world.sites, world.blocks_expected, len(world.tour)
(3, 2, 12)
>>> world.tour[world.entry_ground_pos], world.tour[world.exit_ground_pos[2]]
((-1, 0), (3, 0))
"""

from __future__ import annotations

from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from termesc.errors import InputError
from termesc.verify import STRUCTURAL_CODES
from termesc.verify.document import ParsedStructpath, parse_document
from termesc.verify.report import Violation
from termesc.verify.static import check_static

Cell = tuple[int, int]

#: Clockwise on the page (x to the right, y downwards): east, south, west, north.
DIRECTIONS: tuple[Cell, ...] = ((1, 0), (0, 1), (-1, 0), (0, -1))


@dataclass(frozen=True)
class World:
    """Everything about a structure and its structpath that does not change while robots work."""

    name: str
    kind: str
    width: int
    depth: int
    coords: tuple[Cell, ...]  # site index -> (x, y)
    index: dict[Cell, int]  # (x, y) -> site index
    target: tuple[int, ...]  # heights + temporary, per site
    succ: tuple[tuple[int, ...], ...]
    pred: tuple[tuple[int, ...], ...]
    topo: tuple[int, ...]  # site index -> position in a topological order (entry is 0)
    entry: int
    exits: tuple[int, ...]
    # Opposite-neighbour pairs of each site (site index or -1 off the structure), for the
    # no-sandwich check: ((west, east), (north, south)).
    opposite: tuple[tuple[tuple[int, int], tuple[int, int]], ...]
    tour: tuple[Cell, ...]  # ground ring cells in clockwise walking order (cyclic)
    entry_ground_pos: int  # tour index of the ground cell robots climb onto the entry from
    exit_ground_pos: dict[int, int]  # exit site -> tour index robots come back to after it

    @property
    def sites(self) -> int:
        return len(self.coords)

    @property
    def blocks_expected(self) -> int:
        """Blocks robots must attach: the whole target minus the marker on the entry."""
        return sum(self.target) - 1

    @property
    def has_merges(self) -> bool:
        return any(len(p) > 1 for p in self.pred)


def _fail(message: str, pointer: str) -> InputError:
    """E403 at a JSON pointer (``/edges/3``), written as the verifier's reader writes it."""
    return InputError("E403", f"structpath does not fit together at {pointer}: {message}",
                      details={"pointer": pointer})


def _topological_order(succ: Sequence[Sequence[int]], coords: Sequence[Cell]) -> list[int]:
    indegree = [0] * len(succ)
    for ss in succ:
        for s in ss:
            indegree[s] += 1
    queue = deque(i for i, d in enumerate(indegree) if d == 0)
    order: list[int] = []
    while queue:
        i = queue.popleft()
        order.append(i)
        for s in succ[i]:
            indegree[s] -= 1
            if indegree[s] == 0:
                queue.append(s)
    if len(order) != len(succ):
        stuck = next(i for i, d in enumerate(indegree) if d > 0)
        raise _fail(f"structpath has a cycle through {list(coords[stuck])}", "/edges")
    return order


def _outside(heights: list[list[int]], width: int, depth: int) -> set[Cell]:
    """Empty cells (the one-cell border included) connected to the outside of the box."""
    def empty(c: Cell) -> bool:
        x, y = c
        return not (0 <= x < width and 0 <= y < depth) or heights[y][x] == 0

    start = (-1, -1)
    seen = {start}
    queue = deque([start])
    while queue:
        x, y = queue.popleft()
        for dx, dy in DIRECTIONS:
            n = (x + dx, y + dy)
            if -1 <= n[0] <= width and -1 <= n[1] <= depth and n not in seen and empty(n):
                seen.add(n)
                queue.append(n)
    return seen


def _prune_spurs(tour: list[Cell]) -> list[Cell]:
    """Drop dead ends (a walk in and back out of a one-cell-wide gap): robots would meet there
    head on. Repeats, also across the wrap-around, until the cyclic tour has no ``a b a``."""
    def one_pass(cells: list[Cell]) -> list[Cell]:
        stack: list[Cell] = []
        for c in cells:
            if len(stack) >= 2 and stack[-2] == c:
                stack.pop()
            else:
                stack.append(c)
        return stack

    while len(tour) > 2:
        pruned = one_pass(tour)
        half = len(pruned) // 2
        pruned = one_pass(pruned[half:] + pruned[:half])  # catch spurs across the seam
        if len(pruned) == len(tour):
            break
        tour = pruned
    return tour


def ring_tour(heights: list[list[int]], width: int, depth: int) -> list[Cell]:
    """The clockwise walk on the ground around the structure, keeping it on the right hand.

    The ring is the set of outside empty cells 8-adjacent to a site; a right-hand wall follower
    over those cells visits them in order (a cell may repeat where the ring pinches).
    """
    outside = _outside(heights, width, depth)

    def is_site(x: int, y: int) -> bool:
        return 0 <= x < width and 0 <= y < depth and heights[y][x] > 0

    ring = {(x, y) for (x, y) in outside
            if any(is_site(x + dx, y + dy) for dx in (-1, 0, 1) for dy in (-1, 0, 1))}
    top = next((x, y) for y in range(depth) for x in range(width) if heights[y][x] > 0)
    start, heading = (top[0], top[1] - 1), 0  # above the first site, walking east
    tour: list[Cell] = []
    cell, d = start, heading
    for _ in range(4 * len(ring) + 8):
        tour.append(cell)
        for turn in (1, 0, 3, 2):  # right, straight, left, back
            nd = (d + turn) % 4
            nxt = (cell[0] + DIRECTIONS[nd][0], cell[1] + DIRECTIONS[nd][1])
            if nxt in ring:
                cell, d = nxt, nd
                break
        else:  # a ring of one cell cannot happen: a site has at least 8 ring cells around it
            break
        if cell == start and d == heading:
            break
    return tour


#: Where in the document each structural rule of the verifier points.
RULE_POINTERS = {"E601": "/edges", "E602": "/edges", "E603": "/edges", "E604": "/entry",
                 "E605": "/exits", "E606": "/edges", "E612": "/path"}


def _refused(violation: Violation, doc: dict[str, Any]) -> InputError:
    """E403 for a structural rule the verifier says the document breaks, at its place."""
    pointer = RULE_POINTERS.get(violation.code, "/")
    if violation.code == "E601" and len(violation.sites) == 2:
        edge = [list(violation.sites[0]), list(violation.sites[1])]
        pointer = next((f"/edges/{k}" for k, e in enumerate(doc.get("edges", []))
                        if e == edge), pointer)
    return _fail(f"{violation.message} (rule {violation.code} of termesc verify; robots cannot "
                 "follow this structpath)", pointer)


def build_world(doc: dict[str, Any], parsed: ParsedStructpath | None = None) -> World:
    """Read a structpath document (the parsed JSON) into a :class:`World`.

    The document is read by the verifier's parser (``parsed``, when the caller has it already)
    and must keep the verifier's structural rules (edges between neighbours, every site
    covered and reached from the one entry, no cycle, the exits declared, a path that is its
    edges); :class:`InputError` E402 or E403 names the place otherwise. The height, trench and
    no-sandwich rules are left for robots to break: showing what then happens is what the
    simulator is for.
    """
    if not isinstance(doc, dict):
        raise _fail("a structpath document must be a JSON object", "/")
    if parsed is None:
        parsed = parse_document(doc)
    structural = [v for v in check_static(parsed)[0] if v.code in STRUCTURAL_CODES]
    if structural:
        raise _refused(structural[0], doc)
    structure = parsed.structure
    width, depth = structure.width, structure.depth
    grid: list[list[int]] = structure.target.tolist()
    coords = tuple((x, y) for y in range(depth) for x in range(width) if grid[y][x] > 0)
    index = {c: i for i, c in enumerate(coords)}
    target = tuple(grid[y][x] for x, y in coords)
    succ_sets: list[list[int]] = [[] for _ in coords]
    pred_sets: list[list[int]] = [[] for _ in coords]
    for a, b in parsed.edges:  # distinct, in document order
        ia, ib = index[a], index[b]
        succ_sets[ia].append(ib)
        pred_sets[ib].append(ia)
    order = _topological_order(succ_sets, coords)
    topo = [0] * len(coords)
    for pos, i in enumerate(order):
        topo[i] = pos
    entry = index[parsed.entry]
    # Robots leave from sites without a successor; the entry of a one-site structure is one.
    exits = tuple(i for i in range(len(coords)) if not succ_sets[i])

    def site_at(x: int, y: int) -> int:
        return index.get((x, y), -1)

    opposite = tuple(((site_at(x - 1, y), site_at(x + 1, y)),
                      (site_at(x, y - 1), site_at(x, y + 1))) for x, y in coords)
    full = ring_tour(grid, width, depth)
    placed = _walk_and_doors(full, _prune_spurs(list(full)), coords, entry, exits, pred_sets)
    if isinstance(placed, int):
        role, where = ("entry", "/entry") if placed == entry else ("exit", "/exits")
        raise _fail(f"{role} {list(coords[placed])} has no empty ground cell beside it outside "
                    "the structure: robots could not "
                    + ("climb onto it" if role == "entry" else "step off it"), where)
    tour, entry_pos, exit_pos = placed
    return World(
        name=structure.name, kind=parsed.kind, width=width, depth=depth, coords=coords,
        index=index, target=target, succ=tuple(tuple(s) for s in succ_sets),
        pred=tuple(tuple(p) for p in pred_sets), topo=tuple(topo), entry=entry, exits=exits,
        opposite=opposite, tour=tuple(tour), entry_ground_pos=entry_pos,
        exit_ground_pos=exit_pos,
    )


def _walk_and_doors(full: Sequence[Cell], pruned: Sequence[Cell], coords: Sequence[Cell],
                    entry: int, exits: Sequence[int], pred: Sequence[Sequence[int]],
                    ) -> tuple[list[Cell], int, dict[int, int]] | int:
    """The cells robots walk, the position of the cell they climb onto the entry from, and
    where they come back to after leaving from each exit; or the first door-less site.

    Robots climb on and step off in a straight line where they can: the entry is climbed from
    the side opposite its first successor, an exit left on the side opposite its predecessor,
    else the first ring cell beside it. Robots walk the ring with its dead ends pruned. If the
    entry's cell lies in a dead end, the walk ends with the way into it (robots only ever go in
    there, to climb on); a robot leaving from an exit into a dead end comes back from the cache
    to the dead end's mouth on the ring.
    """
    in_ring = set(full)
    full_first: dict[Cell, int] = {}
    for i, c in enumerate(full):
        full_first.setdefault(c, i)
    on_walk = set(pruned)

    def door(site: int, towards: int | None) -> Cell | None:
        x, y = coords[site]
        candidates: list[Cell] = []
        if towards is not None:
            tx, ty = coords[towards]
            candidates.append((x - (tx - x), y - (ty - y)))
        candidates += [(x + dx, y + dy) for dx, dy in DIRECTIONS]
        return next((c for c in candidates if c in in_ring), None)

    def way_in(cell: Cell) -> tuple[Cell, list[Cell]]:
        """The mouth on the pruned walk of the dead end holding ``cell``, and the way in."""
        if cell in on_walk:
            return cell, []
        i = full_first[cell]
        tail = [cell]
        j = i - 1
        while full[j % len(full)] not in on_walk:
            tail.append(full[j % len(full)])
            j -= 1
        return full[j % len(full)], tail[::-1]

    succ_of_entry = [i for i, ps in enumerate(pred) if entry in ps]
    entry_door = door(entry, min(succ_of_entry) if succ_of_entry else None)
    if entry_door is None:
        return entry
    exit_doors: dict[int, Cell] = {}
    for e in exits:
        cell = door(e, min(pred[e]) if pred[e] else None)
        if cell is None:
            return e
        exit_doors[e] = cell
    mouth, tail = way_in(entry_door)
    walk = list(pruned)
    if tail:  # rotate so that the walk ends at the mouth, then goes in to the entry's cell
        k = walk.index(mouth)
        walk = walk[k + 1:] + walk[:k + 1] + tail
    first: dict[Cell, int] = {}
    for i, c in enumerate(walk):
        first.setdefault(c, i)
    entry_pos = len(walk) - 1 if tail else first[entry_door]
    exit_pos = {e: first[way_in(cell)[0]] for e, cell in exit_doors.items()}
    return walk, entry_pos, exit_pos
