"""NumPy ``.npy`` arrays, read with ``allow_pickle=False`` semantics (object arrays refused).

- 2-D integers (or booleans): ``heights[y][x]``, axis 0 = y (rows), axis 1 = x.
- 3-D integers or booleans: occupancy ``[z][y][x]``, z = 0 the ground layer; 0 empty,
  1 a block, 2 a temporary block. Every column solid from the ground up.

The writer keeps heights and temporary blocks (a 3-D array when there are temporary ones);
it drops the name, description and fixed entry, which an array cannot hold.

>>> import io
>>> buf = io.BytesIO(); np.save(buf, np.array([[1, 2]])); read(buf.getvalue(), "a.npy").heights
array([[1, 2]])
"""

from __future__ import annotations

import io
import math
import warnings
from typing import Any

import numpy as np
import numpy.lib.format as npformat

from termesc.errors import InputError
from termesc.formats._common import (
    MAX_HEIGHT,
    Parsed,
    check_side,
    heights_to_voxels,
    voxels_to_parsed,
)
from termesc.structure import Structure

NAME = "npy"
EXTENSIONS = (".npy",)
MAGIC = b"\x93NUMPY"


def sniff(data: bytes) -> bool:
    return data.startswith(MAGIC)


def _header(data: bytes, path: str) -> tuple[tuple[int, ...], bool, np.dtype[Any], int]:
    buf = io.BytesIO(data)
    if len(data) < 10:
        raise InputError("E303", f"truncated .npy file: {len(data)} bytes, no header",
                         path=path, where=f"byte({len(data)})")
    major = data[6]
    if major == 1:
        header_end = 10 + int.from_bytes(data[8:10], "little")
    elif major in (2, 3) and len(data) >= 12:
        header_end = 12 + int.from_bytes(data[8:12], "little")
    else:
        raise InputError("E304", f"corrupt .npy header: unknown version {major}", path=path,
                         where="byte(6)")
    if header_end > len(data):
        raise InputError("E303", f"truncated .npy header: it ends at byte {header_end}, the "
                         f"file at byte {len(data)}", path=path, where=f"byte({len(data)})")
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # numpy's note about Python 2 headers
            version = npformat.read_magic(buf)
            if version == (1, 0):
                shape, fortran, dtype = npformat.read_array_header_1_0(buf)
            else:
                shape, fortran, dtype = npformat.read_array_header_2_0(buf)
    except Exception as exc:  # any failure to parse untrusted header text means corrupt
        raise InputError("E304", f"corrupt .npy header: {exc}", path=path,
                         where="byte(0)") from exc
    return shape, fortran, dtype, buf.tell()


def read(data: bytes, path: str) -> Parsed:
    shape, fortran, dtype, offset = _header(data, path)
    if dtype.hasobject or dtype.fields is not None:
        raise InputError("E305", f"unsupported .npy data type {dtype}: need plain integers "
                         "or booleans (pickled objects are never loaded)", path=path,
                         where="byte(0)")
    if dtype.kind not in "biu":
        # numpy makes float arrays by default (np.zeros, np.ones): say how to save integers.
        raise InputError("E305", f"unsupported .npy data type {dtype}: heights are integers "
                         "(save the array with .astype(int))", path=path, where="byte(0)")
    negative = [n for n in shape if n < 0]
    if negative:
        at = data.find(b"shape", 0, offset)
        raise InputError("E304", f"corrupt .npy header: shape {shape} has a negative "
                         f"dimension ({negative[0]})", path=path,
                         where=f"byte({at if at >= 0 else 10})")
    if 0 in shape and len(shape) in (2, 3):
        at = data.find(b"shape", 0, offset)
        raise InputError("E201", f"empty structure: the array of shape {shape} has no cells",
                         path=path, where=f"byte({at if at >= 0 else 10})")
    if len(shape) not in (2, 3):
        raise InputError("E305", f"unsupported array shape {shape}: need 2-D heights[y][x] "
                         "or 3-D occupancy[z][y][x]", path=path, where="byte(0)")
    check_side(shape, path, where="byte(0)")
    count = math.prod(shape)  # Python integers: a corrupt shape cannot overflow
    need = count * dtype.itemsize
    if len(data) - offset < need:
        raise InputError(
            "E303",
            f"truncated .npy data: {len(data) - offset} bytes after the header, "
            f"{need} needed for shape {shape}",
            path=path, where=f"byte({len(data)})",
        )
    flat = np.frombuffer(data, dtype=dtype, count=count, offset=offset)
    # Checks run on the file's own type: a uint64 above 2**63 would turn negative as int64.
    array = flat.reshape(shape, order="F" if fortran else "C")
    if len(shape) == 2:
        return _heights(array, path)
    bad = np.argwhere((array < 0) | (array > 2))
    if len(bad):
        z, y, x = (int(v) for v in bad[0])
        raise InputError("E305", f"occupancy value {int(array[z, y, x])} at voxel "
                         f"(x={x}, y={y}, z={z}): use 0 empty, 1 block, 2 temporary block",
                         path=path, where=f"voxel({x},{y},{z})")
    return voxels_to_parsed(array.astype(np.int64), path,
                            lambda x, y, z: {"where": f"voxel({x},{y},{z})"})


def _heights(array: np.ndarray[Any, Any], path: str) -> Parsed:
    negative = np.argwhere(array < 0)
    if len(negative):
        y, x = (int(v) for v in negative[0])
        raise InputError("E103", f"negative height {int(array[y, x])} at (x={x}, y={y})",
                         path=path, where=f"cell({x},{y})")
    high = np.argwhere(array > MAX_HEIGHT)
    if len(high):
        y, x = (int(v) for v in high[0])
        raise InputError("E107", f"height {int(array[y, x])} at (x={x}, y={y}) is above "
                         f"the limit of {MAX_HEIGHT}", path=path, where=f"cell({x},{y})")
    return Parsed(np.ascontiguousarray(array, dtype=np.int64))


def write(structure: Structure) -> bytes:
    if structure.temporary is None:
        array: np.ndarray[Any, Any] = structure.heights.astype(np.int64)
    else:
        array = heights_to_voxels(structure.heights, structure.temporary)
    buf = io.BytesIO()
    np.save(buf, array, allow_pickle=False)
    return buf.getvalue()
