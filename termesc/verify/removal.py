"""Removing temporary blocks (Sec. VI, Alg. 2): the removal plan of a structpath and its rules.

A structpath of format 1.1 may carry a ``removal`` object: the hand-over protocol and one or
more removal paths, walked one after the other once the build is complete. With full heights
``f = p + t`` along a removal path ``s0 .. s(n-1)`` (``p`` permanent, ``t`` temporary), removal
by robots that take the top block of the step they have just come down, when it is temporary,
is safe for any number of robots exactly when (docs/verify.md gives the argument, and the
explicit-robot explorer of :mod:`termesc.verify.phases` confirms it in the tests):

- R0 (E614) every path is simple and 4-connected over sites, the paths are disjoint, and
  together they hold every temporary block; a ``leaves_from`` site lies on its path, not last,
  and the path's next step there is not a build edge;
- R1 (E615) ``f`` is walkable along each path (steps of at most 1), and each starts and ends at
  height <= 1 on the outer perimeter, beside the ground;
- R2 (E616) ``p`` is walkable along each path (else taking a block opens a drop of 2 behind the
  robot that took it, and strands the one following);
- R3 (E617) where ``t_i > 0``, ``p(i+1) <= p(i)`` (the ground beyond the last site counts as
  0): else the lowest temporary block of ``s_i`` can never be taken.

>>> rows = [[1, 1, 1]]
>>> route = removal_violations(rows, [[0, 1, 0]], [[(0, 0), (1, 0), (2, 0)]], {(0, 0), (2, 0)})
>>> route
[]
>>> [v.code for v in removal_violations([[1, 2, 1]], [[0, 1, 0]], [[(0, 0), (1, 0), (2, 0)]],
...                                     {(0, 0), (2, 0)})]
['E616']
"""

from __future__ import annotations

import heapq
import itertools
from collections.abc import Callable, Collection, Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from termesc.structure import Site
from termesc.verify.report import RULES, Violation

if TYPE_CHECKING:
    from termesc.verify.document import ParsedStructpath

#: The hand-over protocols a removal object may name (see :mod:`termesc.verify.phases`;
#: "sensed" is docs/handover.md's: a sweep of the build path between build and removal).
HANDOVERS = ("barrier", "paper", "literal", "sensed")


@dataclass(frozen=True)
class RemovalRoute:
    """One removal path: its sites in walking order, and where it leaves the build path."""

    sites: tuple[Site, ...]
    leaves_from: Site | None = None


@dataclass(frozen=True)
class RemovalPlan:
    """The ``removal`` object of a structpath: the hand-over protocol and the removal paths."""

    handover: str
    routes: tuple[RemovalRoute, ...]


def parse_removal(removal: dict[str, Any], width: int, depth: int,
                  path: str | None) -> RemovalPlan:
    """Read a schema-valid ``removal`` object; E403 where it does not fit the grid or itself.

    Sites outside the grid, an ``entry`` or ``exit`` other than the path's first or last site,
    and a ``leaves_from`` that is not on the path are E403 with the JSON pointer of the place.
    """
    from termesc.verify.document import _fit_error

    routes = []
    for k, item in enumerate(removal["paths"]):
        where = f"/removal/paths/{k}"
        sites: list[Site] = []
        for i, (x, y) in enumerate(item["path"]):
            if x >= width or y >= depth:
                raise _fit_error(f"(x={x}, y={y}) is outside the {width} x {depth} grid",
                                 f"{where}/path/{i}", path)
            sites.append((int(x), int(y)))
        for key, expected in (("entry", sites[0]), ("exit", sites[-1])):
            given = (int(item[key][0]), int(item[key][1]))
            if given != expected:
                first_last = "first" if key == "entry" else "last"
                raise _fit_error(f"{key} {list(given)} is not the {first_last} site "
                                 f"{list(expected)} of the removal path", f"{where}/{key}", path)
        leaves = None
        if "leaves_from" in item:
            leaves = (int(item["leaves_from"][0]), int(item["leaves_from"][1]))
            if leaves not in sites:
                raise _fit_error(f"leaves_from {list(leaves)} is not on the removal path",
                                 f"{where}/leaves_from", path)
        routes.append(RemovalRoute(tuple(sites), leaves))
    return RemovalPlan(str(removal["handover"]), tuple(routes))


def _violation(code: str, message: str, sites: list[Site]) -> Violation:
    return Violation(code, RULES[code], message, sites)


def _fmt(site: Site) -> str:
    return f"({site[0]},{site[1]})"


