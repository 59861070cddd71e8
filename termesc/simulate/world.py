"""The static world of a simulation, read from a structpath document.

Sites are numbered in row-major order; the DAG (as offset tables: site ``i``'s successors are
``succ_list[succ_start[i]:succ_start[i + 1]]``, in the order of the document's edges), its
topological order and the ground ring around the structure (the cells robots walk clockwise on)
are computed once here, with whole-array steps, so that a million-site world takes seconds. The
Python step loop reads the same facts as tuples (``succ``, ``pred``, ``coords``, ...), made from
the arrays when first asked for.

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

import importlib
from collections import deque
from collections.abc import Collection, Sequence
from dataclasses import dataclass
from functools import cached_property
from itertools import chain
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

from termesc.collector import gc_paused
from termesc.errors import InputError
from termesc.verify import STRUCTURAL_CODES
from termesc.verify.document import ParsedStructpath, parse_document
from termesc.verify.report import Violation
from termesc.verify.static import check_static
from termesc.wording import site_text, sites_text

if TYPE_CHECKING:
    from termesc.simulate.removal_plan import RemovalWorld

Cell = tuple[int, int]
IntArray = npt.NDArray[np.int64]

#: Clockwise on the page (x to the right, y downwards): east, south, west, north.
DIRECTIONS: tuple[Cell, ...] = ((1, 0), (0, 1), (-1, 0), (0, -1))


@dataclass(frozen=True, eq=False)
class World:
    """Everything about a structure and its structpath that does not change while robots work."""

    name: str
    kind: str
    width: int
    depth: int
    xs: IntArray  # site index -> x
    ys: IntArray  # site index -> y
    target_array: IntArray  # heights + temporary, per site
    succ_start: IntArray
    succ_list: IntArray
    pred_start: IntArray
    pred_list: IntArray
    #: site index -> position in a topological order (entry is 0)
    topo_array: IntArray
    #: per site its west, east, north and south neighbour (site index or -1)
    opposite_array: IntArray
    entry: int
    exits: tuple[int, ...]
    tour: tuple[Cell, ...]  # ground ring cells in clockwise walking order (cyclic)
    entry_ground_pos: int  # tour index of the ground cell robots climb onto the entry from
    exit_ground_pos: dict[int, int]  # exit site -> tour index robots come back to after it
    #: the chance of each successor edge (aligned with ``succ_list``) where the document gives
    #: split probabilities (format 1.1), None where every split is uniform
    chances: npt.NDArray[np.float64] | None = None
    #: permanent heights per site (without temporary blocks), read for a removal plan only
    permanent: tuple[int, ...] = ()
    #: the removal plan (format 1.1), or None: the document describes the build alone
    removal: RemovalWorld | None = None

    @property
    def sites(self) -> int:
        return int(self.xs.shape[0])

    @property
    def blocks_expected(self) -> int:
        """Blocks robots must attach: the whole target minus the marker on the entry."""
        return int(self.target_array.sum()) - 1

    @property
    def has_merges(self) -> bool:
        return bool((np.diff(self.pred_start) > 1).any())

    @cached_property
    def coords(self) -> tuple[Cell, ...]:
        """Site index -> (x, y)."""
        return tuple(zip(self.xs.tolist(), self.ys.tolist(), strict=True))

    @cached_property
    def index(self) -> dict[Cell, int]:
        """(x, y) -> site index."""
        return {c: i for i, c in enumerate(self.coords)}

    @cached_property
    def target(self) -> tuple[int, ...]:
        return tuple(self.target_array.tolist())

    @cached_property
    def succ(self) -> tuple[tuple[int, ...], ...]:
        return _groups(self.succ_start, self.succ_list)

    @cached_property
    def pred(self) -> tuple[tuple[int, ...], ...]:
        return _groups(self.pred_start, self.pred_list)

    @cached_property
    def topo(self) -> tuple[int, ...]:
        return tuple(self.topo_array.tolist())

    @cached_property
    def opposite(self) -> tuple[tuple[tuple[int, int], tuple[int, int]], ...]:
        """Opposite-neighbour pairs of each site, for the no-sandwich check:
        ((west, east), (north, south)), each a site index or -1 off the structure."""
        rows = self.opposite_array.tolist()
        return tuple(((w, e), (n, s)) for w, e, n, s in rows)

    @cached_property
    def cumulative_array(self) -> npt.NDArray[np.float64] | None:
        """Per successor edge (aligned with ``succ_list``), the running sum of the chances of
        its site's edges up to it, each split's chances scaled to sum to 1 and its last edge
        set to exactly 1 (so the last successor closes the interval); None if uniform. Both
        step loops read these same numbers."""
        if self.chances is None:
            return None
        tails = np.repeat(np.arange(self.sites), np.diff(self.succ_start))
        total = np.bincount(tails, weights=self.chances, minlength=self.sites)
        share = self.chances / total[tails]
        cum = share.copy()
        place = np.arange(len(tails)) - self.succ_start[tails]
        for k in range(1, int(place.max(initial=0)) + 1):  # a running sum, in edge order
            at = np.flatnonzero(place == k)
            cum[at] = cum[at - 1] + share[at]
        cum[self.succ_start[1:][np.diff(self.succ_start) > 0] - 1] = 1.0
        return cum

    @cached_property
    def cumulative(self) -> tuple[tuple[float, ...] | None, ...]:
        """Per site, :attr:`cumulative_array` for its successors where it splits and the
        document gives chances; None where robots choose uniformly."""
        table: list[tuple[float, ...] | None] = [None] * self.sites
        cum = self.cumulative_array
        if cum is None:
            return tuple(table)
        starts = self.succ_start.tolist()
        values = cum.tolist()
        for a in np.flatnonzero(np.diff(self.succ_start) > 1).tolist():
            table[a] = tuple(values[starts[a]:starts[a + 1]])
        return tuple(table)


def _groups(start: IntArray, flat: IntArray) -> tuple[tuple[int, ...], ...]:
    items = flat.tolist()
    bounds = start.tolist()
    return tuple(tuple(items[bounds[i]:bounds[i + 1]]) for i in range(len(bounds) - 1))


def _loop() -> Any:
    """The compiled helpers (``_buildloop``), or None where they were not built."""
    try:
        return importlib.import_module("termesc.simulate._buildloop")
    except ImportError:
        return None


def _fail(message: str, pointer: str) -> InputError:
    """E403 at a JSON pointer (``/edges/3``), written as the verifier's reader writes it."""
    return InputError("E403", f"structpath does not fit together at {pointer}: {message}",
                      details={"pointer": pointer})


