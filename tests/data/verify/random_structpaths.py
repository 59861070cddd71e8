"""Random small structpaths for cross-checking the static rules against the explorer.

``random_case(rng)`` draws a height map and a DAG over its sites: a random search order from
a height-1 perimeter entry, edges between adjacent sites oriented along that order, the search
tree always kept and each other edge kept with some probability. The result may break any rule.
"""

from __future__ import annotations

import random
from typing import Any

from termesc.structure import Site, Structure
from termesc.verify import document_for


def random_case(rng: random.Random, width: int = 3, depth: int = 3,
                max_height: int = 3) -> tuple[Structure, dict[str, Any]] | None:
    rows = [[rng.choice([1, 1, 2, 2, 3][: 2 + max_height]) if rng.random() > 0.15 else 0
             for _ in range(width)] for _ in range(depth)]
    structure = Structure.from_rows(rows)
    if structure.site_count < 2 or len(structure.components) != 1:
        return None
    entries = sorted(structure.entry_candidates)
    if not entries:
        return None
    entry = rng.choice(entries)
    order: list[Site] = [entry]
    seen = {entry}
    tree: set[tuple[Site, Site]] = set()
    frontier = [(entry, n) for n in structure.neighbours(entry)]
    while frontier:
        a, b = frontier.pop(rng.randrange(len(frontier)))
        if b in seen:
            continue
        seen.add(b)
        order.append(b)
        tree.add((a, b))
        frontier.extend((b, n) for n in structure.neighbours(b) if n not in seen)
    rank = {s: i for i, s in enumerate(order)}
    keep = rng.random()
    edges = set(tree)
    for s in structure.sites:
        for n in structure.neighbours(s):
            if rank[s] < rank[n] and rng.random() < keep:
                edges.add((s, n))
    ordered = sorted(edges, key=lambda e: (rank[e[0]], rank[e[1]]))
    return structure, document_for(rows, ordered, entry=entry)
