"""The static world of a simulation, read from a structpath document.

Sites are numbered in row-major order; the DAG, its topological order and the ground ring around
the structure (the cells robots walk clockwise on) are computed once here so that the step loop
in :mod:`termesc.simulate.engine` only does list look-ups.

>>> doc = {"structure": {"name": "line", "width": 3, "depth": 1, "heights": [[1, 1, 1]]},
...        "kind": "path", "entry": [0, 0], "exits": [[2, 0]],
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
    # Per site, the cumulative chances of its successors (in ``succ`` order) where the document
    # gives split probabilities (format 1.1); None where robots choose uniformly.
    cumulative: tuple[tuple[float, ...] | None, ...] = ()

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


def _cell(value: Any, where: str) -> Cell:
    if (not isinstance(value, list | tuple) or len(value) != 2
            or not all(isinstance(v, int) and not isinstance(v, bool) for v in value)):
        raise _fail(f"expected [x, y] integers, found {value!r}", where)
    return int(value[0]), int(value[1])


def _grid(rows: Any, width: int, depth: int, where: str) -> list[list[int]]:
    if not isinstance(rows, list) or len(rows) != depth:
        raise _fail(f"expected {depth} rows", where)
    out: list[list[int]] = []
    for y, row in enumerate(rows):
        if not isinstance(row, list) or len(row) != width:
            raise _fail(f"row {y} must have {width} cells", f"{where}/{y}")
        for x, v in enumerate(row):
            if not isinstance(v, int) or isinstance(v, bool) or v < 0:
                raise _fail(f"expected a non-negative integer, found {v!r}", f"{where}/{y}/{x}")
        out.append([int(v) for v in row])
    return out


def _targets(doc: dict[str, Any]) -> tuple[str, list[list[int]], int, int]:
    struct = doc.get("structure")
    if not isinstance(struct, dict):
        raise _fail("missing 'structure' object", "/structure")
    width, depth = struct.get("width"), struct.get("depth")
    if not isinstance(width, int) or not isinstance(depth, int) or width < 1 or depth < 1:
        raise _fail("width and depth must be positive integers", "/structure")
    heights = _grid(struct.get("heights"), width, depth, "/structure/heights")
    temporary = struct.get("temporary")
    if temporary is not None:
        temp = _grid(temporary, width, depth, "/structure/temporary")
        heights = [[h + t for h, t in zip(hr, tr, strict=True)]
                   for hr, tr in zip(heights, temp, strict=True)]
    return str(struct.get("name", "")), heights, width, depth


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


def walk_positions(heights: list[list[int]], width: int, depth: int
                   ) -> tuple[int, dict[Cell, int]]:
    """The length of the walk robots make round the structure (dead ends pruned) and, for each
    ground-ring cell, its place on that walk, or for a cell in a pruned dead end the place of the
    dead end's mouth: the cells robots rejoin at and set off from."""
    full = ring_tour(heights, width, depth)
    pruned = _prune_spurs(list(full))
    place: dict[Cell, int] = {}
    for i, c in enumerate(pruned):
        place.setdefault(c, i)
    for i, c in enumerate(full):
        if c in place:
            continue
        j = i - 1
        while full[j % len(full)] not in place:
            j -= 1
        place[c] = place[full[j % len(full)]]
    return len(pruned), place


