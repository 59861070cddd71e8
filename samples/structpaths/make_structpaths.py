"""Write the hand-designed structpath samples of this folder (structure .hmap + .structpath.json).

Run from the project root: ``.venv/bin/python samples/structpaths/make_structpaths.py``.
Each sample is written from a small description here (heights, entry, edges), never typed as
JSON by hand; README.md says what each shows and the verdict ``termesc verify`` gives.
"""

from __future__ import annotations

import itertools
import json
import re
import sys
from dataclasses import dataclass
from pathlib import Path

HERE = Path(__file__).resolve().parent
Site = tuple[int, int]


@dataclass(frozen=True)
class Sample:
    name: str
    description: str
    heights: list[list[int]]
    kind: str
    entry: Site
    edges: list[tuple[Site, Site]]
    path: list[Site] | None = None
    temporary: list[list[int]] | None = None
    #: removal paths (format 1.1), where each leaves the build path, and the hand-over
    removal: list[list[Site]] | None = None
    leaves: list[Site | None] | None = None
    handover: str = "barrier"


def along(path: list[Site]) -> list[tuple[Site, Site]]:
    return list(itertools.pairwise(path))


def path_sample(name: str, description: str, heights: list[list[int]],
                path: list[Site], temporary: list[list[int]] | None = None,
                **removal: object) -> Sample:
    return Sample(name, description, heights, "path", path[0], along(path), path, temporary,
                  **removal)  # type: ignore[arg-type]


#: The two-row tower of 3 with a staircase of one block per lane (the lower bound, 2 blocks).
TOWER_PATH = [(0, 0), (1, 0), (2, 0), (2, 1), (1, 1), (0, 1)]
TOWER_ROUTE = [(0, 0), (1, 0), (1, 1), (0, 1)]


def boustrophedon(width: int, depth: int) -> list[Site]:
    order: list[Site] = []
    for y in range(depth):
        xs = range(width) if y % 2 == 0 else range(width - 1, -1, -1)
        order.extend((x, y) for x in xs)
    return order


def fig6c_edges(width: int) -> list[tuple[Site, Site]]:
    """Three parallel rows between a split column (x = 0) and a merge column (x = width-1)."""
    last = width - 1
    edges = [((0, 0), (0, 1)), ((0, 1), (0, 2))]
    for y in range(3):
        edges.extend(((x, y), (x + 1, y)) for x in range(last))
    edges += [((last, 0), (last, 1)), ((last, 1), (last, 2))]
    return edges


SAMPLES = [
    path_sample("line", "a flat line of five sites, entered at the left",
                [[1, 1, 1, 1, 1]], [(x, 0) for x in range(5)]),
    path_sample("ramp", "a rising and falling ramp 1-2-3-2-1",
                [[1, 2, 3, 2, 1]], [(x, 0) for x in range(5)]),
    path_sample("u_shape", "a U of height 2 with height-1 ends; the path goes down, across, up",
                [[1, 0, 1], [2, 0, 2], [2, 2, 2]],
                [(0, 0), (0, 1), (0, 2), (1, 2), (2, 2), (2, 1), (2, 0)]),
    path_sample("serpentine", "a flat 4 x 3 boustrophedon: folded, and safe",
                [[1] * 4 for _ in range(3)], boustrophedon(4, 3)),
    path_sample("folded_safe", "a path folded back at height 2 that never dips below it",
                [[1, 2, 2], [1, 2, 2]], [(0, 0), (1, 0), (2, 0), (2, 1), (1, 1), (0, 1)]),
    path_sample("folded_dip_unsafe",
                "meets the paper's conditions 1-5, yet (1,1) can be raised to 2 after both (0,1)"
                " and (2,1): the path dips to height 1 between (1,1) and (2,1)",
                [[1, 1, 1, 0], [2, 2, 2, 1]],
                [(0, 0), (0, 1), (1, 1), (1, 0), (2, 0), (2, 1), (3, 1)]),
    path_sample("tower_with_stairs",
                "a 2x1 tower of 3 reached over a two-lane staircase of temporary blocks, "
                "removed along the lanes once every robot has found the build complete",
                [[1, 1, 3], [1, 1, 3]], TOWER_PATH, temporary=[[0, 1, 0], [0, 1, 0]],
                removal=[TOWER_ROUTE], leaves=[(1, 0)]),
    path_sample("tower_handover_paper_unsafe",
                "the same tower with Alg. 2's hand-over as the paper gives it: removal starts "
                "at once, and a robot still building can be cut off on the tower",
                [[1, 1, 3], [1, 1, 3]], TOWER_PATH, temporary=[[0, 1, 0], [0, 1, 0]],
                removal=[TOWER_ROUTE], leaves=[(1, 0)], handover="paper"),
    Sample("plus", "a plus with a height-2 centre: the path splits into three exits",
           [[0, 1, 0], [1, 2, 1], [0, 1, 0]], "graph", (1, 0),
           [((1, 0), (1, 1)), ((1, 1), (0, 1)), ((1, 1), (2, 1)), ((1, 1), (1, 2))]),
    Sample("diamond_merge", "a split and a merge from orthogonal sides (N and W)",
           [[1, 1, 0], [1, 1, 1]], "graph", (0, 0),
           [((0, 0), (1, 0)), ((0, 0), (0, 1)), ((1, 0), (1, 1)), ((0, 1), (1, 1)),
            ((1, 1), (2, 1))]),
    Sample("merge_opposite_unsafe", "two branches merge into (1,1) from opposite sides",
           [[1, 1, 1], [1, 1, 1], [0, 1, 0]], "graph", (1, 0),
           [((1, 0), (0, 0)), ((1, 0), (2, 0)), ((0, 0), (0, 1)), ((2, 0), (2, 1)),
            ((0, 1), (1, 1)), ((2, 1), (1, 1)), ((1, 1), (1, 2))]),
    Sample("fig6c_parallel_unsafe",
           "Fig. 6C: three adjacent parallel branches; the middle row can be sandwiched",
           [[1] * 5 for _ in range(3)], "graph", (0, 0), fig6c_edges(5)),
    Sample("wide_branches", "a two-lane split and merge around a ramp: many interleavings",
           [[1, 1, 1, 1, 1, 1], [1, 2, 2, 2, 2, 1]], "graph", (0, 0),
           [((0, 0), (1, 0)), ((0, 0), (0, 1)), *along([(1, 0), (2, 0), (3, 0), (4, 0),
                                                       (5, 0)]),
            ((0, 1), (1, 1)), *along([(1, 1), (2, 1), (3, 1), (4, 1), (5, 1)]),
            ((5, 0), (5, 1))]),
]


