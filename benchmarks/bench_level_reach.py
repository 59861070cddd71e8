"""Mounds on sheer edges that only the level-by-level staircase order reaches (docs/helped.md).

Random height maps of 3 x 3 to 5 x 5 sites, heights 3 to 6 with one or two low sites of 2 or
3, seeded: the first ``--designs`` of them for which the three staircase orders on the final
heights find no staircases (before the level order, the compiler gave up on every one of them
with "no staircases found"). Each is compiled with the default options and ``--time-limit``;
a plan found is simulated with 10 robots (L = 10, seed 0). The table counts how many get a
verified plan that builds to the design, with which hand-over, and why the rest give up.

    python benchmarks/bench_level_reach.py                 # 12 designs, 60 s each
    python benchmarks/bench_level_reach.py --designs 4     # fewer
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from termesc.plans.staged import dumps_staged  # noqa: E402
from termesc.search import compile_structure  # noqa: E402
from termesc.search.stages import reach as reach_module  # noqa: E402
from termesc.simulate import simulate  # noqa: E402
from termesc.structure import Structure  # noqa: E402


def mounds(count: int, seed: int) -> list[np.ndarray]:
    """The first ``count`` random mounds the three final-height orders find no staircases
    for (and the level order does)."""
    rng = np.random.default_rng(seed)
    found: list[np.ndarray] = []
    orders = reach_module.ORDERS
    while len(found) < count:
        w, d = int(rng.integers(3, 6)), int(rng.integers(3, 6))
        heights = rng.integers(3, 7, size=(d, w))
        for _ in range(int(rng.integers(1, 3))):
            heights[rng.integers(0, d), rng.integers(0, w)] = rng.integers(2, 4)
        structure = Structure(heights=heights)
        try:
            reach_module.ORDERS = orders[:3]
            before = reach_module.plan_reach(structure)
        finally:
            reach_module.ORDERS = orders
        if isinstance(before, str) and not isinstance(reach_module.plan_reach(structure), str):
            found.append(heights)
    return found


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--designs", type=int, default=12)
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--time-limit", type=float, default=60.0)
    args = parser.parse_args()
    built = {"sensed": 0, "barrier": 0}
    filled = 0
    print("| design | sites | outcome | help | temporary | stages | hand-over | compile s | "
          "simulated steps | ends at the design |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for k, heights in enumerate(mounds(args.designs, args.seed)):
        structure = Structure(heights=heights, name=f"mound {k}")
        clock = time.perf_counter()
        result = compile_structure(structure, time_limit_s=args.time_limit)
        seconds = time.perf_counter() - clock
        rows = ";".join(" ".join(str(int(v)) for v in row) for row in heights)
        if result.staged is None:
            print(f"| {rows} | {structure.site_count} | {result.status}: "
                  f"{result.reason[:90]} | | | | | {seconds:.1f} | | |")
            continue
        staged = result.staged
        report = simulate(json.loads(dumps_staged(staged)), robots=10, cache_distance_steps=10,
                          seed=0)
        ends = bool((report.stages or {}).get("ends_at_design")) and report.is_clean
        if ends:
            built[staged.handover.rule] = built.get(staged.handover.rule, 0) + 1
            filled += result.stats.get("help") == "fill and carve"
        print(f"| {rows} | {structure.site_count} | found | {result.stats.get('help', '')} | "
              f"{staged.temporary_blocks} | "
              f"{len(staged.stages)} | {staged.handover.rule} | {seconds:.1f} | "
              f"{report.completion_time_steps} | {ends} |")
    print(f"\n{sum(built.values())} of {args.designs} built to the design "
          f"({built.get('sensed', 0)} sensed, {built.get('barrier', 0)} barrier; "
          f"{filled} by fill and carve).")


if __name__ == "__main__":
    main()