def build_world(doc: dict[str, Any]) -> World:
    """Read a structpath document (the parsed JSON) into a :class:`World`.

    Raises :class:`InputError` (E403) naming the place when the document does not fit together.
    """
    if not isinstance(doc, dict):
        raise _fail("a structpath document must be a JSON object", "/")
    name, grid, width, depth = _targets(doc)
    coords = tuple((x, y) for y in range(depth) for x in range(width) if grid[y][x] > 0)
    if not coords:
        raise _fail("the structure has no site", "/structure/heights")
    index = {c: i for i, c in enumerate(coords)}
    target = tuple(grid[y][x] for x, y in coords)
    entry_cell = _cell(doc.get("entry"), "/entry")
    if entry_cell not in index:
        raise _fail(f"entry {list(entry_cell)} is not a site", "/entry")
    edges = doc.get("edges")
    if not isinstance(edges, list):
        raise _fail("missing 'edges' list", "/edges")
    succ_sets: list[list[int]] = [[] for _ in coords]
    pred_sets: list[list[int]] = [[] for _ in coords]
    for k, edge in enumerate(edges):
        if not isinstance(edge, list | tuple) or len(edge) != 2:
            raise _fail("an edge is [[x, y], [x, y]]", f"/edges/{k}")
        a, b = _cell(edge[0], f"/edges/{k}/0"), _cell(edge[1], f"/edges/{k}/1")
        for c in (a, b):
            if c not in index:
                raise _fail(f"edge end {list(c)} is not a site", f"/edges/{k}")
        if abs(a[0] - b[0]) + abs(a[1] - b[1]) != 1:
            raise _fail(f"edge {list(a)} -> {list(b)} joins sites that are not 4-adjacent",
                        f"/edges/{k}")
        ia, ib = index[a], index[b]
        if ib not in succ_sets[ia]:
            succ_sets[ia].append(ib)
            pred_sets[ib].append(ia)
    order = _topological_order(succ_sets, coords)
    topo = [0] * len(coords)
    for pos, i in enumerate(order):
        topo[i] = pos
    entry = index[entry_cell]
    if pred_sets[entry]:
        raise _fail(f"entry {list(entry_cell)} has a predecessor", "/entry")
    if target[entry] != 1:
        raise _fail(f"entry {list(entry_cell)} must have target height 1", "/entry")
    # Robots leave from sites without a successor; the entry of a one-site structure is one.
    exits = tuple(i for i in range(len(coords)) if not succ_sets[i])
    declared = doc.get("exits")
    if declared is not None:
        if not isinstance(declared, list):
            raise _fail("'exits' must be a list", "/exits")
        named = {_cell(e, f"/exits/{k}") for k, e in enumerate(declared)}
        actual = {coords[i] for i in exits}
        if named != actual:
            raise _fail(f"exits {sorted(map(list, named))} are not the sites without a "
                        f"successor {sorted(map(list, actual))}", "/exits")
    unreached = set(range(len(coords))) - _reachable(entry, succ_sets)
    if unreached:
        first = coords[min(unreached)]
        raise _fail(f"site {list(first)} is not reachable from the entry", "/edges")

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
    cumulative = _cumulative_chances(doc.get("probabilities"), index, succ_sets)
    return World(
        name=name, kind=str(doc.get("kind", "graph")), width=width, depth=depth, coords=coords,
        index=index, target=target, succ=tuple(tuple(s) for s in succ_sets),
        pred=tuple(tuple(p) for p in pred_sets), topo=tuple(topo), entry=entry, exits=exits,
        opposite=opposite, tour=tuple(tour), entry_ground_pos=entry_pos,
        exit_ground_pos=exit_pos, cumulative=cumulative,
    )


def _cumulative_chances(rows: Any, index: dict[Cell, int], succ: Sequence[Sequence[int]],
                        ) -> tuple[tuple[float, ...] | None, ...]:
    """Cumulative split chances per site from the document's ``probabilities`` rows.

    The verifier's reader checks the rows in full (every edge of a listed split, sums of 1);
    here a row that names no edge is refused too, and each split's chances are scaled to sum to
    exactly 1 so that the last successor closes the interval.
    """
    table: list[tuple[float, ...] | None] = [None] * len(succ)
    if rows is None:
        return tuple(table)
    if not isinstance(rows, list):
        raise _fail("'probabilities' must be a list", "/probabilities")
    chances: dict[int, dict[int, float]] = {}
    for k, row in enumerate(rows):
        where = f"/probabilities/{k}"
        if not isinstance(row, list) or len(row) != 3:
            raise _fail("a row is [[x, y], [x, y], p]", where)
        a, b = _cell(row[0], f"{where}/0"), _cell(row[1], f"{where}/1")
        p = row[2]
        if isinstance(p, bool) or not isinstance(p, int | float) or not 0 < p <= 1:
            raise _fail(f"a chance is a number in (0, 1], not {p!r}", f"{where}/2")
        ia, ib = index.get(a, -1), index.get(b, -1)
        if ia < 0 or ib not in succ[ia]:
            raise _fail(f"{list(a)} -> {list(b)} is not an edge", where)
        chances.setdefault(ia, {})[ib] = float(p)
    for ia, given in chances.items():
        if len(succ[ia]) < 2:
            continue
        if set(given) != set(succ[ia]):
            raise _fail(f"the split at {list(next(c for c, i in index.items() if i == ia))} "
                        "does not list every edge out of it", "/probabilities")
        total = sum(given.values())
        running = 0.0
        cum: list[float] = []
        for ib in succ[ia]:
            running += given[ib] / total
            cum.append(running)
        cum[-1] = 1.0
        table[ia] = tuple(cum)
    return tuple(table)


def _reachable(start: int, succ: Sequence[Sequence[int]]) -> set[int]:
    seen = {start}
    stack = [start]
    while stack:
        for s in succ[stack.pop()]:
            if s not in seen:
                seen.add(s)
                stack.append(s)
    return seen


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