def removal_violations(permanent: Sequence[Sequence[int]], temporary: Sequence[Sequence[int]],
                       routes: Sequence[Sequence[Site]], beside_ground: Collection[Site],
                       successors: Mapping[Site, Sequence[Site]] | None = None,
                       leaves: Sequence[Site | None] | None = None) -> list[Violation]:
    """R0-R3 for removal ``routes`` over ``permanent + temporary`` (rows ``[y][x]``).

    ``beside_ground`` holds the outer-perimeter sites of the full structure. With the build
    graph's ``successors`` and each route's ``leaves_from`` (``leaves``), the leaving sites are
    checked too. Returns the violations, one per broken rule and place (empty: removable).
    """
    found: list[Violation] = []
    depth = len(permanent)
    width = len(permanent[0]) if depth else 0

    def p(s: Site) -> int:
        return int(permanent[s[1]][s[0]])

    def t(s: Site) -> int:
        return int(temporary[s[1]][s[0]])

    def inside(s: Site) -> bool:
        return 0 <= s[0] < width and 0 <= s[1] < depth

    owner: dict[Site, int] = {}
    for k, route in enumerate(routes):
        name = f"removal path {k + 1}"
        for i, s in enumerate(route):
            if not inside(s) or p(s) + t(s) == 0:
                found.append(_violation("E614", f"{name} step {i} {_fmt(s)} is not a site",
                                        [s]))
                break
            if s in owner:
                other = ("it visits it twice" if owner[s] == k
                         else f"removal path {owner[s] + 1} holds it too")
                found.append(_violation("E614", f"{name} is not simple at {_fmt(s)}: {other}",
                                        [s]))
                break
            owner[s] = k
            if i and abs(s[0] - route[i - 1][0]) + abs(s[1] - route[i - 1][1]) != 1:
                found.append(_violation("E614", f"{name} jumps from {_fmt(route[i - 1])} to "
                                        f"{_fmt(s)}: not 4-adjacent", [route[i - 1], s]))
                break
    missed = [(x, y) for y in range(depth) for x in range(width)
              if temporary[y][x] > 0 and (x, y) not in owner]
    if missed:
        listing = " ".join(_fmt(s) for s in missed[:8])
        found.append(_violation("E614", f"{len(missed)} site(s) with temporary blocks on no "
                                f"removal path: {listing}; they would never be taken",
                                missed[:8]))
    if found:
        return found  # the other rules read the routes as paths over sites
    for k, route in enumerate(routes):
        found += _route_rules(route, k, p, t, beside_ground)
        if p(route[-1]) + t(route[-1]) <= 1 and not _way_out(
                lambda x, y: p((x, y)) + t((x, y)), width, depth, route[-1]):
            found.append(_violation(
                "E623", f"removal path {k + 1} ends at {_fmt(route[-1])}, and every ground cell "
                "beside it lies in a trench or leads out only through one: a remover steps "
                "off there holding its block", [route[-1]]))
        site = leaves[k] if leaves is not None else None
        if successors is not None and site is not None:
            i = route.index(site)
            if i == len(route) - 1 or route[i + 1] in successors.get(site, ()):
                found.append(_violation(
                    "E614", f"removal path {k + 1} does not leave the build path at its "
                    f"leaves_from {_fmt(site)}: " + ("it is the last site" if i == len(route) - 1
                                                     else f"its next step {_fmt(route[i + 1])} "
                                                     "is a build edge"), [site]))
    return found


def way_out(full: Sequence[Sequence[int]] | np.ndarray, site: Site) -> bool:
    """Whether a robot stepping off ``site`` holding a block finds ground beside it from which
    it walks off the grid over ground cells none of which lies in a trench of ``full``
    (between two cells on one axis 3 or more high: the seed's narrow corridor, Fig. 2C).

    A remover takes its block standing on the ground beside a removal path's end, and carries
    it away from there; robots carry the map, so they step off towards such a cell."""
    depth = len(full)
    width = len(full[0]) if depth else 0
    # a plan's stages ask this of a large grid's few cells near a site: read them where they
    # lie, one at a time
    if isinstance(full, np.ndarray):
        grid = full
        return _way_out(lambda x, y: int(grid[y, x]), width, depth, site)
    rows = full
    return _way_out(lambda x, y: int(rows[y][x]), width, depth, site)


