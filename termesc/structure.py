"""The target structure: heights, temporary blocks, footprint, perimeter, neighbours.

Coordinates follow MODEL.md: ``heights[y][x]``, ``x`` the column, ``y`` the row, both 0-based;
a site is written ``(x, y)``.

>>> s = Structure.from_rows([[1, 2, 1], [0, 1, 0]], name="bump")
>>> s.site_count, s.block_count, s.max_height
(4, 5, 2)
>>> sorted(s.entry_candidates)
[(0, 0), (1, 1), (2, 0)]
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
import numpy.typing as npt

from termesc.errors import InputError

Site = tuple[int, int]
IntArray = npt.NDArray[np.int64]

#: The four neighbour offsets in the order N, E, S, W (y grows downwards).
OFFSETS: tuple[Site, ...] = ((0, -1), (1, 0), (0, 1), (-1, 0))


def _as_int_array(values: npt.ArrayLike) -> IntArray:
    arr = np.asarray(values, dtype=np.int64)
    if arr.ndim != 2:
        raise ValueError("a height map is two-dimensional")
    return np.ascontiguousarray(arr)


@dataclass(frozen=True, eq=False)
class Structure:
    """A target structure.

    ``heights`` are the permanent target heights; ``temporary`` (same shape, or None) counts the
    temporary blocks to stack on top of them and remove at the end. ``entry`` is a fixed entry
    site when the design names one.
    """

    heights: IntArray
    temporary: IntArray | None = None
    entry: Site | None = None
    name: str = "structure"
    description: str = ""
    source: str | None = field(default=None)

    def __post_init__(self) -> None:
        object.__setattr__(self, "heights", _as_int_array(self.heights))
        if self.temporary is not None:
            temp = _as_int_array(self.temporary)
            if temp.shape != self.heights.shape:
                raise ValueError("temporary blocks must have the shape of the height map")
            object.__setattr__(self, "temporary", temp if temp.any() else None)

    @classmethod
    def from_rows(cls, rows: Sequence[Sequence[int]], **kwargs: object) -> Structure:
        """Build a structure from rows of heights (``rows[y][x]``)."""
        return cls(heights=np.asarray(rows, dtype=np.int64), **kwargs)  # type: ignore[arg-type]

    # -- equality -------------------------------------------------------------------------------
    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Structure):
            return NotImplemented
        same_temp = (self.temporary is None and other.temporary is None) or (
            self.temporary is not None
            and other.temporary is not None
            and np.array_equal(self.temporary, other.temporary)
        )
        return (
            np.array_equal(self.heights, other.heights)
            and same_temp
            and self.entry == other.entry
        )

    def __hash__(self) -> int:
        return hash((self.heights.tobytes(), self.heights.shape, self.entry))

    # -- sizes ----------------------------------------------------------------------------------
    @property
    def width(self) -> int:
        return int(self.heights.shape[1])

    @property
    def depth(self) -> int:
        return int(self.heights.shape[0])

    @cached_property
    def target(self) -> IntArray:
        """Heights to build, temporary blocks included (what the build structpath reaches)."""
        if self.temporary is None:
            return self.heights
        return self.heights + self.temporary

    @property
    def site_count(self) -> int:
        return int(np.count_nonzero(self.target))

    @property
    def block_count(self) -> int:
        """Permanent blocks."""
        return int(self.heights.sum())

    @property
    def temporary_count(self) -> int:
        return 0 if self.temporary is None else int(self.temporary.sum())

    @property
    def max_height(self) -> int:
        return int(self.target.max()) if self.target.size else 0

    @property
    def bounding_box(self) -> tuple[int, int, int, int]:
        """``(x_min, y_min, x_max, y_max)`` of the footprint, inclusive."""
        ys, xs = np.nonzero(self.target)
        if len(xs) == 0:
            return (0, 0, -1, -1)
        return (int(xs.min()), int(ys.min()), int(xs.max()), int(ys.max()))

    # -- sites and neighbours --------------------------------------------------------------------
    def height(self, site: Site) -> int:
        x, y = site
        return int(self.target[y, x])

    def in_bounds(self, site: Site) -> bool:
        x, y = site
        return 0 <= x < self.width and 0 <= y < self.depth

    def is_site(self, site: Site) -> bool:
        return self.in_bounds(site) and self.height(site) > 0

    @cached_property
    def sites(self) -> tuple[Site, ...]:
        """All sites in row-major order (y, then x)."""
        ys, xs = np.nonzero(self.target)
        return tuple(zip(xs.tolist(), ys.tolist(), strict=True))

    def neighbours(self, site: Site) -> Iterator[Site]:
        """The 4-neighbours of ``site`` that are sites, in the order N, E, S, W."""
        x, y = site
        for dx, dy in OFFSETS:
            n = (x + dx, y + dy)
            if self.is_site(n):
                yield n

    # -- connectivity ----------------------------------------------------------------------------
    @cached_property
    def component_labels(self) -> IntArray:
        """Per cell: 0 for empty, else the 1-based index of its component in :attr:`components`."""
        return self._label_components()[0]

    @cached_property
    def components(self) -> tuple[tuple[Site, ...], ...]:
        """4-connected components of the footprint, largest first, each in row-major order."""
        return self._label_components()[1]

    def _label_components(self) -> tuple[IntArray, tuple[tuple[Site, ...], ...]]:
        # Flood fill over flat cell indices: much faster than tuples and sets on large maps.
        width = self.width
        occupied_arr = (self.target > 0).ravel()
        occupied = occupied_arr.tolist()
        size = len(occupied)
        labels_list = [0] * size
        label = 0
        for start in np.flatnonzero(occupied_arr).tolist():
            if labels_list[start]:
                continue
            label += 1
            labels_list[start] = label
            stack = [start]
            while stack:
                cur = stack.pop()
                x = cur % width
                for nxt, ok in ((cur - width, cur >= width), (cur + width, True),
                                (cur - 1, x > 0), (cur + 1, x < width - 1)):
                    if ok and 0 <= nxt < size and occupied[nxt] and not labels_list[nxt]:
                        labels_list[nxt] = label
                        stack.append(nxt)
        raw = np.asarray(labels_list, dtype=np.int64)
        sizes = np.bincount(raw, minlength=label + 1)
        firsts: dict[int, int] = {}
        for index, lab in enumerate(labels_list):
            if lab and lab not in firsts:
                firsts[lab] = index
        order = sorted(range(1, label + 1), key=lambda lab: (-int(sizes[lab]), firsts[lab]))
        relabel = np.zeros(label + 1, dtype=np.int64)
        parts: list[tuple[Site, ...]] = []
        for new_label, old in enumerate(order, start=1):
            relabel[old] = new_label
            cells = np.flatnonzero(raw == old)
            parts.append(tuple(zip((cells % width).tolist(), (cells // width).tolist(),
                                   strict=True)))
        labels = relabel[raw].reshape(self.target.shape)
        return labels, tuple(parts)

    @cached_property
    def outside(self) -> npt.NDArray[np.bool_]:
        """Empty cells connected to the outside of the bounding box, on a grid padded by one."""
        padded = np.zeros((self.depth + 2, self.width + 2), dtype=bool)
        padded[1:-1, 1:-1] = self.target > 0
        width = padded.shape[1]
        free = (~padded.ravel()).tolist()
        size = len(free)
        out = [False] * size
        out[0] = True
        stack = [0]
        while stack:
            cur = stack.pop()
            x = cur % width
            for nxt, ok in ((cur - width, cur >= width), (cur + width, cur + width < size),
                            (cur - 1, x > 0), (cur + 1, x < width - 1)):
                if ok and free[nxt] and not out[nxt]:
                    out[nxt] = True
                    stack.append(nxt)
        return np.asarray(out, dtype=bool).reshape(padded.shape)

    @cached_property
    def outer_perimeter(self) -> frozenset[Site]:
        """Sites 4-adjacent to an empty cell connected to the outside (a courtyard rim is not)."""
        out = self.outside
        occupied = self.target > 0
        touching = out[:-2, 1:-1] | out[2:, 1:-1] | out[1:-1, :-2] | out[1:-1, 2:]
        ys, xs = np.nonzero(occupied & touching)
        return frozenset(zip(xs.tolist(), ys.tolist(), strict=True))

    def is_outer_perimeter(self, site: Site) -> bool:
        return site in self.outer_perimeter

    @cached_property
    def entry_candidates(self) -> frozenset[Site]:
        """Height-1 outer-perimeter sites: where the marker (and any exit) can be."""
        return frozenset(s for s in self.outer_perimeter if self.height(s) == 1)

    def validate(self) -> None:
        """Raise :class:`InputError` unless the structure is buildable in form.

        Checks: not empty, connected footprint, a fixed entry (if any) that can be an entry.
        """
        if self.site_count == 0:
            raise InputError("E201", "empty structure: no cell has a block", path=self.source)
        if len(self.components) > 1:
            parts = "; ".join(
                f"part {i + 1}: {len(p)} sites from (x={p[0][0]}, y={p[0][1]})"
                for i, p in enumerate(self.components)
            )
            first = self.components[1][0]
            raise InputError(
                "E202",
                f"disconnected footprint: {len(self.components)} parts ({parts})",
                path=self.source,
                where=f"cell({first[0]},{first[1]})",
                details={"parts": [[list(s) for s in p[:5]] for p in self.components]},
            )
        if self.entry is not None and self.entry not in self.entry_candidates:
            x, y = self.entry
            raise InputError(
                "E204",
                f"fixed entry (x={x}, y={y}) must be a height-1 site on the outer perimeter",
                path=self.source,
                where=f"cell({x},{y})",
            )

    def summary(self) -> dict[str, object]:
        """Facts about the structure for ``termesc info``."""
        x0, y0, x1, y1 = self.bounding_box
        return {
            "name": self.name,
            "source": self.source,
            "width": self.width,
            "depth": self.depth,
            "sites": self.site_count,
            "blocks": self.block_count,
            "temporary_blocks": self.temporary_count,
            "max_height": self.max_height,
            "bounding_box": {"x_min": x0, "y_min": y0, "x_max": x1, "y_max": y1},
            "components": len(self.components),
            "outer_perimeter_sites": len(self.outer_perimeter),
            "entry_candidates": sorted([list(s) for s in self.entry_candidates],
                                       key=lambda s: (s[1], s[0])),
            "entry": list(self.entry) if self.entry is not None else None,
        }
