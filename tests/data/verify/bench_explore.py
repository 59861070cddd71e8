"""Exploration speed on a comb of independent lanes (every interleaving of them is a state).

Run: ``.venv/bin/python tests/data/verify/bench_explore.py [LANES:PROFILE ...]``, e.g.
``4:1,2,3,2,1``; prints states, seconds and states per second (the numbers in docs/verify.md).
"""

from __future__ import annotations

import sys
import time

from termesc.structure import Site
from termesc.verify import document_for, verify


def comb(lanes: int, profile: list[int]) -> tuple[list[list[int]], list[tuple[Site, Site]]]:
    """A trunk down column 0 from the entry (0,0); every other row a lane rising and falling
    by ``profile`` to its own exit, the rows between them empty but for the trunk."""
    n = len(profile)
    rows: list[list[int]] = []
    edges: list[tuple[Site, Site]] = []
    for lane in range(lanes):
        y = 2 * lane
        rows.append(list(profile))
        edges.extend(((x, y), (x + 1, y)) for x in range(n - 1))
        if lane < lanes - 1:
            rows.append([1] + [0] * (n - 1))
            edges += [((0, y), (0, y + 1)), ((0, y + 1), (0, y + 2))]
    return rows, edges


def main(argv: list[str]) -> int:
    cases = [(int(arg.split(":")[0]), [int(c) for c in arg.split(":")[1].split(",")])
             for arg in argv] or [(2, [1, 2, 3, 4, 4, 3, 2, 1]), (3, [1, 2, 3, 2, 1]),
                                  (4, [1, 2, 2, 1]), (4, [1, 2, 3, 2, 1]),
                                  (5, [1, 2, 3, 2, 1])]
    for lanes, profile in cases:
        rows, edges = comb(lanes, profile)
        doc = document_for(rows, edges, entry=(0, 0))
        start = time.perf_counter()
        report = verify(None, doc, exhaustive=True, max_states=5_000_000)
        seconds = time.perf_counter() - start
        blocks = sum(map(sum, rows))
        print(f"{lanes} lanes {profile}: {blocks} blocks, {report.verdict}, "
              f"{report.states_explored:,} states in {seconds:.2f} s = "
              f"{report.states_explored / seconds:,.0f} states/s")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