def _way_out(height: Callable[[int, int], int], width: int, depth: int, site: Site) -> bool:
    """:func:`way_out` over the heights ``height(x, y)`` of a ``width`` x ``depth`` grid."""

    def high(c: Site) -> bool:
        return 0 <= c[0] < width and 0 <= c[1] < depth and height(c[0], c[1]) >= 3

    def open_ground(c: Site) -> bool:
        x, y = c
        return (height(x, y) == 0 and not (high((x, y - 1)) and high((x, y + 1)))
                and not (high((x - 1, y)) and high((x + 1, y))))

    def edge_distance(c: Site) -> int:
        return min(c[0], c[1], width - 1 - c[0], depth - 1 - c[1])

    queue: list[tuple[int, Site]] = []
    seen: set[Site] = set()
    for dx, dy in ((1, 0), (-1, 0), (0, 1), (0, -1)):
        c = (site[0] + dx, site[1] + dy)
        if not (0 <= c[0] < width and 0 <= c[1] < depth):
            return True  # off the grid: open ground all round
        if open_ground(c):
            seen.add(c)
            heapq.heappush(queue, (edge_distance(c), c))
    while queue:
        distance, c = heapq.heappop(queue)
        if distance == 0:
            return True  # the grid's edge, with open ground beyond it
        for dx, dy in ((1, 0), (-1, 0), (0, 1), (0, -1)):
            n = (c[0] + dx, c[1] + dy)
            if n not in seen and open_ground(n):
                seen.add(n)
                heapq.heappush(queue, (edge_distance(n), n))
    return False


def _route_rules(route: Sequence[Site], k: int, p: Any, t: Any,
                 beside_ground: Collection[Site]) -> list[Violation]:
    found: list[Violation] = []
    name = f"removal path {k + 1}"
    for end, s in (("starts", route[0]), ("ends", route[-1])):
        if p(s) + t(s) > 1 or s not in beside_ground:
            why = (f"at height {p(s) + t(s)}" if p(s) + t(s) > 1
                   else "away from the outer perimeter")
            found.append(_violation("E615", f"{name} {end} at {_fmt(s)} {why}: robots must "
                                    "climb on and step off from the ground", [s]))
    for a, b in itertools.pairwise(route):
        fa, fb = p(a) + t(a), p(b) + t(b)
        if abs(fa - fb) > 1:
            found.append(_violation("E615", f"{name} steps {_fmt(a)} -> {_fmt(b)} from height "
                                    f"{fa} to {fb} with every block in place", [a, b]))
        if abs(p(a) - p(b)) > 1:
            found.append(_violation("E616", f"{name} steps {_fmt(a)} -> {_fmt(b)} from "
                                    f"permanent height {p(a)} to {p(b)}: taking the temporary "
                                    "blocks there opens a drop of 2 or more", [a, b]))
    for i, s in enumerate(route):
        if t(s) == 0:
            continue
        after = p(route[i + 1]) if i + 1 < len(route) else 0
        if after > p(s):
            beyond = (_fmt(route[i + 1]) if i + 1 < len(route) else "the ground")
            found.append(_violation("E617", f"the lowest temporary block of {_fmt(s)} (on "
                                    f"permanent height {p(s)}) can never be taken: a robot "
                                    f"would have to step down from it to {beyond}, which stays "
                                    f"at {after}", [s]))
    return found


def check_removal(parsed: ParsedStructpath) -> list[Violation]:
    """R0-R3 for the removal plan of ``parsed`` (none when it has no plan).

    A structure with temporary blocks and no removal plan is not checked here: a 1.0 document
    describes the build alone.
    """
    plan = parsed.removal
    if plan is None:
        return []
    structure = parsed.structure
    temporary = (structure.temporary if structure.temporary is not None
                 else structure.heights * 0)
    routes = [r.sites for r in plan.routes]
    return removal_violations(structure.heights.tolist(), temporary.tolist(), routes,
                              structure.outer_perimeter, parsed.successors,
                              [r.leaves_from for r in plan.routes])


def with_removal(document: dict[str, Any], routes: Sequence[Sequence[Site]],
                 leaves: Sequence[Site | None] | None = None,
                 handover: str = "barrier") -> dict[str, Any]:
    """``document`` (format 1.0 or 1.1) with a removal plan, as format 1.1. For hand designs
    and tests; it applies no rule.

    >>> doc = with_removal({"format_version": "1.0"}, [[(0, 0), (1, 0)]], [(0, 0)])
    >>> doc["format_version"], doc["removal"]["paths"][0]["leaves_from"]
    ('1.1', [0, 0])
    """
    items = []
    for k, route in enumerate(routes):
        item: dict[str, Any] = {"entry": list(route[0]), "exit": list(route[-1])}
        if leaves is not None and leaves[k] is not None:
            item["leaves_from"] = list(leaves[k])  # type: ignore[arg-type]
        item["path"] = [list(s) for s in route]
        items.append(item)
    return {**document, "format_version": "1.1",
            "removal": {"handover": handover, "paths": items}}
