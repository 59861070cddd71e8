"""Writes the binary golden fixtures beside this script, without termesc's own writers.

Run: ``.venv/bin/python tests/data/formats/make_fixtures.py``. Each file holds the golden
structure of ``tests/test_formats.py`` (heights ``[[1, 2, 3], [0, 2, 0]]``, temporary blocks
``[[0, 0, 1], [0, 0, 1]]`` where the format can hold them). A test checks the files still
match what this script makes.
"""

from __future__ import annotations

import io
import struct
from pathlib import Path

import numpy as np
from PIL import Image

HERE = Path(__file__).resolve().parent
HEIGHTS = [[1, 2, 3], [0, 2, 0]]
TEMPORARY = [[0, 0, 1], [0, 0, 1]]


def chunk(ident: bytes, content: bytes, children: bytes = b"") -> bytes:
    return ident + struct.pack("<ii", len(content), len(children)) + content + children


def vox(version: int) -> bytes:
    """SIZE/XYZI in .vox coordinates (y flipped), temporary blocks colour 255, among chunks a
    reader must skip: nTRN, RGBA and an unknown one; version 200 also has a PACK of 1."""
    voxels = []
    for y, row in enumerate(HEIGHTS):
        for x, h in enumerate(row):
            for z in range(h + TEMPORARY[y][x]):
                voxels.append((x, 1 - y, z, 255 if z >= h else 7))
    body = struct.pack("<i", len(voxels)) + b"".join(struct.pack("<4B", *v) for v in voxels)
    before = chunk(b"PACK", struct.pack("<i", 1)) if version == 200 else b""
    extra = chunk(b"nTRN", b"\x00" * 28) + chunk(b"RGBA", b"\x01" * 1024) + chunk(b"ZZZZ", b"")
    children = before + chunk(b"SIZE", struct.pack("<3i", 3, 2, 4)) + chunk(b"XYZI", body) + extra
    return b"VOX " + struct.pack("<i", version) + chunk(b"MAIN", b"", children)


def npy(array: np.ndarray) -> bytes:
    buf = io.BytesIO()
    np.save(buf, array, allow_pickle=False)
    return buf.getvalue()


def png(array: np.ndarray) -> bytes:
    buf = io.BytesIO()
    Image.fromarray(array).save(buf, format="PNG")
    return buf.getvalue()


def occupancy() -> np.ndarray:
    """[z][y][x]: 1 a block, 2 a temporary block."""
    h, t = np.array(HEIGHTS), np.array(TEMPORARY)
    z = np.arange(int((h + t).max()))[:, None, None]
    return np.where(z < h, 1, np.where(z < h + t, 2, 0)).astype(np.uint8)


def outputs() -> dict[str, bytes]:
    return {
        "golden2d.npy": npy(np.array(HEIGHTS, dtype=np.int32)),
        "golden3d.npy": npy(occupancy()),
        "golden8.png": png(np.array(HEIGHTS, dtype=np.uint8)),
        "golden16.png": png(np.array(HEIGHTS, dtype=np.uint16) * 100),
        "golden150.vox": vox(150),
        "golden200.vox": vox(200),
    }


if __name__ == "__main__":
    for name, data in outputs().items():
        (HERE / name).write_bytes(data)
        print(f"wrote {name} ({len(data)} bytes)")
