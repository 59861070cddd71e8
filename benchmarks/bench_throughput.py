"""Simulated completion times of single paths and graphs; writes ``docs/throughput.md``.

Run from the project root: ``.venv/bin/python benchmarks/bench_throughput.py`` (a few minutes).
For each structure, the structpaths compared are

* *path*: ``compile_structure(mode="path")``;
* *graph*: ``compile_structure(mode="graph")``, the graph compiler's output (two serpentines
  from the entry where they keep every rule);
* *full graph*: the constructive engine's orientation before that choice (every walkable edge
  oriented, a split at nearly every site), checked by the verifier before use;
* *two branches* (flat rectangles of even width only): a design made in this script, not by the
  compiler: from an entry in the middle of the top edge, two column serpentines run away from
  each other (each column of one branch is visited before its neighbour further out, which is
  what the no-sandwich rule asks at the boundary between the branches). It is checked by the
  verifier before use.

Each is simulated with ``termesc.simulate.simulate`` on its JSON document with 1, 5 and 20
robots and a few seeds; the table gives the median completion time in steps (the step of the
last attachment) and how many runs finished within the simulator's step limit.
"""

from __future__ import annotations

import argparse
import itertools
import json
import platform
import statistics
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from termesc.fileio import atomic_write_text  # noqa: E402
from termesc.search import compile_structure  # noqa: E402
from termesc.search.graph.constructive import orient_constructive  # noqa: E402
from termesc.search.grid_rules import SiteGrid  # noqa: E402
from termesc.simulate import simulate  # noqa: E402
from termesc.structpath import Edge, Structpath, dumps  # noqa: E402
from termesc.structure import Site, Structure  # noqa: E402
from termesc.verify import verify  # noqa: E402

OUT = ROOT / "docs" / "throughput.md"
ROBOTS = (1, 5, 20)
CACHE_DISTANCE_STEPS = 10


def flat(w: int, d: int) -> Structure:
    return Structure(np.ones((d, w), dtype=np.int64), name=f"flat {w}x{d}")


