"""The target structure: heights, temporary blocks, footprint, perimeter, neighbours.

Coordinates as in the model: ``heights[y][x]``, ``x`` the column, ``y`` the row, both 0-based;
a site is written ``(x, y)``.

>>> s = Structure.from_rows([[1, 2, 1], [0, 1, 0]], name="bump")
>>> s.site_count, s.block_count, s.max_height
(4, 5, 2)
>>> sorted(s.entry_candidates)
[(0, 0), (1, 1), (2, 0)]
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable, Collection, Iterable, Iterator, Sequence
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
import numpy.typing as npt

from termesc.errors import InputError

Site = tuple[int, int]
IntArray = npt.NDArray[np.int64]

#: The four neighbour offsets in the order N, E, S, W (y grows downwards).
OFFSETS: tuple[Site, ...] = ((0, -1), (1, 0), (0, 1), (-1, 0))


def site_groups(cells: Iterable[Site], joined: Callable[[Site, Site], bool] | None = None
           ) -> list[list[Site]]:
    """``cells`` in 4-connected groups (neighbours in one group where ``joined`` allows the
    step, every step without it), each sorted row by row, the group of the first cell row by
    row first.

    >>> site_groups([(0, 0), (1, 0), (3, 0)])
    [[(0, 0), (1, 0)], [(3, 0)]]
    """
    left = set(cells)
    found: list[list[Site]] = []
    while left:
        first = min(left, key=lambda c: (c[1], c[0]))
        group, stack = [first], [first]
        left.discard(first)
        while stack:
            c = stack.pop()
            for dx, dy in OFFSETS:
                n = (c[0] + dx, c[1] + dy)
                if n in left and (joined is None or joined(c, n)):
                    left.discard(n)
                    group.append(n)
                    stack.append(n)
        found.append(sorted(group, key=lambda c: (c[1], c[0])))
    return found


def steps_within(cells: Collection[Site], start: Site) -> dict[Site, int]:
    """The fewest steps from ``start`` to each cell of ``cells`` it reaches over ``cells``.

    >>> steps_within({(0, 0), (1, 0), (1, 1), (3, 0)}, (0, 0))
    {(0, 0): 0, (1, 0): 1, (1, 1): 2}
    """
    steps = {start: 0}
    queue = deque([start])
    while queue:
        c = queue.popleft()
        for dx, dy in OFFSETS:
            n = (c[0] + dx, c[1] + dy)
            if n in cells and n not in steps:
                steps[n] = steps[c] + 1
                queue.append(n)
    return steps


def _as_int_array(values: npt.ArrayLike) -> IntArray:
    arr = np.asarray(values, dtype=np.int64)
    if arr.ndim != 2:
        raise ValueError("a height map is two-dimensional")
    return np.ascontiguousarray(arr)


#: Parts of a disconnected footprint that its error message names.
SHOWN_PARTS = 5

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
        """Per cell: 0 for empty, else the 1-based index of its component in :attr:`components`.

        Components are numbered largest first, ties by their first cell in row-major order.
        """
        return self._component_data[0]

    @cached_property
    def component_sizes(self) -> tuple[int, ...]:
        """Sites per component, in the order of :attr:`components`."""
        return self._component_data[1]

    @cached_property
    def components(self) -> tuple[tuple[Site, ...], ...]:
        """4-connected components of the footprint, largest first, each in row-major order."""
        labels = self.component_labels.ravel()
        # a stable sort by label keeps each component's cells in row-major order; the empty
        # cells (label 0) come first
        order = np.argsort(labels, kind="stable")
        bounds = np.cumsum((int(np.count_nonzero(labels == 0)), *self.component_sizes))
        width = self.width
        parts: list[tuple[Site, ...]] = []
        for k in range(len(self.component_sizes)):
            cells = order[bounds[k]:bounds[k + 1]]
            parts.append(tuple(zip((cells % width).tolist(), (cells // width).tolist(),
                                   strict=True)))
        return tuple(parts)

    @cached_property
    def _component_data(self) -> tuple[IntArray, tuple[int, ...]]:
        occupied = self.target > 0
        flat_occupied = occupied.ravel()
        cell_root = _run_roots(occupied).ravel()
        unique_roots, first_cell, sizes = np.unique(cell_root[flat_occupied], return_index=True,
                                                    return_counts=True)
        first_index = np.flatnonzero(flat_occupied)[first_cell]
        order = sorted(range(len(unique_roots)), key=lambda k: (-int(sizes[k]),
                                                               int(first_index[k])))
        relabel = np.zeros(int(cell_root.max(initial=-1)) + 2, dtype=np.int64)
        for new_label, k in enumerate(order, start=1):
            relabel[unique_roots[k]] = new_label
        labels = np.zeros(occupied.size, dtype=np.int64)
        labels[flat_occupied] = relabel[cell_root[flat_occupied]]
        return labels.reshape(occupied.shape), tuple(int(sizes[k]) for k in order)

    @cached_property
    def outside(self) -> npt.NDArray[np.bool_]:
        """Empty cells connected to the outside of the bounding box, on a grid padded by one."""
        free = np.ones((self.depth + 2, self.width + 2), dtype=bool)
        free[1:-1, 1:-1] = self.target <= 0
        roots = _run_roots(free)
        return np.asarray(roots == roots[0, 0])

    @cached_property
    def open_outside(self) -> npt.NDArray[np.bool_]:
        """The cells of :attr:`outside` (padded the same) from which a robot holding a block
        walks off the grid over empty cells in no trench: none between two cells on one axis
        3 or more high (the seed's narrow corridor, Fig. 2C). A remover steps off a removal
        path's end onto such a cell with the block it took (docs/helped.md, "Trenches as the
        seed means them")."""
        out = self.outside
        tall = np.zeros((self.depth + 4, self.width + 4), dtype=bool)
        tall[2:-2, 2:-2] = self.target >= 3
        corridor = ((tall[:-2, 1:-1] & tall[2:, 1:-1]) | (tall[1:-1, :-2] & tall[1:-1, 2:]))
        free = out & ~corridor
        if not (out & corridor).any():
            return out
        roots = _run_roots(free)
        return np.asarray(free & (roots == roots[0, 0]))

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
        """Height-1 outer-perimeter sites beside ground that leads off the grid through no
        trench (:attr:`open_outside`): where the marker (and any exit) can be. Robots bring
        every block to the marker over the ground, and the seed keeps them out of narrow
        corridors with one (Fig. 2C)."""
        return frozenset(s for s in self.open_perimeter if self.height(s) == 1)

    def no_entry_text(self) -> str:
        """Why :attr:`entry_candidates` is empty, for messages: no height-1 site on the outer
        perimeter, or none with a way in."""
        if any(self.height(s) == 1 for s in self.outer_perimeter):
            return ("no height-1 site on the outer perimeter that robots reach over ground in "
                    "no trench (each has only ground between cells 3 or more high beside it, "
                    "and robots bring every block to the entry: E624)")
        return "no height-1 site on the outer perimeter"

    @cached_property
    def open_perimeter(self) -> frozenset[Site]:
        """The outer-perimeter sites beside :attr:`open_outside`: where robots holding blocks
        step on from the ground or off to it. Heights only grow up to the target, so a site
        with such ground at the target has it at every height below."""
        out = self.open_outside
        return frozenset((x, y) for x, y in self.outer_perimeter
                         if bool(out[y, x + 1] or out[y + 2, x + 1] or out[y + 1, x]
                                 or out[y + 1, x + 2]))

    def validate(self, *, connected: bool = True) -> None:
        """Raise :class:`InputError` unless the structure is buildable in form.

        Checks: not empty, connected footprint (unless ``connected`` is False: the planner that
        joins parts with temporary bridges takes the others), a fixed entry (if any) that can
        be an entry.
        """
        if self.site_count == 0:
            # placed at the first cell, which readers turn into a line and column
            raise InputError("E201", "empty structure: no cell has a block", path=self.source,
                             where="cell(0,0)" if self.heights.size else None)
        if connected and len(self.component_sizes) > 1:
            # a few parts by name: a noisy scan can have thousands, and one message one line
            shown = self.components[:SHOWN_PARTS]
            parts = "; ".join(
                f"part {i + 1}: {len(p)} site{'s' * (len(p) != 1)} from (x={p[0][0]}, "
                f"y={p[0][1]})" for i, p in enumerate(shown)
            )
            more = len(self.components) - len(shown)
            if more:
                parts += f"; and {more:,} more"
            first = self.components[1][0]
            raise InputError(
                "E202",
                f"disconnected footprint: {len(self.components):,} parts ({parts})",
                path=self.source,
                where=f"cell({first[0]},{first[1]})",
                details={"parts": [[list(s) for s in p[:5]] for p in shown],
                         "part_count": len(self.components)},
            )
        if self.entry is not None and self.entry not in self.entry_candidates:
            x, y = self.entry
            raise InputError(
                "E204",
                f"fixed entry ({x},{y}) must be a height-1 site on the outer perimeter, beside "
                "ground that leads off the grid through no trench (between two cells 3 or "
                "more high)",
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
            "components": len(self.component_sizes),
            "outer_perimeter_sites": len(self.outer_perimeter),
            "entry_candidates": sorted([list(s) for s in self.entry_candidates],
                                       key=lambda s: (s[1], s[0])),
            "entry": list(self.entry) if self.entry is not None else None,
        }


def _run_roots(mask: npt.NDArray[np.bool_]) -> IntArray:
    """For each cell of ``mask``, its 4-connected component's label (the least index of the
    runs of cells along a row that it joins), -1 off the mask. The runs of each row are
    joined to the runs they touch in the next; a union-find over runs (not cells) keeps this
    fast on large maps."""
    depth, width = mask.shape
    padded = np.zeros((depth, width + 2), dtype=np.int8)
    padded[:, 1:-1] = mask
    starts = np.diff(padded, axis=1) == 1  # (depth, width + 1): a run starts at column x
    run_of_cell = np.cumsum(starts[:, :-1].ravel()).reshape(depth, width) - 1
    run_count = int(starts.sum())
    parent = list(range(run_count))

    def find(run: int) -> int:
        while parent[run] != run:
            parent[run] = parent[parent[run]]
            run = parent[run]
        return run

    touching = mask[:-1] & mask[1:]
    keys = np.unique(run_of_cell[:-1][touching] * run_count + run_of_cell[1:][touching])
    for a, b in zip((keys // run_count).tolist(), (keys % run_count).tolist(), strict=True):
        root_a, root_b = find(a), find(b)
        if root_a != root_b:
            parent[max(root_a, root_b)] = min(root_a, root_b)
    roots = np.asarray([find(r) for r in range(run_count)], dtype=np.int64)
    out = np.full(mask.shape, -1, dtype=np.int64)
    out[mask] = roots[run_of_cell[mask]]
    return out