def _cell(value: Any, where: str) -> Cell:
    if (not isinstance(value, list | tuple) or len(value) != 2
            or not all(isinstance(v, int) and not isinstance(v, bool) for v in value)):
        raise _fail(f"expected [x, y] integers, found {value!r}", where)
    return int(value[0]), int(value[1])


def _grid(rows: Any, width: int, depth: int, where: str) -> IntArray:
    """A height grid, checked with whole-array tests (the place is found only on failure)."""
    if not isinstance(rows, list) or len(rows) != depth:
        raise _fail(f"expected {depth} rows", where)
    if set(map(type, rows)) == {list} and set(map(len, rows)) == {width}:
        values = list(chain.from_iterable(rows))
        if set(map(type, values)) == {int} and min(values) >= 0:
            return np.array(values, dtype=np.int64).reshape(depth, width)
    for y, row in enumerate(rows):
        if not isinstance(row, list) or len(row) != width:
            raise _fail(f"row {y} must have {width} cells", f"{where}/{y}")
        for x, v in enumerate(row):
            if not isinstance(v, int) or isinstance(v, bool) or v < 0:
                raise _fail(f"expected a non-negative integer, found {v!r}", f"{where}/{y}/{x}")
    return np.array(rows, dtype=np.int64).reshape(depth, width)


