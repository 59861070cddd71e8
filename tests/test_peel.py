"""The peel order of a level (termesc.search.stages.peel) and the outlet staircases for the
levels above the second (termesc.search.stages.outlets): the closure says exactly when an
order exists, and a design whose third level has none without them compiles, verifies and
builds with them."""

from __future__ import annotations

import json
import random

import numpy as np
import pytest

from termesc.formats import load
from termesc.formats.options import ReadOptions
from termesc.plans.staged import dumps_staged
from termesc.search import compile_structure
from termesc.search.stages.outlets import stuck_outlets, upper_outlets
from termesc.search.stages.peel import peel
from termesc.simulate import simulate
from termesc.structure import OFFSETS, Site, Structure
from tests.test_formats_mesh import MESHES
from tests.test_outlets import _orders_exist


def _raises_in_order(order: list[Site], layer: set[Site], outlets: set[Site]) -> bool:
    """Whether raising ``order`` in turn keeps both rules (a neighbour to step down to, no
    block between two raised ones)."""
    raised: set[Site] = set()
    for c in order:
        x, y = c
        if ((x - 1, y) in raised and (x + 1, y) in raised) or (
                (x, y - 1) in raised and (x, y + 1) in raised):
            return False
        around = [(x + dx, y + dy) for dx, dy in OFFSETS]
        if not any((n in layer and n not in raised and n != c) or n in outlets
                   for n in around):
            return False
        raised.add(c)
    return raised == layer


def test_the_peel_takes_everything_exactly_when_an_order_exists() -> None:
    rng = random.Random(7)
    agreed = {True: 0, False: 0}
    for _ in range(400):
        w, h = rng.randint(2, 4), rng.randint(2, 4)
        cells = [(x, y) for y in range(1, h + 1) for x in range(1, w + 1)]
        layer = {c for c in cells if rng.random() < 0.8}
        if not layer:
            continue
        around = sorted({(x + dx, y + dy) for x, y in layer for dx, dy in OFFSETS} - layer)
        outlets = set(rng.sample(around, rng.randint(1, min(2, len(around)))))
        order, left = peel(layer, outlets)
        exists = _orders_exist(frozenset(layer), frozenset(outlets))
        assert (not left) == exists, (sorted(layer), sorted(outlets))
        if not left:
            # the order written is the peel reversed, and it keeps both rules
            assert _raises_in_order(order[::-1], layer, outlets)
        agreed[exists] += 1
    # both answers occur often enough to mean something
    assert agreed[True] > 50 and agreed[False] > 40


def test_a_rectangle_peels_from_a_corner_but_not_from_the_middle_of_a_side() -> None:
    layer = {(x, y) for x in range(1, 5) for y in range(1, 4)}
    assert not peel(layer, {(0, 1)})[1]
    assert peel(layer, {(0, 2)})[1] == layer


def _wing(height: int = 3) -> np.ndarray:
    """A plateau with a wing four wide joined to it along the middle of the wing's side: the
    wing's corners have nothing one below them at the third level, the plateau its low rim."""
    grid = np.zeros((12, 16), dtype=np.int64)
    grid[2:10, 2:9] = height
    grid[2:10, 2:4] = height - 1  # a rim one below the plateau: its ways down
    grid[3:9, 9] = height  # the neck
    grid[1:11, 10:14] = height  # the wing
    return grid


def test_stuck_sites_get_an_outlet_staircase_beside_a_corner() -> None:
    grid = _wing()
    layer = {(int(x), int(y)) for y, x in np.argwhere(grid >= 3).tolist()}
    wing = {(x, y) for x in range(10, 14) for y in range(1, 11)}
    ways = {n for c in layer for n in ((c[0] + 1, c[1]), (c[0] - 1, c[1]), (c[0], c[1] + 1),
                                       (c[0], c[1] - 1)) if n not in layer
            and 0 <= n[1] < grid.shape[0] and 0 <= n[0] < grid.shape[1]
            and grid[n[1], n[0]] == 2}
    _, left = peel(layer, ways)
    assert left == wing
    found = stuck_outlets(grid, set(), 3, left)
    assert not isinstance(found, str) and len(found) == 1
    (outlet,) = found
    assert outlet.site in {(10, 1), (13, 1), (10, 10), (13, 10)}
    tops = {c for c, h in outlet.blocks if h == 2}
    assert len(outlet.blocks) == 4 and len(tops) == 2
    assert all(grid[y, x] == 0 for (x, y), _ in outlet.blocks)
    assert not peel(layer, ways | tops)[1]
    # the route up one lane and down the other holds every block once
    assert sorted(outlet.route) == sorted(c for c, _ in outlet.blocks)
    upper = upper_outlets(grid, set())
    assert not isinstance(upper, str) and len(upper[1]) == 1


def test_the_wing_compiles_verifies_and_builds() -> None:
    result = compile_structure(Structure(heights=_wing(), name="wing"), time_limit_s=60,
                               seed=0, workers=1)
    assert result.status == "found" and result.staged is not None, result.reason
    assert result.verification is not None and result.verification["verdict"] == "safe"
    report = simulate(json.loads(dumps_staged(result.staged)), robots=10,
                      cache_distance_steps=10, seed=0)
    assert report.is_finished and not report.violations_total, report.summary()
    assert report.stages is not None and report.stages["ends_at_design"]


@pytest.mark.slow
def test_featuretype_gets_a_sensed_plan_and_builds() -> None:
    """The mesh's third level (a block four wide joined to the rest along the middle of its
    side) defeats the level planners' first tries; the plan is sensed, with no more temporary
    blocks than the 12 of the plan with an outlet staircase it had before runs could wait."""
    if not MESHES.is_dir():
        pytest.skip("the real meshes are not beside the project")
    structure = load(str(MESHES / "featuretype.STL"), options=ReadOptions(overhangs="fill"),
                     parts=True)
    result = compile_structure(structure, time_limit_s=120, seed=0, workers=1)
    assert result.status == "found" and result.staged is not None, result.reason
    assert result.verification is not None and result.verification["verdict"] == "safe"
    assert result.stats["handover"] == "sensed"
    assert 0 < result.staged.temporary_blocks <= 12
    report = simulate(json.loads(dumps_staged(result.staged)), robots=10,
                      cache_distance_steps=10, seed=0)
    assert report.is_finished and not report.violations_total, report.summary()
    assert report.stages is not None and report.stages["ends_at_design"]
