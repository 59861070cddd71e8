"""Random designs of four kinds through compile, verify and 10 robots (docs/random-designs.md).

The kinds, one seed after another: a house (walls 2 to 4 high round a floor of 0 or 1, a door
one cell wide at the floor's height in one wall), blobs (two or three squares of 1 to 3 cells,
2 to 6 high, in a 10 x 10 box, often in several parts), noise (heights 1 to 5 drawn per cell
in a box of 3 to 6 a side: trenches and sheer steps everywhere) and a plateau of 1 or 2 with a
tower of 2 x 2 cells, 4 to 7 high. Each is compiled with the default options (60 s), and the
plan simulated with 10 robots (L = 10, seed 0), as `bench_helped.py` does.

A second family (``--family 2``, seeds 0-39, docs/random-designs-2.md) holds five kinds the
first does not: smoothed terrain (1 to 8 high, no site at 1 on its rim as often as not), city
blocks (3 x 3 grids of towers 2 to 7 high, streets one or two cells wide, on the ground or on a
floor of 1), letters (T, L, H, E in walls one cell thick, 3 to 5 high), ziggurats with a pit on
top, and walls one cell thick along a random walk, 2 to 5 high.

    python benchmarks/bench_random_designs.py              # seeds 0-63, writes the docs page
    python benchmarks/bench_random_designs.py --seeds 8    # seeds 0-7, printed only
    python benchmarks/bench_random_designs.py --family 2   # the second family's 40, its page
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

from bench_helped import run_one  # noqa: E402

from termesc.structure import Structure  # noqa: E402

Rng = np.random.Generator


def house(rng: Rng) -> np.ndarray:
    width, depth = (int(v) for v in rng.integers(5, 9, size=2))
    wall, floor = int(rng.integers(2, 5)), int(rng.integers(0, 2))
    h = np.full((depth, width), wall, dtype=np.int64)
    h[1:-1, 1:-1] = floor
    side = int(rng.integers(4))
    if side == 0:
        h[-1, int(rng.integers(1, width - 1))] = floor
    elif side == 1:
        h[0, int(rng.integers(1, width - 1))] = floor
    elif side == 2:
        h[int(rng.integers(1, depth - 1)), 0] = floor
    else:
        h[int(rng.integers(1, depth - 1)), -1] = floor
    return h


def blobs(rng: Rng) -> np.ndarray:
    h = np.zeros((10, 10), dtype=np.int64)
    for _ in range(int(rng.integers(2, 4))):
        x, y = (int(v) for v in rng.integers(0, 8, size=2))
        size, top = int(rng.integers(1, 4)), int(rng.integers(2, 7))
        h[y:y + size, x:x + size] = np.maximum(h[y:y + size, x:x + size], top)
    return h


def noise(rng: Rng) -> np.ndarray:
    shape = (int(rng.integers(3, 7)), int(rng.integers(3, 7)))
    return rng.integers(1, 6, size=shape).astype(np.int64)


def tower_on_plateau(rng: Rng) -> np.ndarray:
    h = rng.integers(1, 3, size=(7, 7)).astype(np.int64)
    x, y = (int(v) for v in rng.integers(0, 5, size=2))
    h[y:y + 2, x:x + 2] = int(rng.integers(4, 8))
    return h


KINDS: list[Callable[[Rng], np.ndarray]] = [house, blobs, noise, tower_on_plateau]


def terrain(rng: Rng) -> np.ndarray:
    n, top = int(rng.integers(8, 13)), int(rng.integers(4, 9))
    g = rng.random((n, n))
    for _ in range(3):  # smoothed, wrapping round the edges
        g = (g + np.roll(g, 1, 0) + np.roll(g, -1, 0) + np.roll(g, 1, 1) + np.roll(g, -1, 1)) / 5
    g = (g - g.min()) / (float(np.ptp(g)) + 1e-9)
    return (1 + np.round(g * (top - 1))).astype(np.int64)


def city(rng: Rng) -> np.ndarray:
    blocks, street, size = 3, int(rng.integers(1, 3)), int(rng.integers(2, 4))
    floor = int(rng.integers(0, 2))
    n = blocks * size + (blocks + 1) * street
    g = np.full((n, n), floor, dtype=np.int64)
    for i in range(blocks):
        for j in range(blocks):
            y, x = street + i * (size + street), street + j * (size + street)
            g[y:y + size, x:x + size] = int(rng.integers(2, 8))
    if floor == 0:  # a cross of pavement 1 high joins the blocks
        mid = street + size // 2
        g[mid, :] = np.maximum(g[mid, :], 1)
        g[:, mid] = np.maximum(g[:, mid], 1)
    return g


def letter(rng: Rng) -> np.ndarray:
    h, which = int(rng.integers(3, 6)), int(rng.integers(4))
    g = np.zeros((7, 7), dtype=np.int64)
    if which == 0:  # T
        g[0, :] = g[:, 3] = h
    elif which == 1:  # L
        g[:, 0] = g[-1, :] = h
    elif which == 2:  # H
        g[:, 0] = g[:, -1] = g[3, :] = h
    else:  # E
        g[:, 0] = g[0, :] = g[-1, :] = h
        g[3, :4] = h
    return g


def ziggurat(rng: Rng) -> np.ndarray:
    levels = int(rng.integers(2, 5))
    n = 2 * levels + 3
    g = np.zeros((n, n), dtype=np.int64)
    for k in range(levels + 1):
        g[k:n - k, k:n - k] = k + 1
    g[n // 2, n // 2] = int(rng.integers(0, levels))  # a pit in the top
    return g


def walk_wall(rng: Rng) -> np.ndarray:
    n = 9
    g = np.zeros((n, n), dtype=np.int64)
    x, y = 0, int(rng.integers(n))
    for _ in range(25):
        g[y, x] = int(rng.integers(2, 6))
        dx, dy = [(1, 0), (0, 1), (0, -1), (1, 0)][int(rng.integers(4))]
        x, y = min(max(x + dx, 0), n - 1), min(max(y + dy, 0), n - 1)
    return g


SECOND: list[Callable[[Rng], np.ndarray]] = [terrain, city, letter, ziggurat, walk_wall]


def design(seed: int, family: int = 1) -> tuple[str, np.ndarray]:
    kinds = KINDS if family == 1 else SECOND
    make = kinds[seed % len(kinds)]
    rng = np.random.default_rng(seed if family == 1 else 1000 + seed)
    return make.__name__.replace("_", " "), make(rng)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--family", type=int, choices=(1, 2), default=1)
    parser.add_argument("--seeds", type=int)
    parser.add_argument("--out")
    args = parser.parse_args()
    full = 64 if args.family == 1 else 40
    seeds = full if args.seeds is None else args.seeds
    page = "random-designs.md" if args.family == 1 else "random-designs-2.md"
    rows: list[tuple[int, str, np.ndarray, dict[str, Any]]] = []
    for seed in range(seeds):
        kind, heights = design(seed, args.family)
        row = run_one(Structure(heights=heights, name=f"{kind} {seed}"), 10**6)
        rows.append((seed, kind, heights, row))
        print(f"{seed:3} {kind:17} {heights.shape!s:9} top {int(heights.max())} "
              f"{row['status']:8} {row['seconds']:5.1f}s temp {row.get('temporary', '-')!s:>4} "
              f"stages {row.get('stages', '-')!s:>4} sim {row.get('sim_steps', '-')} "
              f"clean {row.get('sim_clean', '-')} "
              f"{'' if row['status'] == 'found' else row['reason'][:120]}", flush=True)
    if seeds == full:
        out = args.out or str(ROOT / "docs" / page)
        Path(out).write_text(_table(rows, args.family), encoding="utf-8")


def _table(rows: list[tuple[int, str, np.ndarray, dict[str, Any]]], family: int = 1) -> str:
    title, what = (("Random designs", "64 random designs of four kinds (its docstring)")
                   if family == 1 else
                   ("Random designs, the second family",
                    "40 random designs of five kinds (its docstring, `--family 2`)"))
    lines = [f"# {title}", "",
             "Written by `benchmarks/bench_random_designs.py` (one run on the shared machine): "
             f"{what}, each compiled with the default "
             "options and its plan simulated with 10 robots, L = 10, seed 0. *clean*: finished "
             "with no violation, every robot off and, for staged plans, at the design with "
             "every temporary block gone.", "",
             "| seed | kind | size | top | outcome | help | temporary | bound | stages | sweeps "
             "| compile s | simulated steps | clean |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for seed, kind, heights, r in rows:
        outcome = r["status"] if r["status"] == "found" else f"{r['status']}: {r['reason']}"
        clean = r.get("sim_clean", "") and r.get("ends_at_design", "")
        lines.append(
            f"| {seed} | {kind} | {heights.shape[1]} x {heights.shape[0]} | {int(heights.max())} "
            f"| {outcome} | {r.get('kind', '')} | {r.get('temporary', '')} | "
            f"{r.get('bound', '')} | {r.get('stages', '')} | {r.get('sweeps', '')} | "
            f"{r['seconds']:.1f} | {r.get('sim_steps', '')} | {clean} |")
    found = sum(r["status"] == "found" for _, _, _, r in rows)
    clean = sum(bool(r.get("sim_clean") and r.get("ends_at_design")) for _, _, _, r in rows)
    lines += ["", f"{found} of {len(rows)} designs get a verified plan; {clean} of them build "
              "clean with 10 robots."]
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    main()
