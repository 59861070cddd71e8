"""Writes the binary samples (PNG, NumPy, MagicaVoxel) from the height maps defined here.

Run from the project root: ``.venv/bin/python samples/make_binary_samples.py``. The files it
writes are committed; tests check that they still match what this script makes.
"""

from __future__ import annotations

import io
import struct
import sys
from pathlib import Path

import numpy as np
from PIL import Image

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))

from termesc.formats import npy, vox  # noqa: E402
from termesc.structure import Structure  # noqa: E402


def pyramid(side: int) -> np.ndarray:
    """A stepped pyramid: each ring one block higher than the ring around it."""
    idx = np.arange(side)
    ring = np.minimum(idx[:, None], idx[None, :])
    ring = np.minimum(ring, np.minimum(side - 1 - idx[:, None], side - 1 - idx[None, :]))
    return (ring + 1).astype(np.int64)


def plus() -> np.ndarray:
    return np.array([
        [0, 0, 1, 0, 0],
        [0, 0, 2, 0, 0],
        [1, 2, 3, 2, 1],
        [0, 0, 2, 0, 0],
        [0, 0, 1, 0, 0],
    ], dtype=np.int64)


def plateau() -> np.ndarray:
    """A low ridge, stored as a 16-bit grey PNG (one grey level per block all the same)."""
    heights = np.zeros((4, 6), dtype=np.int64)
    heights[1:3, :] = [[1, 2, 3, 3, 2, 1], [1, 2, 3, 3, 2, 1]]
    return heights


def tower_with_staircase() -> Structure:
    """A 2x2 tower of 4 on a base of height 1, with a two-lane staircase of temporary blocks
    on the base (6 blocks, the lower bound (4 - 1)(4 - 2))."""
    heights = np.array([[1, 1, 1, 4, 4], [1, 1, 1, 4, 4]], dtype=np.int64)
    temporary = np.array([[0, 1, 2, 0, 0], [0, 1, 2, 0, 0]], dtype=np.int64)
    return Structure(heights=heights, temporary=temporary, name="tower")


def courtyard_keep() -> Structure:
    """A square keep around a closed courtyard, with ramps at two opposite corners."""
    heights = np.full((6, 6), 3, dtype=np.int64)
    heights[2:4, 2:4] = 0
    heights[0, 0], heights[0, 1], heights[1, 0] = 1, 2, 2
    heights[5, 5], heights[5, 4], heights[4, 5] = 1, 2, 2
    return Structure(heights=heights, name="keep")


def png_bytes(heights: np.ndarray, bits: int) -> bytes:
    dtype = np.uint8 if bits == 8 else np.uint16
    image = Image.fromarray(heights.astype(dtype))
    buf = io.BytesIO()
    image.save(buf, format="PNG")
    return buf.getvalue()


def chunk(ident: bytes, content: bytes, children: bytes = b"") -> bytes:
    return ident + struct.pack("<ii", len(content), len(children)) + content + children


def vox_version_200(structure: Structure) -> bytes:
    """The version-150 file of our writer, re-wrapped as version 200 with a scene graph.

    The nTRN/nGRP/nSHP/LAYR chunks are what MagicaVoxel 0.99 writes; readers skip them.
    """
    data = vox.write(structure)
    children = data[8 + 12:]
    empty_dict = struct.pack("<i", 0)
    scene = (
        chunk(b"nTRN", struct.pack("<i", 0) + empty_dict + struct.pack("<iiii", 1, -1, -1, 1)
              + empty_dict)
        + chunk(b"nGRP", struct.pack("<i", 1) + empty_dict + struct.pack("<ii", 1, 2))
        + chunk(b"nSHP", struct.pack("<i", 2) + empty_dict + struct.pack("<ii", 1, 0)
                + empty_dict)
        + chunk(b"LAYR", struct.pack("<i", 0) + empty_dict + struct.pack("<i", -1))
    )
    return b"VOX " + struct.pack("<i", 200) + chunk(b"MAIN", b"", children + scene)


def outputs() -> dict[str, bytes]:
    """Every binary sample: file name -> bytes."""
    return {
        "pyramid.png": png_bytes(pyramid(7), 8),
        "plateau16.png": png_bytes(plateau(), 16),
        "plus.npy": npy.write(Structure(heights=plus(), name="plus")),
        "tower.npy": npy.write(tower_with_staircase()),
        "keep.vox": vox_version_200(courtyard_keep()),
        "tower.vox": vox.write(tower_with_staircase()),
    }


def main() -> None:
    for name, data in outputs().items():
        (HERE / name).write_bytes(data)
        print(f"wrote samples/{name} ({len(data)} bytes)")


if __name__ == "__main__":
    main()
