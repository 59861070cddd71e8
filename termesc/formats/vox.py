"""MagicaVoxel ``.vox`` files, with a reader of our own (no third-party parser).

Layout: ``"VOX "``, version (150 or 200), then a ``MAIN`` chunk whose children are chunks of
``id, content size, children size, content, children`` (little-endian 32-bit sizes). We use
``SIZE`` and ``XYZI`` (and ``PACK`` to refuse several models); every other chunk (``nTRN``,
``nGRP``, ``nSHP``, ``LAYR``, ``RGBA``, ``MATL``, ``rOBJ``, ``rCAM``, ``NOTE``, ``IMAP``...)
is skipped by its sizes. Exactly one model.

Axes: .vox z is up, as ours. Seen from above in MagicaVoxel, .vox x runs right and .vox y runs
away from the viewer (up the screen), while our rows run down the page, so
``x = vox_x``, ``y = size_y - 1 - vox_y``, ``z = vox_z``: the map reads as the top view.
Colour index 255 marks a temporary block; every other colour is a permanent block.
Errors name places as ``byte(offset)`` or ``voxel(x,y,z)`` in our coordinates.
"""

from __future__ import annotations

import struct

import numpy as np

from termesc.errors import InputError
from termesc.formats._common import MAX_SIDE, Parsed, heights_to_voxels, voxels_to_parsed
from termesc.structure import Structure

NAME = "vox"
EXTENSIONS = (".vox",)
MAGIC = b"VOX "
VERSIONS = (150, 200)
TEMPORARY_COLOUR = 255
PERMANENT_COLOUR = 1


def sniff(data: bytes) -> bool:
    return data.startswith(MAGIC)


class _Reader:
    def __init__(self, data: bytes, path: str) -> None:
        self.data = data
        self.path = path

    def int32(self, offset: int, what: str) -> int:
        if offset + 4 > len(self.data):
            raise InputError("E303", f"truncated .vox file: {what} at byte {offset} is cut off",
                             path=self.path, where=f"byte({offset})")
        return int(struct.unpack_from("<i", self.data, offset)[0])

    def chunk(self, offset: int, end: int) -> tuple[bytes, int, int, int]:
        """``(id, content start, content size, next chunk offset)`` of the chunk at offset."""
        if offset + 12 > len(self.data):
            raise InputError("E303", "truncated .vox file: chunk header cut off",
                             path=self.path, where=f"byte({offset})")
        ident = self.data[offset:offset + 4]
        content = self.int32(offset + 4, "chunk size")
        children = self.int32(offset + 8, "chunk size")
        if content < 0 or children < 0:
            raise InputError("E304", f"corrupt .vox chunk {ident!r}: negative size",
                             path=self.path, where=f"byte({offset + 4})")
        after = offset + 12 + content + children
        if after > len(self.data):
            raise InputError(
                "E303",
                f"truncated .vox file: chunk {ident.decode('latin-1')!r} needs "
                f"{content + children} bytes, the file ends {len(self.data) - offset - 12} "
                "bytes after its header",
                path=self.path, where=f"byte({offset})",
            )
        if after > end:
            raise InputError("E304", f"corrupt .vox chunk {ident!r}: runs past its parent",
                             path=self.path, where=f"byte({offset})")
        return ident, offset + 12, content, after


