"""The quick search for a path through a layer stage keeps the rules the exact model keeps.

:func:`~termesc.search.stages.tour.quick_order` is tried before the CP-SAT model
(:func:`~termesc.search.stages.cpsat.order_layer`) on every band of every level, so a path it
returns is used as it is: it must visit every site once between 4-neighbours, start and end
where asked, keep the no-sandwich rule and avoid the cut steps. Where the exact model proves
that no path exists, the quick search must not find one.
"""

from __future__ import annotations

import itertools
import random

from termesc.search.stages.cpsat import order_layer
from termesc.search.stages.tour import quick_order
from termesc.structure import Site


def _layer(rng: random.Random) -> tuple[list[Site], list[Site], list[Site], list[Site],
                                        list[frozenset[Site]]]:
    w, h = rng.randint(1, 7), rng.randint(1, 7)
    sites = [(x, y) for x in range(w) for y in range(h) if rng.random() < 0.85]
    if not sites:
        sites = [(0, 0)]
    before = [(x, y) for x in range(-1, w + 1) for y in range(-1, h + 1)
              if (x, y) not in sites and rng.random() < 0.4]
    starts = rng.sample(sites, min(len(sites), rng.randint(1, 3)))
    ends = rng.sample(sites, min(len(sites), rng.randint(1, 3)))
    cut = [frozenset(((x, y), (x + 1, y))) for x, y in sites if rng.random() < 0.1]
    return sites, starts, ends, before, cut


def _rule_breaks(path: list[Site], sites: list[Site], starts: list[Site], ends: list[Site],
                 before: list[Site], cut: list[frozenset[Site]]) -> list[str]:
    breaks = []
    if sorted(path) != sorted(sites):
        breaks.append("not every site once")
    if path[0] not in starts or path[-1] not in ends:
        breaks.append("starts or ends elsewhere")
    for a, b in itertools.pairwise(path):
        if abs(a[0] - b[0]) + abs(a[1] - b[1]) != 1:
            breaks.append(f"{a} to {b} is no step")
        if frozenset((a, b)) in cut:
            breaks.append(f"{a} to {b} is cut")
    rank = {s: k for k, s in enumerate(path)}
    for s in path:
        x, y = s
        for one, other in (((x - 1, y), (x + 1, y)), ((x, y - 1), (x, y + 1))):
            # a neighbour in ``before`` comes first; one outside both never sandwiches
            first = [n in before or (n in rank and rank[n] < rank[s]) for n in (one, other)]
            if all(first):
                breaks.append(f"{s} comes after both of {one} and {other}")
    return breaks


def test_every_path_found_keeps_the_rules() -> None:
    rng = random.Random(7)
    found = 0
    for _ in range(600):
        sites, starts, ends, before, cut = _layer(rng)
        path = quick_order(sites, starts=starts, ends=ends, before=before, cut=cut)
        if path is not None:
            found += 1
            assert _rule_breaks(path, sites, starts, ends, before, cut) == []
    assert found > 30  # the test says something only where paths are found


def test_no_path_found_where_the_exact_model_proves_there_is_none() -> None:
    rng = random.Random(11)
    proven = 0
    for _ in range(200):
        sites, starts, ends, before, cut = _layer(rng)
        status, _ = order_layer(sites, starts=starts, ends=ends, before=before, later=[],
                                cut=cut)
        if status == "infeasible":
            proven += 1
            assert quick_order(sites, starts=starts, ends=ends, before=before, cut=cut) is None
    assert proven > 20


def test_the_rule_check_catches_a_sandwich() -> None:
    # (1, 0) last, after both of its neighbours on the row: the check must say so
    sites = [(0, 0), (1, 0), (2, 0), (0, 1), (1, 1), (2, 1)]
    path = [(0, 0), (0, 1), (1, 1), (2, 1), (2, 0), (1, 0)]
    assert _rule_breaks(path, sites, [(0, 0)], [(1, 0)], [], []) == [
        "(1, 0) comes after both of (0, 0) and (2, 0)"]