def terrace(w: int, d: int) -> Structure:
    """Rows rising by one every two rows and falling again (no pyramid: heights vary by row)."""
    rows = [1 + min(y, d - 1 - y) // 2 for y in range(d)]
    return Structure(np.array([[h] * w for h in rows], dtype=np.int64), name=f"terrace {w}x{d}")


def ell(n: int, arm: int) -> Structure:
    grid = np.ones((n, n), dtype=np.int64)
    grid[:n - arm, arm:] = 0
    return Structure(grid, name=f"L {n}x{n} arm {arm}")


def two_branches(structure: Structure) -> Structpath | None:
    """Two mirrored column serpentines from the middle of the top edge (flat, even width)."""
    d, w = structure.heights.shape
    if w % 2 or w < 4 or not bool((structure.heights == 1).all()):
        return None
    c = w // 2 - 1
    edges: list[Edge] = []

    def serpentine(columns: list[int]) -> list[Site]:
        order: list[Site] = []
        for k, x in enumerate(columns):
            ys = range(d) if k % 2 == 0 else range(d - 1, -1, -1)
            order.extend((x, y) for y in ys)
        return order

    west = serpentine(list(range(c, -1, -1)))
    east = serpentine(list(range(c + 1, w)))
    for branch in (west, east):
        edges.extend(itertools.pairwise(branch))
    edges.append(((c, 0), (c + 1, 0)))
    return Structpath.from_edges(structure, (c, 0), edges)


def full_orientation(structure: Structure) -> Structpath | None:
    """The constructive engine's first valid orientation, every walkable edge kept."""
    grid = SiteGrid.from_structure(structure)
    outcome = orient_constructive(grid, None)
    if outcome.out is None:
        return None
    edges = [(grid.site(i), grid.site(int(grid.nbr[d, i])))
             for d in range(4) for i in np.flatnonzero(outcome.out[d]).tolist()]
    return Structpath.from_edges(structure, grid.site(outcome.entry), edges)


def structpaths(structure: Structure) -> dict[str, Structpath | None]:
    found: dict[str, Structpath | None] = {}
    for mode in ("path", "graph"):
        result = compile_structure(structure, mode=mode, time_limit_s=30)
        found[mode] = result.structpath
    full = full_orientation(structure)
    if full is not None:
        report = verify(structure, json.loads(dumps(full)), exhaustive=False)
        found["full graph"] = full if report.is_safe else None
    design = two_branches(structure)
    if design is not None:
        report = verify(structure, json.loads(dumps(design)), exhaustive=False)
        found["two branches"] = design if report.is_safe else None
    return found


def run(structures: list[Callable[[], Structure]], seeds: int) -> list[dict[str, Any]]:
    rows: list[dict[str, Any]] = []
    for make in structures:
        structure = make()
        for variant, sp in structpaths(structure).items():
            if sp is None:
                rows.append({"structure": structure.name, "variant": variant, "missing": True})
                continue
            doc = json.loads(dumps(sp))
            splits = sum(1 for v in sp.successors().values() if len(v) >= 2)
            for robots in ROBOTS:
                times: list[int] = []
                finished = 0
                start = time.perf_counter()
                for seed in range(seeds):
                    report = simulate(doc, robots=robots, seed=seed,
                                      cache_distance_steps=CACHE_DISTANCE_STEPS)
                    if report.is_finished and report.completion_time_steps is not None:
                        finished += 1
                        times.append(report.completion_time_steps)
                rows.append({"structure": structure.name, "variant": variant,
                             "blocks": structure.block_count, "splits": splits,
                             "exits": len(sp.exits), "robots": robots, "seeds": seeds,
                             "finished": finished,
                             "median": statistics.median(times) if times else None,
                             "wall_s": time.perf_counter() - start, "missing": False})
                print(f"{structure.name:20} {variant:13} robots {robots:2}: "
                      f"{finished}/{seeds} finished, median {rows[-1]['median']}", flush=True)
    return rows


def render(rows: list[dict[str, Any]], wall_s: float, seeds: int) -> str:
    lines = [
        "# Throughput: single paths and graphs",
        "",
        "Written by `benchmarks/bench_throughput.py` (do not edit by hand; rerun it). "
        f"Machine: {platform.machine()}, {platform.python_implementation()} "
        f"{platform.python_version()}. Whole run: {wall_s:.0f} s. Cache distance L = "
        f"{CACHE_DISTANCE_STEPS} steps; {seeds} seeds per cell; times are the median "
        "completion time in steps (the step of the last attachment) over the runs that "
        "finished within the simulator's step limit.",
        "",
        "*splits* counts sites with more than one successor. Robots choose uniformly at random "
        "at a split, so in the *full graph* (a split at nearly every site) a site far along "
        "one side is reached only by an unlikely run of choices; the compiler's *graph* "
        "(two serpentines from the entry where they keep every rule) lets two streams of "
        "robots work side by side, and it is the one `compile --mode graph` writes.",
        "",
        "| structure | structpath | blocks | splits | exits | robots | finished | median steps "
        "| speed-up vs 1 robot |",
        "|---|---|---:|---:|---:|---:|---:|---:|---:|",
    ]
    single: dict[tuple[str, str], float] = {}
    for r in rows:
        if r["missing"]:
            lines.append(f"| {r['structure']} | {r['variant']} | | | | | not available | | |")
            continue
        key = (r["structure"], r["variant"])
        if r["robots"] == 1 and r["median"] is not None:
            single[key] = float(r["median"])
        speed = ""
        if key in single and r["median"] is not None:
            speed = f"{single[key] / float(r['median']):.1f}x"
        median = f"{r['median']:.0f}" if r["median"] is not None else "-"
        lines.append(f"| {r['structure']} | {r['variant']} | {r['blocks']} | {r['splits']} | "
                     f"{r['exits']} | {r['robots']} | {r['finished']}/{r['seeds']} | "
                     f"{median} | {speed} |")
    lines.append("")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument("--out", default=str(OUT))
    parser.add_argument("--quick", action="store_true", help="one small structure, no file")
    args = parser.parse_args(argv)
    start = time.perf_counter()
    structures: list[Callable[[], Structure]] = [
        lambda: flat(6, 6), lambda: flat(10, 10), lambda: flat(16, 12), lambda: terrace(10, 8),
        lambda: ell(10, 4)]
    if args.quick:
        structures = structures[:1]
    rows = run(structures, args.seeds)
    text = render(rows, time.perf_counter() - start, args.seeds)
    if args.quick:
        print(text)
    else:
        atomic_write_text(Path(args.out), text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