def _targets(doc: dict[str, Any]) -> tuple[str, IntArray, int, int]:
    struct = doc.get("structure")
    if not isinstance(struct, dict):
        raise _fail("missing 'structure' object", "/structure")
    width, depth = struct.get("width"), struct.get("depth")
    if not isinstance(width, int) or not isinstance(depth, int) or width < 1 or depth < 1:
        raise _fail("width and depth must be positive integers", "/structure")
    heights = _grid(struct.get("heights"), width, depth, "/structure/heights")
    temporary = struct.get("temporary")
    if temporary is not None:
        heights = heights + _grid(temporary, width, depth, "/structure/temporary")
    return str(struct.get("name", "")), heights, width, depth


def _csr(n: int, keys: IntArray, values: IntArray) -> tuple[IntArray, IntArray]:
    """Offsets and values grouped by key, keeping the given order within each key."""
    order = np.argsort(keys, kind="stable")
    start = np.zeros(n + 1, dtype=np.int64)
    np.cumsum(np.bincount(keys, minlength=n), out=start[1:])
    return start, values[order].astype(np.int64)


def _topological_order(succ_start: IntArray, succ_list: IntArray) -> IntArray | None:
    """Kahn's order: sources in index order, then each site as its last predecessor is taken
    (first in, first out); None if there is a cycle."""
    n = len(succ_start) - 1
    loop = _loop()
    if loop is not None:
        order = np.empty(n, dtype=np.int64)
        count = loop.topological_order(succ_start, succ_list, order)
        return order if count == n else None
    indegree = np.bincount(succ_list, minlength=n).tolist()
    starts, flat = succ_start.tolist(), succ_list.tolist()
    queue = deque(i for i, d in enumerate(indegree) if d == 0)
    out: list[int] = []
    while queue:
        i = queue.popleft()
        out.append(i)
        for s in flat[starts[i]:starts[i + 1]]:
            indegree[s] -= 1
            if indegree[s] == 0:
                queue.append(s)
    return np.array(out, dtype=np.int64) if len(out) == n else None


def _reach(start: IntArray, flat: IntArray, source: int) -> IntArray:
    """Steps from ``source`` along the edges (-1: not reachable)."""
    from termesc.simulate.bounds import distances

    dist = np.full(len(start) - 1, -1, dtype=np.int64)
    dist[source] = 0
    return distances(start, flat, dist)


def _outside_mask(grid: IntArray) -> npt.NDArray[np.bool_]:
    """Empty cells of the grid padded by one that connect to the outside of the box."""
    depth, width = grid.shape
    empty = np.ones((depth + 2, width + 2), dtype=bool)
    empty[1:-1, 1:-1] = grid == 0
    cells = np.flatnonzero(empty.ravel())
    slot = np.full(empty.size, -1, dtype=np.int64)
    slot[cells] = np.arange(len(cells))
    w = width + 2
    heads: list[IntArray] = []
    tails: list[IntArray] = []
    for step, ok in ((1, (cells % w) < w - 1), (-1, (cells % w) > 0), (w, cells < empty.size - w),
                     (-w, cells >= w)):
        near = cells[ok] + step
        keep = empty.ravel()[near]
        tails.append(slot[cells[ok][keep]])
        heads.append(slot[near[keep]])
    start, flat = _csr(len(cells), np.concatenate(tails), np.concatenate(heads))
    dist = _reach(start, flat, int(slot[0]))
    mask = np.zeros(empty.size, dtype=bool)
    mask[cells[dist >= 0]] = True
    return mask.reshape(empty.shape)