def read(data: bytes, path: str) -> Parsed:
    r = _Reader(data, path)
    if not data.startswith(MAGIC):
        raise InputError("E304", "corrupt .vox file: it does not start with 'VOX '", path=path,
                         where="byte(0)")
    version = r.int32(4, "version")
    if version not in VERSIONS:
        raise InputError("E307", f"unsupported .vox version {version} (read: 150, 200)",
                         path=path, where="byte(4)")
    ident, start, content, after = r.chunk(8, len(data))
    if ident != b"MAIN":
        raise InputError("E304", f"corrupt .vox file: first chunk is {ident!r}, not MAIN",
                         path=path, where="byte(8)")
    if after == start + content and after < len(data):
        # Some writers leave MAIN's children size at 0 and put the chunks after it anyway.
        after = len(data)
    sizes: list[tuple[int, int, int, int]] = []
    models: list[tuple[int, int]] = []
    offset = start + content
    while offset < after:
        ident, cstart, csize, nxt = r.chunk(offset, after)
        if ident == b"SIZE":
            sx, sy, sz = (r.int32(cstart + 4 * i, "SIZE") for i in range(3))
            sizes.append((sx, sy, sz, offset))
        elif ident == b"XYZI":
            models.append((cstart, csize))
        elif ident == b"PACK":
            count = r.int32(cstart, "PACK")
            if count != 1:
                raise InputError("E307", f".vox file holds {count} models; termesc reads one",
                                 path=path, where=f"byte({offset})")
        offset = nxt
    if len(sizes) != 1 or len(models) != 1:
        raise InputError("E307", f".vox file holds {max(len(sizes), len(models))} models; "
                         "termesc reads exactly one", path=path, where="byte(8)")
    sx, sy, sz, size_at = sizes[0]
    if not all(0 < n <= MAX_SIDE for n in (sx, sy, sz)):
        raise InputError("E304", f"corrupt .vox SIZE {sx}x{sy}x{sz}", path=path,
                         where=f"byte({size_at})")
    cstart, csize = models[0]
    count = r.int32(cstart, "XYZI count")
    if count < 0 or 4 + 4 * count > csize:
        raise InputError("E304", f"corrupt .vox XYZI: {count} voxels do not fit in "
                         f"{csize} bytes", path=path, where=f"byte({cstart})")
    raw = np.frombuffer(data, dtype=np.uint8, count=4 * count, offset=cstart + 4)
    voxels = raw.reshape(count, 4).astype(np.int64)
    occupancy = np.zeros((sz, sy, sx), dtype=np.int64)
    for i, (vx, vy, vz, colour) in enumerate(voxels.tolist()):
        x, y, z = vx, sy - 1 - vy, vz
        if vx >= sx or vy >= sy or vz >= sz:
            raise InputError("E304", f"corrupt .vox XYZI: voxel {i} at ({vx},{vy},{vz}) lies "
                             f"outside SIZE {sx}x{sy}x{sz}", path=path,
                             where=f"byte({cstart + 4 + 4 * i})")
        occupancy[z, y, x] = 2 if colour == TEMPORARY_COLOUR else 1
    return voxels_to_parsed(occupancy, path, lambda x, y, z: {"where": f"voxel({x},{y},{z})"})


def _chunk(ident: bytes, content: bytes, children: bytes = b"") -> bytes:
    return ident + struct.pack("<ii", len(content), len(children)) + content + children


def palette() -> bytes:
    """An RGBA chunk body: grey permanent blocks, orange temporary ones."""
    colours = [(200, 200, 200, 255)] * 256
    colours[TEMPORARY_COLOUR - 1] = (255, 140, 0, 255)
    return b"".join(struct.pack("<4B", *c) for c in colours)


def write(structure: Structure) -> bytes:
    """Version 150: SIZE, XYZI, RGBA. Keeps heights and temporary blocks only."""
    occ = heights_to_voxels(structure.heights, structure.temporary)
    sz, sy, sx = occ.shape
    if max(sx, sy, sz) > 256:
        raise InputError("E006", f".vox coordinates are bytes: {sx}x{sy}x{sz} is larger than 256")
    zs, ys, xs = np.nonzero(occ)
    body = bytearray(struct.pack("<i", len(xs)))
    for x, y, z in zip(xs.tolist(), ys.tolist(), zs.tolist(), strict=True):
        colour = TEMPORARY_COLOUR if occ[z, y, x] == 2 else PERMANENT_COLOUR
        body += struct.pack("<4B", x, sy - 1 - y, z, colour)
    children = (_chunk(b"SIZE", struct.pack("<3i", sx, sy, max(sz, 1)))
                + _chunk(b"XYZI", bytes(body)) + _chunk(b"RGBA", palette()))
    return MAGIC + struct.pack("<i", 150) + _chunk(b"MAIN", b"", children)
