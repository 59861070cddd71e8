"""binvox (``.binvox``): the run-length voxel format of the binvox voxeliser; read and write.

A text header (grammar in ``grammars/binvox.ebnf``), then binary (value, count) byte pairs::

    #binvox 1
    dim 32 32 32
    translate -0.5 -0.5 -0.5
    scale 1.0
    data

``dim`` gives the grid's sides along the model's x, y and z; the voxels are stored with x
slowest, then z, then y fastest (the binvox order). Voxel ``(i, j, k)`` spans the model box of
side ``scale / max(dim)`` whose corner is ``translate + (i, j, k) * scale / max(dim)``: errors
quote that model point. binvox models are y up (the convention of the OBJ files it voxelises);
``--up`` changes it, with the axes mapped as for meshes. Reading lowers the lowest voxel to the
ground and crops the grid to the blocks (binvox grids are cubes, padded with empty space).

binvox holds filled voxels only: the writer refuses structures with temporary blocks (E006).
It writes a cube of side max(width, depth, height), translate 0, scale = that side (one model
unit per block), y up.
"""

from __future__ import annotations

import math
import re
from typing import Any

import numpy as np
import numpy.typing as npt

from termesc.errors import InputError
from termesc.formats._common import Parsed, heights_to_voxels, voxels_to_parsed
from termesc.formats.options import DEFAULTS, ReadOptions
from termesc.formats.voxels import FRAMES, check_grid, settle
from termesc.structure import Structure

NAME = "binvox"
EXTENSIONS = (".binvox",)
OPTIONS = frozenset({"up", "overhangs"})
MAGIC = b"#binvox"
#: The header ends within this many bytes, or it is malformed.
MAX_HEADER = 1024
NUMBER = r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?"
LINES = {
    "dim": re.compile(r"dim +(\d+) +(\d+) +(\d+)"),
    "translate": re.compile(rf"translate +({NUMBER}) +({NUMBER}) +({NUMBER})"),
    "scale": re.compile(rf"scale +({NUMBER})"),
}


def sniff(data: bytes) -> bool:
    return data.startswith(MAGIC)


def _header(data: bytes, path: str) -> tuple[dict[str, tuple[float, ...]], int]:
    """The header's fields and the offset of the first data byte (E321 with line:col)."""
    end = data.find(b"data\n", 0, MAX_HEADER)
    if end < 0:
        if data.find(b"data\r\n", 0, MAX_HEADER) >= 0:
            raise InputError("E321", "binvox header lines must end with a line feed (LF), "
                                     "not CR LF", path=path, line=1, col=1)
        line = data[:MAX_HEADER].count(b"\n") + 1
        raise InputError("E321", "binvox header has no 'data' line within its first "
                                 f"{MAX_HEADER} bytes", path=path, line=line, col=1)
    try:
        lines = data[:end].decode("ascii").split("\n")
    except UnicodeDecodeError as exc:
        raise InputError("E321", "binvox header is not ASCII text", path=path,
                         line=data[:exc.start].count(b"\n") + 1) from exc
    if not re.fullmatch(r"#binvox +\d+ *", lines[0]):
        raise InputError("E321", f"first line must be '#binvox 1', not {lines[0][:40]!r}",
                         path=path, line=1, col=1)
    version = int(lines[0].split()[1])
    if version != 1:
        raise InputError("E321", f"binvox version {version}: termesc reads version 1",
                         path=path, line=1, col=lines[0].index(str(version)) + 1)
    fields: dict[str, tuple[float, ...]] = {}
    for number, text in enumerate(lines[1:-1], start=2):
        stripped = text.strip()
        if not stripped:
            continue
        word = stripped.split()[0]
        pattern = LINES.get(word)
        match = pattern.fullmatch(stripped) if pattern else None
        if match is None:
            expected = ("'dim D W H', 'translate X Y Z' or 'scale S'" if pattern is None
                        else f"'{word}' with {3 if word != 'scale' else 1} number(s)")
            raise InputError("E321", f"bad header line {stripped[:40]!r}: expected {expected}",
                             path=path, line=number, col=text.index(word) + 1)
        if word in fields:
            raise InputError("E321", f"'{word}' given twice", path=path, line=number, col=1)
        fields[word] = tuple(float(g) for g in match.groups())
    if "dim" not in fields:
        raise InputError("E321", "binvox header has no 'dim' line", path=path,
                         line=len(lines), col=1)
    return fields, end + len(b"data\n")