def ring_tour(heights: Sequence[Sequence[int]] | IntArray, width: int, depth: int
              ) -> list[Cell]:
    """The clockwise walk on the ground around the structure, keeping it on the right hand.

    The ring is the set of outside empty cells 8-adjacent to a site; a right-hand wall follower
    over those cells visits them in order (a cell may repeat where the ring pinches: the walk
    robots make drops the loops, :func:`_erase_loops`).
    """
    grid = np.asarray(heights, dtype=np.int64).reshape(depth, width)
    outside = _outside_mask(grid)
    site = np.zeros((depth + 4, width + 4), dtype=bool)
    site[2:-2, 2:-2] = grid > 0
    near = np.zeros((depth + 2, width + 2), dtype=bool)
    for dy in (-1, 0, 1):
        for dx in (-1, 0, 1):
            near |= site[1 + dy:depth + 3 + dy, 1 + dx:width + 3 + dx]
    ys, xs = np.nonzero(outside & near)
    ring = set(zip((xs - 1).tolist(), (ys - 1).tolist(), strict=True))
    first = int(np.flatnonzero(grid.ravel() > 0)[0])
    top = (first % width, first // width)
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


def _erase_loops(tour: list[Cell]) -> list[Cell]:
    """Drop what robots would walk into and back out of: dead ends (a walk in and back out of a
    one-cell-wide gap) and bays behind a neck one cell wide (a courtyard whose door is a single
    cell: the walk passes the door twice). Robots going in would meet those coming out head on
    there, and a bay's loop could fill with robots each waiting for the one ahead, for good.
    The walk from its start with its loops erased (where a cell comes again, the walk since its
    first visit is dropped): each cell once, the start kept (it is on the outside of the
    structure, never behind a neck)."""
    out: list[Cell] = []
    at: dict[Cell, int] = {}
    for c in tour:
        k = at.get(c)
        if k is None:
            at[c] = len(out)
            out.append(c)
            continue
        for dropped in out[k + 1:]:
            del at[dropped]
        del out[k + 1:]
    return out


def door_cell(end: Cell, towards: Cell | None, ring: Collection[Cell], kept: Collection[Cell]
              ) -> Cell | None:
    """The ground cell robots step between ``end`` and the ground at: straight on from
    ``towards`` where that cell is on the ``ring``, else the first ring cell beside ``end`` that
    the walk robots make ``kept``, else the first ring cell beside it (in a dead end or a bay
    behind a one-cell neck, served from its mouth); None where no ring cell is beside it."""
    x, y = end
    if towards is not None:
        straight = (2 * x - towards[0], 2 * y - towards[1])
        if straight in ring:
            return straight
    beside = [(x + dx, y + dy) for dx, dy in DIRECTIONS]
    return next((c for c in beside if c in kept), next((c for c in beside if c in ring), None))


def ring_places(full: Sequence[Cell], walk: Sequence[Cell]) -> dict[Cell, int]:
    """For each cell of the wall follower's walk ``full``, its first place on ``walk`` (the walk
    robots make), or for a cell that walk leaves out (in a dead end, or a bay behind a one-cell
    neck) the place of its mouth: the last cell before it on ``full`` that ``walk`` keeps."""
    place: dict[Cell, int] = {}
    for i, c in enumerate(walk):
        place.setdefault(c, i)
    kept = dict(place)
    for i, c in enumerate(full):
        if c in place:
            continue
        j = i - 1
        while full[j % len(full)] not in kept:
            j -= 1
        place[c] = kept[full[j % len(full)]]
    return place


def walk_positions(heights: Sequence[Sequence[int]] | IntArray, width: int, depth: int
                   ) -> tuple[int, dict[Cell, int]]:
    """The length of the walk robots make round the structure (dead ends pruned) and, for each
    ground-ring cell, its place on that walk, or for a cell in a pruned dead end the place of the
    dead end's mouth: the cells robots rejoin at and set off from."""
    full = ring_tour(heights, width, depth)
    pruned = _erase_loops(list(full))
    place = ring_places(full, pruned)
    return len(pruned), place


def _edge_ends(edges: list[Any], index: IntArray, width: int, depth: int) -> IntArray:
    """The edges as (tail, head) site indices, checked; a located E403 at the first bad one."""
    if edges and set(map(type, edges)) <= {list, tuple} and set(map(len, edges)) == {2}:
        ends = list(chain.from_iterable(edges))
        if set(map(type, ends)) <= {list, tuple} and set(map(len, ends)) == {2}:
            numbers = list(chain.from_iterable(ends))
            if set(map(type, numbers)) == {int}:
                xy = np.array(numbers, dtype=np.int64).reshape(-1, 2, 2)
                x, y = xy[:, :, 0], xy[:, :, 1]
                inside = (x >= 0) & (x < width) & (y >= 0) & (y < depth)
                ids = np.where(inside, index[np.clip(y, 0, depth - 1), np.clip(x, 0, width - 1)],
                               -1)
                step = np.abs(x[:, 0] - x[:, 1]) + np.abs(y[:, 0] - y[:, 1])
                if (ids >= 0).all() and (step == 1).all():
                    return ids
    for k, edge in enumerate(edges):  # something is wrong: find and name it
        if not isinstance(edge, list | tuple) or len(edge) != 2:
            raise _fail("an edge is [[x, y], [x, y]]", f"/edges/{k}")
        a, b = _cell(edge[0], f"/edges/{k}/0"), _cell(edge[1], f"/edges/{k}/1")
        for c in (a, b):
            if not (0 <= c[0] < width and 0 <= c[1] < depth) or index[c[1], c[0]] < 0:
                raise _fail(f"edge end {site_text(c)} is not a site", f"/edges/{k}")
        if abs(a[0] - b[0]) + abs(a[1] - b[1]) != 1:
            raise _fail(f"edge {site_text(a)} -> {site_text(b)} joins sites that are not "
                        "4-adjacent",
                        f"/edges/{k}")
    return np.zeros((0, 2), dtype=np.int64)


def _chances_of(doc: dict[str, Any], count: int) -> npt.NDArray[np.float64] | None:
    """The document's ``probabilities``, one per edge in document order (format 1.1)."""
    chances = doc.get("probabilities")
    if chances is None:
        return None
    if not isinstance(chances, list) or len(chances) != count:
        raise _fail("'probabilities' must hold one chance per edge", "/probabilities")
    if not chances:
        return np.zeros(0)
    if set(map(type, chances)) <= {int, float}:
        values = np.array(chances, dtype=np.float64)
        if values.min() > 0 and values.max() <= 1:
            return values
    for k, p in enumerate(chances):
        if isinstance(p, bool) or not isinstance(p, int | float) or not 0 < p <= 1:
            raise _fail(f"a chance is a number in (0, 1], not {p!r}", f"/probabilities/{k}")
    return np.array(chances, dtype=np.float64)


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
    and must keep the verifier's structural rules (edges between neighbours, every site covered
    and reached from the one entry, no cycle, the exits declared, a path that is its edges):
    one parser and one set of rules for both. :class:`InputError` (E402, E403) names the place
    otherwise. The height, trench and no-sandwich rules are left for robots to break: showing
    what then happens is what the simulator is for.
    """
    if not isinstance(doc, dict):
        raise _fail("a structpath document must be a JSON object", "/")
    with gc_paused():  # millions of small lists and tuples
        if parsed is None:
            parsed = parse_document(doc)
        structural = [v for v in check_static(parsed)[0] if v.code in STRUCTURAL_CODES]
        if structural:
            raise _refused(structural[0], doc)
        return _build(doc, parsed)


def _build(doc: dict[str, Any], parsed: ParsedStructpath | None = None) -> World:
    """The world; from the verifier's arrays where the document has been parsed already
    (heights, edges once each in document order, chances), else read here."""
    if not isinstance(doc, dict):
        raise _fail("a structpath document must be a JSON object", "/")
    if parsed is not None:
        structure = parsed.structure
        name, width, depth = structure.name, structure.width, structure.depth
        grid = np.asarray(structure.target, dtype=np.int64)
    else:
        name, grid, width, depth = _targets(doc)
    ys, xs = np.nonzero(grid > 0)
    n = len(xs)
    if not n:
        raise _fail("the structure has no site", "/structure/heights")
    index = np.full((depth, width), -1, dtype=np.int64)
    index[ys, xs] = np.arange(n)
    target = grid[ys, xs].astype(np.int64)
    entry_cell = _cell(doc.get("entry"), "/entry")
    ex, ey = entry_cell
    if not (0 <= ex < width and 0 <= ey < depth) or index[ey, ex] < 0:
        raise _fail(f"entry {site_text(entry_cell)} is not a site", "/entry")
    if parsed is not None:
        ends = index.ravel()[parsed.edge_ids].reshape(-1, 2)
        chances = (None if parsed.probabilities is None
                   else np.asarray(parsed.probabilities, dtype=np.float64))
    else:
        edges = doc.get("edges")
        if not isinstance(edges, list):
            raise _fail("missing 'edges' list", "/edges")
        ends = _edge_ends(edges, index, width, depth)
        chances = _chances_of(doc, len(ends))
    # each edge once, in the order it is first written
    keys = ends[:, 0] * n + ends[:, 1]
    _, first = np.unique(keys, return_index=True)
    first.sort()
    if chances is not None and len(first) != len(ends):
        k = int(np.setdiff1d(np.arange(len(ends)), first)[0])
        raise _fail("the edge is listed twice, so its chance is ambiguous", f"/edges/{k}")
    tails, heads = ends[first, 0], ends[first, 1]
    succ_start, succ_list = _csr(n, tails, heads)
    pred_start, pred_list = _csr(n, heads, tails)
    edge_chance = None if chances is None else chances[first][np.argsort(tails, kind="stable")]
    order = _topological_order(succ_start, succ_list)
    if order is None:
        indegree = np.bincount(succ_list, minlength=n)
        # a site on a cycle: peel the sources away and report the first site left
        stuck = _first_on_cycle(succ_start, succ_list, indegree)
        raise _fail(f"structpath has a cycle through {site_text((int(xs[stuck]), int(ys[stuck])))}",
                    "/edges")
    topo = np.empty(n, dtype=np.int64)
    topo[order] = np.arange(n)
    entry = int(index[ey, ex])
    if pred_start[entry + 1] > pred_start[entry]:
        raise _fail(f"entry {site_text(entry_cell)} has a predecessor", "/entry")
    if target[entry] != 1:
        raise _fail(f"entry {site_text(entry_cell)} must have target height 1", "/entry")
    # Robots leave from sites without a successor; the entry of a one-site structure is one.
    exits = tuple(np.flatnonzero(np.diff(succ_start) == 0).tolist())
    coords_of = tuple(zip(xs.tolist(), ys.tolist(), strict=True))
    declared = doc.get("exits")
    if declared is not None:
        if not isinstance(declared, list):
            raise _fail("'exits' must be a list", "/exits")
        named = {_cell(e, f"/exits/{k}") for k, e in enumerate(declared)}
        actual = {coords_of[i] for i in exits}
        if named != actual:
            raise _fail(f"exits {sites_text(sorted(named))} are not the sites without a "
                        f"successor {sorted(map(list, actual))}", "/exits")
    unreached = np.flatnonzero(_reach(succ_start, succ_list, entry) < 0)
    if unreached.size:
        first_site = coords_of[int(unreached[0])]
        raise _fail(f"site {site_text(first_site)} is not reachable from the entry", "/edges")
    opposite = opposite_sites(index, xs, ys)
    full = ring_tour(grid, width, depth)
    placed = doors(full, coords_of, entry, exits, succ_start, succ_list, pred_start, pred_list)
    if isinstance(placed, int):
        role, where = ("entry", "/entry") if placed == entry else ("exit", "/exits")
        raise _fail(f"{role} {site_text(coords_of[placed])} has no empty ground cell beside it "
                    "outside the structure: robots could not "
                    + ("climb onto it" if role == "entry" else "step off it"), where)
    tour, entry_pos, exit_pos = placed
    removal = None
    permanent: tuple[int, ...] = ()
    if "removal" in doc:
        from termesc.simulate.removal_plan import permanent_heights, read_removal

        removal = read_removal(doc, {c: i for i, c in enumerate(coords_of)},
                               ring_places(full, tour), set(tour))
        permanent = permanent_heights(doc, coords_of)
    world = World(
        name=name, kind=str(doc.get("kind", "graph")), width=width, depth=depth,
        xs=xs.astype(np.int64), ys=ys.astype(np.int64), target_array=target,
        succ_start=succ_start, succ_list=succ_list, pred_start=pred_start,
        pred_list=pred_list, topo_array=topo, opposite_array=opposite.astype(np.int64),
        entry=entry, exits=exits, tour=tuple(tour), entry_ground_pos=entry_pos,
        exit_ground_pos=exit_pos, chances=edge_chance, permanent=permanent, removal=removal)
    world.__dict__["coords"] = coords_of  # made anyway: spare the property the work
    return world


def _first_on_cycle(succ_start: IntArray, succ_list: IntArray, indegree: IntArray) -> int:
    """The lowest-numbered site that peeling away sources never frees (it is on or after a
    cycle), as the Python loop reported it."""
    left = indegree.tolist()
    starts, flat = succ_start.tolist(), succ_list.tolist()
    queue = deque(i for i, d in enumerate(left) if d == 0)
    while queue:
        i = queue.popleft()
        for s in flat[starts[i]:starts[i + 1]]:
            left[s] -= 1
            if left[s] == 0:
                queue.append(s)
    return next(i for i, d in enumerate(left) if d > 0)


def opposite_sites(index: IntArray, xs: IntArray, ys: IntArray) -> IntArray:
    """For every site, its four neighbours' site numbers (-1: no site), in the order of the
    step loop's opposite pairs."""
    depth, width = index.shape
    padded = np.full((depth + 2, width + 2), -1, dtype=np.int64)
    padded[1:-1, 1:-1] = index
    return np.stack([padded[ys + 1, xs], padded[ys + 1, xs + 2], padded[ys, xs + 1],
                     padded[ys + 2, xs + 1]], axis=1)


