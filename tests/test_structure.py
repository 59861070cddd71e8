"""The structure model: sizes, neighbours, components, perimeter, validation."""

from __future__ import annotations

import numpy as np
import pytest

from termesc.errors import InputError
from termesc.structure import Structure


def test_counts_and_bounding_box() -> None:
    s = Structure.from_rows([[0, 0, 0], [0, 2, 1], [0, 1, 0]])
    assert (s.site_count, s.block_count, s.max_height) == (3, 4, 2)
    assert s.bounding_box == (1, 1, 2, 2)
    assert s.sites == ((1, 1), (2, 1), (1, 2))
    assert list(s.neighbours((1, 1))) == [(2, 1), (1, 2)]


def test_temporary_blocks_count_in_the_target_only() -> None:
    s = Structure(heights=np.array([[1, 0]]), temporary=np.array([[1, 2]]))
    assert s.target.tolist() == [[2, 2]]
    assert (s.site_count, s.block_count, s.temporary_count) == (2, 1, 3)
    assert Structure(heights=np.array([[1]]), temporary=np.array([[0]])).temporary is None


def test_temporary_shape_must_match() -> None:
    with pytest.raises(ValueError):
        Structure(heights=np.array([[1, 1]]), temporary=np.array([[1]]))


def test_courtyard_rim_is_not_outer_perimeter() -> None:
    s = Structure.from_rows([[1, 1, 1], [1, 0, 1], [1, 1, 1]])
    assert s.outer_perimeter == frozenset(s.sites)
    ring = Structure.from_rows([[1] * 5, [1, 1, 1, 1, 1], [1, 1, 0, 1, 1], [1, 1, 1, 1, 1],
                                [1] * 5])
    assert (2, 1) not in ring.outer_perimeter
    assert (1, 1) not in ring.outer_perimeter
    assert len(ring.outer_perimeter) == 16


def test_entry_candidates_are_height_one_perimeter_sites() -> None:
    s = Structure.from_rows([[1, 2, 1], [2, 1, 2], [1, 2, 1]])
    # The middle 1 is surrounded: not on the outer perimeter.
    assert s.entry_candidates == frozenset({(0, 0), (2, 0), (0, 2), (2, 2)})


def test_components_largest_first() -> None:
    s = Structure.from_rows([[1, 0, 1, 1], [0, 0, 0, 1]])
    assert s.components == (((2, 0), (3, 0), (3, 1)), ((0, 0),))


def test_validate_empty_disconnected_entry() -> None:
    with pytest.raises(InputError) as err:
        Structure.from_rows([[0, 0]]).validate()
    assert err.value.code == "E201"
    with pytest.raises(InputError) as err:
        Structure.from_rows([[1, 0, 1]]).validate()
    assert err.value.code == "E202" and err.value.location.where == "cell(2,0)"
    with pytest.raises(InputError) as err:
        Structure.from_rows([[2, 1]], entry=(0, 0)).validate()
    assert err.value.code == "E204"
    Structure.from_rows([[1, 2]], entry=(0, 0)).validate()


def test_equality_covers_heights_temporary_and_entry() -> None:
    a = Structure.from_rows([[1, 2]], entry=(0, 0))
    assert a == Structure.from_rows([[1, 2]], entry=(0, 0), name="other")
    assert a != Structure.from_rows([[1, 2]])
    assert a != Structure(heights=np.array([[1, 2]]), temporary=np.array([[0, 1]]),
                          entry=(0, 0))


def test_summary_has_the_info_fields() -> None:
    summary = Structure.from_rows([[1, 2, 1]], name="w").summary()
    assert summary["sites"] == 3 and summary["blocks"] == 4
    assert summary["entry_candidates"] == [[0, 0], [2, 0]]


def _flooded_outside(target: np.ndarray) -> np.ndarray:
    """Empty cells joined to the border of the grid padded by one, by a plain flood."""
    free = np.ones((target.shape[0] + 2, target.shape[1] + 2), dtype=bool)
    free[1:-1, 1:-1] = target <= 0
    out = np.zeros_like(free)
    out[0, 0] = True
    todo = [(0, 0)]
    while todo:
        y, x = todo.pop()
        for ny, nx in ((y + 1, x), (y - 1, x), (y, x + 1), (y, x - 1)):
            if (0 <= ny < free.shape[0] and 0 <= nx < free.shape[1] and free[ny, nx]
                    and not out[ny, nx]):
                out[ny, nx] = True
                todo.append((ny, nx))
    return out


def test_the_outside_is_the_flood_from_the_border_on_random_grids() -> None:
    """The outside (found by joining runs of empty cells row to row) is the cells a flood
    from the border reaches: courtyards, spirals and single cells included."""
    rng = np.random.default_rng(7)
    spiral = np.ones((9, 9), dtype=np.int64)
    for (y0, x0, y1, x1) in ((1, 0, 1, 7), (1, 7, 7, 7), (7, 1, 7, 7), (3, 1, 7, 1),
                             (3, 1, 3, 5), (3, 5, 5, 5), (5, 3, 5, 5)):
        spiral[y0:y1 + 1, x0:x1 + 1] = 0
    grids = [spiral, np.ones((1, 1), dtype=np.int64), np.zeros((2, 3), dtype=np.int64)]
    for _ in range(400):
        depth, width = rng.integers(1, 10, size=2)
        grids.append((rng.random((depth, width)) < rng.random()).astype(np.int64))
    for grid in grids:
        assert (Structure(heights=grid).outside == _flooded_outside(grid)).all(), grid


@pytest.mark.parametrize("shape", [(0, 0), (0, 3), (1, 0)])
def test_a_grid_of_no_cells_has_no_components_and_an_outside(shape: tuple[int, int]) -> None:
    structure = Structure(heights=np.zeros(shape, dtype=np.int64))
    assert structure.component_sizes == () and structure.components == ()
    assert structure.outside.all() and structure.outside.shape == (shape[0] + 2, shape[1] + 2)