def read(data: bytes, path: str, options: ReadOptions = DEFAULTS) -> Parsed:
    fields, start = _header(data, path)
    sides = tuple(int(v) for v in fields["dim"])
    if min(sides) < 1:
        raise InputError("E321", f"dim {' '.join(map(str, sides))}: every side must be at "
                                 "least 1", path=path, line=2, col=1)
    check_grid((sides[0], sides[1], sides[2]), path, "the binvox grid")
    need = math.prod(sides)
    body = np.frombuffer(data, dtype=np.uint8, offset=start)
    if body.size % 2:
        raise InputError("E303", "truncated binvox data: a (value, count) pair is cut off",
                         path=path, where=f"byte({len(data)})")
    values, counts = body[0::2], body[1::2]
    bad = np.flatnonzero(values > 1)
    if bad.size:
        at = start + 2 * int(bad[0])
        raise InputError("E322", f"voxel value {int(values[bad[0]])} at byte {at}: binvox "
                                 "values are 0 (empty) or 1 (filled)", path=path,
                         where=f"byte({at})")
    total = int(counts.sum(dtype=np.int64))
    if total < need:
        raise InputError("E303", f"truncated binvox data: the runs cover {total} voxel(s), "
                                 f"dim needs {need}", path=path, where=f"byte({len(data)})")
    if total > need:
        over = int(np.searchsorted(np.cumsum(counts, dtype=np.int64), need, side="right"))
        raise InputError("E322", f"the runs cover {total} voxel(s), more than the {need} of "
                                 f"dim {' '.join(map(str, sides))}", path=path,
                         where=f"byte({start + 2 * over})")
    # stored x slowest, then z, then y: reshape as [x][z][y], then make it [x][y][z]
    stored = np.repeat(values.astype(bool), counts).reshape(sides[0], sides[2], sides[1])
    model = stored.transpose(0, 2, 1)
    up = options.up or "y"
    occupancy = orient(model, up)
    scale = fields.get("scale", (1.0,))[0]
    translate = fields.get("translate", (0.0, 0.0, 0.0))
    side = scale / max(sides)

    def where(x: int, y: int, z: int) -> str:
        return f"voxel({x},{y},{z})"

    def describe(x: int, y: int, z: int) -> str:
        index = model_index((x, y, z), occupancy.shape, up)
        corner = [t + i * side for t, i in zip(translate, index, strict=True)]
        return "model point (" + ", ".join(f"{c:.4g}" for c in corner) + ")"

    grid, facts = settle(occupancy.astype(np.int8), options.overhang_policy, path, where,
                         describe=describe, crop=True, empty_message="no voxel is filled")
    parsed = voxels_to_parsed(grid, path, lambda x, y, z: {"where": where(x, y, z)})
    reading: dict[str, Any] = {"dim": list(sides), "translate": list(translate),
                               "scale": scale, "voxel_side": side,
                               "up": up if options.up else "y (default for binvox)",
                               "filled_in_file": int(model.sum()), **facts}
    return Parsed(parsed.heights, reading=reading)


def orient(model: npt.NDArray[np.bool_], up: str) -> npt.NDArray[np.bool_]:
    """A model grid ``[x][y][z]`` as our occupancy ``[z][y][x]`` (rows running south)."""
    (ax, _), (an, sn), (au, _) = FRAMES[up]
    grid = model.transpose(au, an, ax)
    # our rows run against north; a negative sign already turns the axis around
    return np.ascontiguousarray(grid[:, ::-1, :] if sn > 0 else grid)


def model_index(voxel: tuple[int, int, int], shape: tuple[int, ...], up: str
                ) -> tuple[int, int, int]:
    """The model ``(i, j, k)`` of our voxel ``(x, y, z)`` in an oriented grid of ``shape``."""
    (ax, _), (an, sn), (au, _) = FRAMES[up]
    x, y, z = voxel
    index = [0, 0, 0]
    index[ax], index[au] = x, z
    index[an] = shape[1] - 1 - y if sn > 0 else y
    return index[0], index[1], index[2]


def write(structure: Structure) -> bytes:
    if structure.temporary_count:
        raise InputError("E006", f"binvox holds filled voxels only: this structure has "
                                 f"{structure.temporary_count} temporary block(s); write it "
                                 "as schem, vox, npy or a text format")
    occ = heights_to_voxels(structure.heights, None) > 0  # [z][y][x]
    side = max(occ.shape)
    cube = np.zeros((side, side, side), dtype=bool)  # model [x][y][z], y up, z = our rows
    cube[:occ.shape[2], :occ.shape[0], :occ.shape[1]] = occ.transpose(2, 0, 1)
    flat = cube.transpose(0, 2, 1).ravel()  # stored order: x, z, y
    header = f"#binvox 1\ndim {side} {side} {side}\ntranslate 0 0 0\nscale {side}\ndata\n"
    return header.encode("ascii") + _runs(flat)


def _runs(flat: npt.NDArray[np.bool_]) -> bytes:
    """Run-length (value, count) pairs, counts at most 255."""
    change = np.flatnonzero(np.r_[True, flat[1:] != flat[:-1]])
    lengths = np.diff(np.r_[change, flat.size])
    pieces = -(-lengths // 255)  # runs longer than 255 split into several
    values = np.repeat(flat[change].astype(np.uint8), pieces)
    counts = np.full(int(pieces.sum()), 255, dtype=np.int64)
    ends = np.cumsum(pieces) - 1
    counts[ends] = lengths - 255 * (pieces - 1)
    out = np.empty(2 * counts.size, dtype=np.uint8)
    out[0::2], out[1::2] = values, counts
    return out.tobytes()
