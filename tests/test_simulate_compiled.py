"""The compiled step loop gives the same runs as the Python one, which is the specification."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from termesc.errors import InputError
from termesc.simulate import build_world, simulate
from termesc.simulate.engine import compiled_loop
from termesc.simulate.examples import graph_document

ROOT = Path(__file__).resolve().parent.parent
SAMPLES = sorted((ROOT / "samples" / "structpaths").glob("*.structpath.json"))


def test_the_compiled_loop_is_built() -> None:
    """make setup builds it; without it every run falls back to the slow Python loop."""
    assert compiled_loop() is not None


def same_run(doc: dict[str, Any], **options: Any) -> None:
    a = simulate(doc, implementation="python", **options)
    b = simulate(doc, implementation="compiled", **options)
    assert a.implementation == "python" and b.implementation == "compiled"
    assert a.to_json() == b.to_json()
    assert [f.step for f in a.frames] == [f.step for f in b.frames]
    for fa, fb in zip(a.frames, b.frames, strict=True):
        assert np.array_equal(fa.heights, fb.heights)
        assert fa.robots == fb.robots


@pytest.mark.parametrize("path", SAMPLES, ids=lambda p: p.name.split(".")[0])
def test_samples_run_the_same(path: Path) -> None:
    doc = json.loads(path.read_text(encoding="utf-8"))
    if "removal" in doc:
        pytest.skip("build, hand-over and removal run in simulate/removal.py, in Python only")
    for robots, cache, seed in ((1, 10, 0), (3, 1, 1), (7, 2, 2), (25, 4, 3)):
        same_run(doc, robots=robots, cache_distance_steps=cache, seed=seed, frame_every=7)


def random_document(seed: int, *, weighted: bool) -> dict[str, Any]:
    """A random DAG over a random height map: every site reached from the entry, every edge
    walkable; neither safe nor unsafe on purpose, so broken rules, stuck robots, deadlocks
    and stalls all occur."""
    rng = np.random.default_rng(seed)
    w, d = int(rng.integers(1, 7)), int(rng.integers(1, 6))
    grid = rng.integers(1, 4, size=(d, w))
    entry = (int(rng.integers(w)), 0)
    grid[0, entry[0]] = 1
    order = {entry: 0}
    frontier = [entry]
    while frontier:  # a random search from the entry: each site after a walkable neighbour
        x, y = frontier.pop(int(rng.integers(len(frontier))))
        for dx, dy in ((1, 0), (-1, 0), (0, 1), (0, -1)):
            n = (x + dx, y + dy)
            if (0 <= n[0] < w and 0 <= n[1] < d and n not in order
                    and abs(int(grid[n[1], n[0]]) - int(grid[y, x])) <= 1):
                order[n] = len(order)
                frontier.append(n)
    rows = [[int(grid[y, x]) if (x, y) in order else 0 for x in range(w)] for y in range(d)]
    edges = []
    for a in order:
        for dx, dy in ((1, 0), (0, 1)):
            b = (a[0] + dx, a[1] + dy)
            if b in order and abs(rows[a[1]][a[0]] - rows[b[1]][b[0]]) <= 1 \
                    and rng.random() < 0.8:
                edges.append((a, b) if order[a] < order[b] else (b, a))
    # keep every site reachable: each site but the entry keeps an edge from an earlier one
    has_pred = {b for _, b in edges}
    for site, rank in order.items():
        if rank and site not in has_pred:
            x, y = site
            earlier = [n for n in ((x + 1, y), (x - 1, y), (x, y + 1), (x, y - 1))
                       if n in order and order[n] < rank
                       and abs(rows[n[1]][n[0]] - rows[y][x]) <= 1]
            edges.append((min(earlier, key=order.__getitem__), site))
    doc = graph_document(f"random-{seed}", rows, entry, edges)
    if weighted:
        succ: dict[tuple[int, int], list[int]] = {}
        for k, (a, _) in enumerate(edges):
            succ.setdefault(a, []).append(k)
        chances = [1.0] * len(edges)
        for ks in succ.values():
            if len(ks) > 1 and rng.random() < 0.7:
                raw = rng.random(len(ks)) + 0.05
                for k, p in zip(ks, raw / raw.sum(), strict=True):
                    chances[k] = float(p)
            elif len(ks) > 1:
                for k in ks:
                    chances[k] = 1.0 / len(ks)
        doc["format_version"] = "1.1"
        doc["probabilities"] = chances
    return doc


@settings(max_examples=150, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 10**6), robots=st.integers(1, 12), cache=st.integers(1, 6),
       weighted=st.booleans(), frames=st.sampled_from([None, 1, 5, 37]),
       cap=st.sampled_from([None, 0, 50, 400]))
def test_random_documents_run_the_same(seed: int, robots: int, cache: int, weighted: bool,
                                       frames: int | None, cap: int | None) -> None:
    doc = random_document(seed, weighted=weighted)
    try:
        build_world(doc)
    except InputError:  # an exit or the entry inside the footprint: no door to the ground
        assume(False)
    same_run(doc, robots=robots, cache_distance_steps=cache, seed=seed % 97,
             frame_every=frames, max_steps=cap)


def test_progress_is_reported_by_both_loops() -> None:
    doc = json.loads(SAMPLES[0].read_text(encoding="utf-8"))
    for implementation in ("python", "compiled"):
        seen: list[tuple[int, int]] = []

        def note(done: int, total: int, seen: list[tuple[int, int]] = seen) -> None:
            seen.append((done, total))

        report = simulate(doc, robots=2, cache_distance_steps=3, progress=note,
                          implementation=implementation)  # type: ignore[arg-type]
        assert seen and seen[-1] == (report.blocks_placed, report.blocks_expected)
