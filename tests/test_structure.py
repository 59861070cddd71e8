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
