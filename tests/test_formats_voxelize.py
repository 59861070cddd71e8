"""The solid voxeliser: voxel centres inside the surface, ties on shared edges counted once."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from termesc.formats.voxelize import (
    Grid,
    box_triangles,
    crossings,
    solid_occupancy,
    solid_with_ambiguity,
    top_surface,
)

ORIGIN = (0.0, 0.0, 0.0)


def _rotation(angle: float, axis: int) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    r = np.eye(3)
    a, b = [i for i in range(3) if i != axis]
    r[a, a], r[a, b], r[b, a], r[b, b] = c, -s, s, c
    return r


@pytest.mark.parametrize("rule", ["winding", "parity"])
def test_a_box_fills_exactly_the_voxels_whose_centres_it_holds(rule: str) -> None:
    box = box_triangles((0, 0, 0), (3, 2, 1))
    grid = Grid(ORIGIN, 0.5, (6, 4, 2))
    filled = solid_occupancy(box, grid, rule)  # type: ignore[arg-type]
    assert filled.shape == (2, 4, 6) and filled.all()
    bigger = Grid((-1.0, -1.0, -1.0), 0.5, (10, 8, 6))
    assert solid_occupancy(box, bigger, rule).sum() == 6 * 4 * 2  # type: ignore[arg-type]


def test_faces_through_voxel_centres_count_once_and_the_diagonals_too() -> None:
    # every face and every triangle diagonal passes exactly through a row of voxel centres
    box = box_triangles((0.5, 0.5, 0.5), (4.5, 3.5, 2.5))
    filled, unclosed = solid_with_ambiguity(box, Grid(ORIGIN, 1.0, (5, 4, 3)), "winding")
    assert unclosed == 0
    # half-open along every axis: 4 x 3 columns of 2 voxels
    assert filled.sum() == 4 * 3 * 2
    assert filled.any(axis=0).sum() == 12


def test_a_ray_through_a_shared_edge_crosses_one_triangle_not_two() -> None:
    # the top face's diagonal runs through column (1, 1)'s centre
    box = box_triangles((0, 0, 0), (3, 3, 1))
    hits = crossings(box, Grid(ORIGIN, 1.0, (3, 3, 1)))
    per_column = np.bincount(hits.column, minlength=9)
    assert per_column.tolist() == [2] * 9  # one entry through the bottom, one exit on top


def test_overlapping_boxes_unite_by_winding_and_cancel_by_parity() -> None:
    both = np.concatenate([box_triangles((0, 0, 0), (2, 2, 2)),
                           box_triangles((1, 1, 1), (3, 3, 3))])
    grid = Grid(ORIGIN, 1.0, (3, 3, 3))
    assert solid_occupancy(both, grid, "winding").sum() == 8 + 8 - 1
    assert solid_occupancy(both, grid, "parity").sum() == 8 + 8 - 2


def test_an_inner_shell_turned_inward_makes_a_hollow() -> None:
    outer = box_triangles((0, 0, 0), (5, 5, 5))
    inner = box_triangles((1, 1, 1), (4, 4, 4))[:, ::-1, :]  # faces turned inward
    grid = Grid(ORIGIN, 1.0, (5, 5, 5))
    for rule in ("winding", "parity"):
        filled = solid_occupancy(np.concatenate([outer, inner]), grid, rule)  # type: ignore[arg-type]
        assert filled.sum() == 125 - 27
        assert not filled[2, 2, 2]


def test_a_rotated_box_matches_its_volume() -> None:
    rng = np.random.default_rng(7)
    for _ in range(4):
        sides = rng.uniform(1.5, 4.0, 3)
        box = box_triangles((0, 0, 0), tuple(sides))  # type: ignore[arg-type]
        r = _rotation(rng.uniform(0, np.pi), 2) @ _rotation(rng.uniform(0, np.pi), 0)
        tri = box @ r.T
        low, high = tri.reshape(-1, 3).min(axis=0), tri.reshape(-1, 3).max(axis=0)
        pitch = 0.05
        shape = tuple(int(np.ceil(e / pitch)) for e in high - low)
        grid = Grid(tuple(low), pitch, shape)  # type: ignore[arg-type]
        filled, unclosed = solid_with_ambiguity(tri, grid, "winding")
        assert unclosed == 0
        expected = float(np.prod(sides)) / pitch ** 3
        assert abs(filled.sum() - expected) / expected < 0.02


def test_an_octahedron_at_fine_pitch_approaches_its_volume() -> None:
    v = np.array([[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]], float)
    faces = [(0, 2, 4), (2, 1, 4), (1, 3, 4), (3, 0, 4), (2, 0, 5), (1, 2, 5), (3, 1, 5),
             (0, 3, 5)]
    tri = v[np.array(faces)]
    grid = Grid((-1.0, -1.0, -1.0), 0.02, (100, 100, 100))
    filled = solid_occupancy(tri, grid, "winding")
    expected = (4 / 3) / 0.02 ** 3
    assert abs(filled.sum() - expected) / expected < 0.01


def test_top_surface_reads_an_open_box_as_a_height_field() -> None:
    box = box_triangles((0, 0, 0), (2, 2, 3))
    open_top = box[2:]  # the two bottom triangles gone: still a roof over every column
    tops = top_surface(open_top, Grid(ORIGIN, 1.0, (2, 2, 3)))
    assert tops.tolist() == [[3, 3], [3, 3]]
    # a column that meets no triangle is empty
    assert top_surface(open_top, Grid((-1.0, 0.0, 0.0), 1.0, (3, 2, 3))).tolist() == [
        [0, 3, 3], [0, 3, 3]]


def test_vertical_walls_alone_stop_no_ray() -> None:
    walls = box_triangles((0, 0, 0), (2, 2, 2))[4:]  # only the four vertical sides
    assert crossings(walls, Grid(ORIGIN, 1.0, (2, 2, 2))).column.size == 0


@given(st.integers(1, 6), st.integers(1, 6), st.integers(1, 6), st.integers(0, 3),
       st.integers(0, 3), st.integers(0, 3), st.sampled_from([0.5, 1.0, 0.25]))
def test_any_grid_aligned_box_is_voxelised_exactly(w: int, d: int, h: int, ox: int, oy: int,
                                                   oz: int, pitch: float) -> None:
    box = box_triangles((ox, oy, oz), (ox + w, oy + d, oz + h))
    grid = Grid(ORIGIN, pitch, tuple(int((o + n) / pitch) + 1 for o, n in  # type: ignore[arg-type]
                                     ((ox, w), (oy, d), (oz, h))))
    filled, unclosed = solid_with_ambiguity(box, grid, "winding")
    assert unclosed == 0
    assert filled.sum() == round(w * d * h / pitch ** 3)