def doors(full: Sequence[Cell], coords: Sequence[Cell], entry: int, exits: Sequence[int],
          succ_start: IntArray, succ_list: IntArray, pred_start: IntArray, pred_list: IntArray
          ) -> tuple[list[Cell], int, dict[int, int]] | int:
    """:func:`_walk_and_doors` for a structpath in CSR form: the ground tour and where robots
    step on and off (or the site that has no ground beside it)."""
    first_pred = {e: int(pred_list[pred_start[e]:pred_start[e + 1]].min())
                  for e in exits if pred_start[e + 1] > pred_start[e]}
    first_succ = min(succ_list[succ_start[entry]:succ_start[entry + 1]].tolist(), default=None)
    return _walk_and_doors(full, _erase_loops(list(full)), coords, entry, exits, first_succ,
                           first_pred)


def _walk_and_doors(full: Sequence[Cell], pruned: Sequence[Cell], coords: Sequence[Cell],
                    entry: int, exits: Sequence[int], entry_succ: int | None,
                    exit_pred: dict[int, int]) -> tuple[list[Cell], int, dict[int, int]] | int:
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
        return door_cell(coords[site], None if towards is None else coords[towards], in_ring,
                         on_walk)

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

    entry_door = door(entry, entry_succ)
    if entry_door is None:
        return entry
    exit_doors: dict[int, Cell] = {}
    for e in exits:
        cell = door(e, exit_pred.get(e))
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
