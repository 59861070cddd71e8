"""Static verification speed on large structpaths (the numbers in docs/verify.md).

Run: ``.venv/bin/python benchmarks/bench_verify_static.py [SIDE]``. Cases: a SIDE x SIDE flat
boustrophedon as kind "path" and as kind "graph" (1,000,000 sites for SIDE 1000), and a
SIDE/2 x SIDE/2 height-4 boustrophedon with extra downward edges in every other column, a DAG
with merges whose no-sandwich queries need the per-level depth-first labels.
"""

from __future__ import annotations

import itertools
import json
import sys
import time
from typing import Any

from termesc.structure import Site, Structure
from termesc.verify import verify


def boustrophedon(side: int) -> list[Site]:
    order: list[Site] = []
    for y in range(side):
        xs = range(side) if y % 2 == 0 else range(side - 1, -1, -1)
        order.extend((x, y) for x in xs)
    return order


def document(heights: list[list[int]], edges: list[list[list[int]]], kind: str,
             path: list[Site] | None) -> dict[str, Any]:
    sources = {tuple(b) for _, b in edges}
    has_succ = {tuple(a) for a, _ in edges}
    sites = [(x, y) for y, row in enumerate(heights) for x, h in enumerate(row) if h]
    entry = next(s for s in sites if s not in sources)
    doc: dict[str, Any] = {
        "format": "termesc.structpath", "format_version": "1.0",
        "structure": {"name": "bench", "width": len(heights[0]), "depth": len(heights),
                      "heights": heights},
        "kind": kind, "entry": list(entry),
        "exits": [list(s) for s in sites if s not in has_succ], "edges": edges}
    if path is not None:
        doc["path"] = [list(p) for p in path]
    return doc


def flat(side: int, kind: str) -> tuple[Structure, dict[str, Any]]:
    order = boustrophedon(side)
    heights = [[1] * side for _ in range(side)]
    edges = [[list(a), list(b)] for a, b in itertools.pairwise(order)]
    return (Structure.from_rows(heights),
            document(heights, edges, kind, order if kind == "path" else None))


def tall_graph(side: int) -> tuple[Structure, dict[str, Any]]:
    """Height 4 but for ramps 1-2-3 at the two ends; downward shortcuts in even columns."""
    order = boustrophedon(side)
    heights = [[4] * side for _ in range(side)]
    heights[0][:3] = [1, 2, 3]
    last = side - 1
    if last % 2 == 1:  # the last row runs west and ends at x = 0
        heights[last][:3] = [1, 2, 3]
    else:
        heights[last][-3:] = [3, 2, 1]
    edges = [[list(a), list(b)] for a, b in itertools.pairwise(order)]
    for y in range(side - 1):
        for x in range(0, side, 2):
            if abs(heights[y][x] - heights[y + 1][x]) <= 1 and 3 <= x < side - 3:
                edges.append([[x, y], [x, y + 1]])
    return Structure.from_rows(heights), document(heights, edges, "graph", None)


def main(argv: list[str]) -> int:
    side = int(argv[0]) if argv else 1000
    for label, make in [(f"flat {side}x{side} path", lambda: flat(side, "path")),
                        (f"flat {side}x{side} graph", lambda: flat(side, "graph")),
                        (f"height-4 {side // 2}x{side // 2} graph with merges",
                         lambda: tall_graph(side // 2))]:
        structure, doc = make()
        doc = json.loads(json.dumps(doc))  # as a file would give it
        start = time.perf_counter()
        report = verify(structure, doc)
        seconds = time.perf_counter() - start
        print(f"{label}: {structure.site_count:,} sites, {structure.block_count:,} blocks, "
              f"{len(doc['edges']):,} edges: {report.verdict} in {seconds:.2f} s "
              f"{[v.render() for v in report.violations[:2]]}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
