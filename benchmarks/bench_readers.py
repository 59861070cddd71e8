"""Reading meshes, schematics and binvox at 256 x 256 x 64; writes ``docs/performance-readers.md``.

Run from the project root: ``.venv/bin/python benchmarks/bench_readers.py`` (about a minute).
Each case is a file of a 256 x 256 footprint up to 64 high, made here, read whole through
``termesc.formats.read_bytes`` (parse, voxelise or decode, the overhang policy, the structure
checks) five times; the table gives the median and the fastest run, and the peak of Python's
traced allocations (numpy arrays included) during one more run, against the 4,194,304 voxels
of the grid. The target (issue 14) is under 5 s, with memory that follows the grid.
"""

from __future__ import annotations

import io
import platform
import statistics
import struct
import sys
import time
import tracemalloc
from collections.abc import Callable
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from termesc.fileio import atomic_write_text  # noqa: E402
from termesc.formats import read_bytes  # noqa: E402
from termesc.formats.options import ReadOptions  # noqa: E402
from termesc.structure import Structure  # noqa: E402

SIDE, TALL = 256, 64
GRID = SIDE * SIDE * TALL
RUNS = 5


def terrain() -> np.ndarray:
    """Heights 1..64 over 256 x 256: two crossing waves."""
    y, x = np.mgrid[0:SIDE, 0:SIDE]
    waves = np.sin(x / 23.0) * np.cos(y / 31.0) + 0.5 * np.sin((x + y) / 17.0)
    return (1 + np.round((waves + 1.5) / 3.0 * (TALL - 1))).astype(np.int64)


def terrain_stl() -> bytes:
    """A closed height-field mesh: a triangulated top surface, a flat bottom, four walls
    (263,168 triangles)."""
    h = terrain().astype(np.float64)
    corners = np.zeros((SIDE + 1, SIDE + 1))
    corners[:-1, :-1] = h  # each grid corner takes the height of a neighbouring column
    corners[-1, :-1], corners[:-1, -1], corners[-1, -1] = h[-1], h[:, -1], h[-1, -1]
    n = SIDE + 1
    jj, ii = np.mgrid[0:n, 0:n]
    top = np.stack([ii, jj, corners], axis=-1).reshape(-1, 3)
    bottom = np.stack([ii, jj, np.zeros_like(corners)], axis=-1).reshape(-1, 3)
    vertices = np.concatenate([top, bottom]).astype(np.float64)
    a = (jj[:-1, :-1] * n + ii[:-1, :-1]).ravel()
    b, c, d = a + 1, a + n, a + n + 1
    faces = [np.stack([a, b, d], 1), np.stack([a, d, c], 1)]
    off = n * n
    faces += [np.stack([a + off, d + off, b + off], 1), np.stack([a + off, c + off, d + off], 1)]
    edge = np.arange(SIDE)
    walls = []
    rims = [edge, SIDE * n + SIDE - edge, SIDE + edge * n, (SIDE - edge) * n]
    nxt = [edge + 1, SIDE * n + SIDE - edge - 1, SIDE + (edge + 1) * n, (SIDE - edge - 1) * n]
    for p, q in zip(rims, nxt, strict=True):  # counter-clockwise round the border
        walls += [np.stack([p, p + off, q + off], 1), np.stack([p, q + off, q], 1)]
    tris = vertices[np.concatenate(faces + walls)]
    out = bytearray(b"terrain".ljust(80, b" ")) + struct.pack("<I", len(tris))
    record = np.zeros(len(tris), dtype=[("n", "<f4", 3), ("v", "<f4", (3, 3)), ("a", "<u2")])
    record["v"] = tris
    return bytes(out) + record.tobytes()


def sponge(palette_size: int) -> bytes:
    """A Sponge v3 schematic of the terrain, stone below and ``palette_size`` kinds of block."""
    import gzip

    from nbtlib import ByteArray, Compound, File, Int, Short

    h = terrain()
    y = np.arange(TALL)[:, None, None]
    kinds = 1 + (np.arange(SIDE)[None, None, :] % (palette_size - 1))
    cells = np.where(y < h[None], kinds, 0).astype(np.int64).ravel()  # [y][z][x]
    data = bytearray()
    if palette_size <= 128:
        data = bytearray(cells.astype(np.uint8).tobytes())
    else:
        for v in cells.tolist():
            while v >= 0x80:
                data.append((v & 0x7F) | 0x80)
                v >>= 7
            data.append(v)
    palette = {"minecraft:air": 0, **{f"minecraft:block_{i}": i for i in range(1, palette_size)}}
    schem = Compound({"Version": Int(3), "Width": Short(SIDE), "Height": Short(TALL),
                      "Length": Short(SIDE),
                      "Blocks": Compound({"Palette": Compound({k: Int(v) for k, v in
                                                               palette.items()}),
                                          "Data": ByteArray(np.frombuffer(bytes(data),
                                                                          np.int8))})})
    buf = io.BytesIO()
    File({"Schematic": schem}).write(buf)
    return gzip.compress(buf.getvalue(), compresslevel=1)


