"""Structure.components against a plain flood fill, on random footprints."""

from __future__ import annotations

from collections import deque

import numpy as np
from hypothesis import given
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from termesc.structure import Site, Structure


def flood_fill_components(occupied: np.ndarray) -> tuple[tuple[Site, ...], ...]:
    depth, width = occupied.shape
    seen = np.zeros_like(occupied, dtype=bool)
    parts = []
    for y in range(depth):
        for x in range(width):
            if not occupied[y, x] or seen[y, x]:
                continue
            seen[y, x] = True
            queue, part = deque([(x, y)]), []
            while queue:
                cx, cy = queue.popleft()
                part.append((cx, cy))
                for nx, ny in ((cx + 1, cy), (cx - 1, cy), (cx, cy + 1), (cx, cy - 1)):
                    if 0 <= nx < width and 0 <= ny < depth and occupied[ny, nx] \
                            and not seen[ny, nx]:
                        seen[ny, nx] = True
                        queue.append((nx, ny))
            parts.append(tuple(sorted(part, key=lambda s: (s[1], s[0]))))
    parts.sort(key=lambda p: (-len(p), p[0][1], p[0][0]))
    return tuple(parts)


@given(arrays(np.int64, st.tuples(st.integers(1, 9), st.integers(1, 9)),
              elements=st.integers(0, 2)))
def test_components_match_a_flood_fill(heights: np.ndarray) -> None:
    structure = Structure(heights)
    expected = flood_fill_components(heights > 0)
    assert structure.components == expected
    assert structure.component_sizes == tuple(len(p) for p in expected)
    labels = structure.component_labels
    for number, part in enumerate(expected, start=1):
        assert all(labels[y, x] == number for x, y in part)
    assert int(np.count_nonzero(labels)) == structure.site_count


def test_a_spiral_is_one_component() -> None:
    # a spiral's runs join only through long detours: union-find must follow them all
    size = 21
    grid = np.zeros((size, size), dtype=np.int64)
    x = y = 0
    dx, dy = 1, 0
    low, high = 0, size - 1
    top = 0
    for _ in range(size * size):
        grid[y, x] = 1
        nx, ny = x + 2 * dx, y + 2 * dy
        if not (low <= nx <= high and top <= ny <= high) or grid[ny, nx]:
            dx, dy = -dy, dx
            nx, ny = x + 2 * dx, y + 2 * dy
            if not (low <= nx <= high and top <= ny <= high) or grid[ny, nx]:
                break
        grid[y + dy, x + dx] = 1
        x, y = nx, ny
    structure = Structure(grid)
    assert structure.components == flood_fill_components(grid > 0)
    assert len(structure.component_sizes) == 1