#: Hazards whose structure itself cannot be compiled safely (so ``termesc check samples/``
#: would rightly reject them): written to tests/data/staircases/ for the tests.
FIXTURES = [
    path_sample("stairs_unremovable",
                "a tower of 3 between two temporary steps, 1 1+1 3 1+1 1: built 1-2-3-2-1, but "
                "taking a step opens a drop of 2 beside the tower",
                [[1, 1, 3, 1, 1]], [(x, 0) for x in range(5)], temporary=[[0, 1, 0, 1, 0]],
                removal=[[(x, 0) for x in range(5)]], leaves=[None]),
    Sample("branch_handover_unsafe",
           "a branching build with a staircase: a robot can leave down the short branch "
           "holding a block while the tower is unfinished, and switch to removal too early",
           [[0, 1, 0, 0], [1, 1, 1, 3], [0, 0, 1, 3], [0, 0, 1, 0]], "graph", (0, 1),
           [((0, 1), (1, 1)), ((1, 1), (1, 0)), ((1, 1), (2, 1)), ((2, 1), (3, 1)),
            ((3, 1), (3, 2)), ((3, 2), (2, 2)), ((2, 2), (2, 3))],
           temporary=[[0, 0, 0, 0], [0, 0, 1, 0], [0, 0, 1, 0], [0, 0, 0, 0]],
           removal=[[(1, 1), (2, 1), (2, 2), (2, 3)]], leaves=[(2, 1)]),
]
FIXTURES_DIR = HERE.parent.parent / "tests" / "data" / "staircases"


def hmap_text(sample: Sample) -> str:
    lines = [f"# name: {sample.name}", f"# description: {sample.description}"]
    temp = sample.temporary or [[0] * len(row) for row in sample.heights]
    lines += [" ".join("." if h == 0 else f"{h}+{t}" if t else str(h)
                       for h, t in zip(row, trow, strict=True))
              for row, trow in zip(sample.heights, temp, strict=True)]
    return "\n".join(lines) + "\n"


def document(sample: Sample) -> dict[str, object]:
    sites = {(x, y) for y, row in enumerate(sample.heights) for x, h in enumerate(row)
             if h or (sample.temporary and sample.temporary[y][x])}
    has_succ = {a for a, _ in sample.edges}
    exits = sorted((s for s in sites if s not in has_succ), key=lambda s: (s[1], s[0]))
    doc: dict[str, object] = {
        "format": "termesc.structpath",
        "format_version": "1.0",
        "structure": {"name": sample.name, "description": sample.description,
                      "width": len(sample.heights[0]), "depth": len(sample.heights),
                      "heights": sample.heights,
                      **({"temporary": sample.temporary} if sample.temporary else {})},
        "kind": sample.kind,
        "entry": list(sample.entry),
        "exits": [list(e) for e in exits],
        "edges": [[list(a), list(b)] for a, b in sample.edges],
    }
    if sample.path is not None:
        doc["path"] = [list(p) for p in sample.path]
    if sample.removal is not None:
        doc["format_version"] = "1.1"
        leaves = sample.leaves or [None] * len(sample.removal)
        doc["removal"] = {"handover": sample.handover, "paths": [
            {"entry": list(route[0]), "exit": list(route[-1]),
             **({"leaves_from": list(leaf)} if leaf is not None else {}),
             "path": [list(s) for s in route]}
            for route, leaf in zip(sample.removal, leaves, strict=True)]}
    return doc


def json_text(doc: dict[str, object]) -> str:
    text = json.dumps(doc, indent=2)
    flat = re.compile(r"\[\s*(-?\d+(?:\s*,\s*-?\d+)*)\s*\]")
    return flat.sub(lambda m: "[" + ", ".join(p.strip() for p in m.group(1).split(",")) + "]",
                    text) + "\n"


def main(out_dir: Path = HERE, fixtures_dir: Path = FIXTURES_DIR) -> int:
    for folder, samples in ((out_dir, SAMPLES), (fixtures_dir, FIXTURES)):
        folder.mkdir(parents=True, exist_ok=True)
        for sample in samples:
            (folder / f"{sample.name}.hmap").write_text(hmap_text(sample), encoding="utf-8")
            (folder / f"{sample.name}.structpath.json").write_text(
                json_text(document(sample)), encoding="utf-8")
    return 0


if __name__ == "__main__":
    sys.exit(main(Path(sys.argv[1]) if len(sys.argv) > 1 else HERE,
                  Path(sys.argv[2]) if len(sys.argv) > 2 else FIXTURES_DIR))