def litematic() -> bytes:
    import gzip

    from nbtlib import Compound, File, Int, List, LongArray, String

    h = terrain()
    y = np.arange(TALL)[:, None, None]
    cells = np.where(y < h[None], 1, 0).astype(np.uint64).ravel()
    bits = 2
    index = np.arange(cells.size, dtype=np.uint64) * np.uint64(bits)
    words = np.zeros(-(-cells.size * bits // 64), dtype=np.uint64)
    np.bitwise_or.at(words, index >> np.uint64(6), cells << (index & np.uint64(63)))
    region = Compound({
        "Position": Compound({"x": Int(0), "y": Int(0), "z": Int(0)}),
        "Size": Compound({"x": Int(SIDE), "y": Int(TALL), "z": Int(SIDE)}),
        "BlockStatePalette": List[Compound]([Compound({"Name": String("minecraft:air")}),
                                             Compound({"Name": String("minecraft:stone")})]),
        "BlockStates": LongArray(words.view(np.int64)),
    })
    buf = io.BytesIO()
    File({"Version": Int(6), "Regions": Compound({"terrain": region})}).write(buf)
    return gzip.compress(buf.getvalue(), compresslevel=1)


def binvox() -> bytes:
    from termesc.formats.binvox import write

    return write(Structure(heights=terrain()))


CASES: list[tuple[str, str, Callable[[], bytes], ReadOptions]] = [
    ("STL mesh, 263,168 triangles, --size 256", "terrain.stl", terrain_stl,
     ReadOptions(size=SIDE)),
    ("STL mesh, same, --repair (top surface)", "terrain.stl", terrain_stl,
     ReadOptions(size=SIDE, repair=True)),
    ("Sponge v3 schematic, 16 block kinds", "terrain.schem", lambda: sponge(16), ReadOptions()),
    ("Sponge v3 schematic, 300 block kinds (2-byte varints)", "terrain.schem",
     lambda: sponge(300), ReadOptions()),
    ("Litematica, one region", "terrain.litematic", litematic, ReadOptions()),
    ("binvox, 256^3 cube", "terrain.binvox", binvox, ReadOptions()),
]


def measure(data: bytes, name: str, options: ReadOptions) -> tuple[list[float], int, int]:
    seconds = []
    blocks = 0
    for _ in range(RUNS):
        start = time.perf_counter()
        loaded = read_bytes(data, name, options=options)
        seconds.append(time.perf_counter() - start)
        blocks = loaded.structure.block_count
    tracemalloc.start()
    read_bytes(data, name, options=options)
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    return seconds, peak, blocks


def main() -> None:
    expected = int(terrain().sum())
    rows = []
    for title, name, make, options in CASES:
        data = make()
        seconds, peak, blocks = measure(data, name, options)
        rows.append((title, len(data), statistics.median(seconds), min(seconds), peak, blocks))
        print(f"{title}: median {statistics.median(seconds):.2f} s, peak {peak / 2**20:.0f} MiB,"
              f" {blocks} blocks (terrain holds {expected})", flush=True)
    lines = [
        "# Reading meshes, schematics and binvox: speed and memory",
        "",
        "Generated by `benchmarks/bench_readers.py` (do not edit by hand). Every file holds the",
        f"same terrain: a {SIDE} x {SIDE} footprint, heights 1 to {TALL} ({expected:,} blocks;",
        f"the grid is {GRID:,} voxels). Each is read whole by `termesc.formats.read_bytes`",
        f"(parse, voxelise or decode, the overhang policy, the structure checks), {RUNS} times",
        "in one run; peak memory is the largest total of Python's traced allocations (numpy",
        "arrays included) in one more read.",
        f"Machine: {platform.machine()}, Python {platform.python_version()}, shared 2 cores.",
        "The target (issue 14) is under 5 s.",
        "",
        "| file | size | median | fastest | peak memory | peak / grid voxel | blocks read |",
        "|---|---|---|---|---|---|---|",
    ]
    for title, size, med, fast, peak, blocks in rows:
        lines.append(f"| {title} | {size / 2**20:.1f} MiB | {med:.2f} s | {fast:.2f} s | "
                     f"{peak / 2**20:.0f} MiB | {peak / GRID:.1f} bytes | {blocks:,} |")
    mesh_blocks = rows[0][5]
    lines += ["", f"The mesh gives {abs(mesh_blocks - expected):,} "
              f"{'fewer' if mesh_blocks < expected else 'more'} blocks than the terrain holds "
              f"({abs(mesh_blocks - expected) / expected:.1%}): its top surface is triangulated",
              "between the columns' corners, so on a slope a column's centre lies a little below "
              "or above", "the column's own height. The mesh's memory is mostly trimesh's parse "
              "of 263,168 triangles;", "the voxelising itself works in chunks.", ""]
    atomic_write_text(ROOT / "docs" / "performance-readers.md", "\n".join(lines))
    print("wrote docs/performance-readers.md")


if __name__ == "__main__":
    main()
