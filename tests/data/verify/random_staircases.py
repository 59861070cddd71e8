"""Random small structures with temporary blocks, a U-shaped build path and a removal path,
for cross-checking the removal rules R0-R3 and the explorers.

``random_staircase(rng)`` draws two rows of ``n`` sites: permanent heights and temporary blocks
at random (full heights at most 4), a build path along row 0 and back along row 1, and a removal
path that is the same U with a middle part left out (or not). The result may break any rule.
"""

from __future__ import annotations

import itertools
import random
from dataclasses import dataclass
from typing import Any

from termesc.structure import Site
from termesc.verify import document_for
from termesc.verify.removal import with_removal


@dataclass(frozen=True)
class StaircaseCase:
    permanent: list[list[int]]
    temporary: list[list[int]]
    path: list[Site]
    route: list[Site]
    leaves: Site | None

    def document(self, handover: str = "barrier") -> dict[str, Any]:
        edges = list(zip(self.path, self.path[1:], strict=False))
        doc = document_for(self.permanent, edges, kind="path", path=self.path,
                           temporary=self.temporary, name="random")
        return with_removal(doc, [self.route], [self.leaves], handover)

    @property
    def sites(self) -> list[Site]:
        return [(x, y) for y in range(2) for x in range(len(self.permanent[0]))]


def random_staircase(rng: random.Random, n: int = 4) -> StaircaseCase | None:
    # full heights rising along row 0 and falling back along row 1, steps of at most 1
    row0 = [1]
    for _ in range(n - 1):
        row0.append(min(4, row0[-1] + rng.choice([0, 1, 1])))
    row1 = [max(1, h - rng.choice([0, 0, 1])) for h in row0]
    row1[0] = 1
    if any(abs(a - b) > 1 for a, b in itertools.pairwise(row1)):
        return None
    perm = [[0] * n for _ in range(2)]
    temp = [[0] * n for _ in range(2)]
    base = rng.choice([None, 0, 1])  # temporary blocks on a flat base, or anywhere
    for y, row in enumerate((row0, row1)):
        for x, full in enumerate(row):
            if base is not None and rng.random() < 0.85:
                p = min(full, base)
            else:
                p = rng.randint(0, full)
            perm[y][x], temp[y][x] = p, full - p
    if not any(temp[y][x] for y in range(2) for x in range(n)):
        return None
    path = [(x, 0) for x in range(n)] + [(x, 1) for x in range(n - 1, -1, -1)]
    cut = rng.randrange(n)  # the removal path crosses from (cut, 0) to (cut, 1)
    route = [(x, 0) for x in range(cut + 1)] + [(x, 1) for x in range(cut, -1, -1)]
    leaves = (cut, 0) if cut < n - 1 else None
    return StaircaseCase(perm, temp, path, route, leaves)
