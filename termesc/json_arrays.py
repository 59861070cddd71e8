"""JSON text for big integer arrays, one item to a line, assembled with numpy.

Formatting a million edges one f-string at a time costs seconds; here every item of an array
of shape (N, ...) becomes one line of a byte matrix (separators broadcast, digits looked up in
a table, unused digit places left as zero bytes and squeezed out at the end), a few passes over
memory per chunk of rows. Negative numbers, which no structpath holds, take a plain path.

>>> import numpy as np
>>> print(array_text(np.array([[[0, 0], [1, 0]], [[1, 0], [12, 345]]]), "  "))
[
    [[0, 0], [1, 0]],
    [[1, 0], [12, 345]]
  ]
>>> array_text(np.zeros((0, 2), dtype=int), "")
'[]'
"""

from __future__ import annotations

import json
from functools import lru_cache

import numpy as np
import numpy.typing as npt

#: Rows formatted per pass (bounds the byte matrices to a few tens of MB).
CHUNK_ROWS = 1 << 18
#: Numbers up to this are looked up in a digit table; larger ones take the plain path.
TABLE_MAX = 99_999


def _separators(shape: tuple[int, ...]) -> list[str]:
    """The text around and between the numbers of one item of ``shape`` (count + 1 strings)."""
    if not shape:
        return ["", ""]
    inner = _separators(shape[1:])
    out = ["[" + inner[0]]
    for k in range(shape[0]):
        out.extend(inner[1:-1])
        out.append(inner[-1] + (", " + inner[0] if k < shape[0] - 1 else "]"))
    return out


@lru_cache(maxsize=8)
def _digit_table(width: int) -> npt.NDArray[np.uint8]:
    """Row v: the decimal digits of v right-aligned in ``width`` bytes, zero bytes before."""
    count = 10 ** width
    values = np.arange(count, dtype=np.int64)
    table = np.zeros((count, width), dtype=np.uint8)
    for place in range(width):
        power = 10 ** (width - 1 - place)
        shown = (values >= power) | (place == width - 1)
        table[:, place] = np.where(shown, 48 + (values // power) % 10, 0)
    return table


def array_text(values: npt.ArrayLike, indent: str) -> str:
    """``values`` (shape (N, ...)) as a JSON array: one item per line at ``indent`` plus two
    spaces, each item a nested list on its line (``[[x, y], [x, y]]``), the closing bracket at
    ``indent``; ``[]`` when N is 0."""
    arr = np.asarray(values)
    if arr.shape[0] == 0:
        return "[]"
    rows = arr.reshape(arr.shape[0], -1)
    inner = indent + "  "
    if (rows.size == 0 or rows.dtype.kind not in "iu" or int(rows.min()) < 0
            or int(rows.max()) > TABLE_MAX):
        items = [json.dumps(item) for item in arr.tolist()]
        return "[\n" + ",\n".join(inner + item for item in items) + "\n" + indent + "]"
    width = len(str(int(rows.max())))
    seps = _separators(tuple(arr.shape[1:]))
    seps[0] = inner + seps[0]
    seps[-1] = seps[-1] + ",\n"
    table = _digit_table(width)
    parts = [_chunk_bytes(rows[start:start + CHUNK_ROWS], seps, table, width)
             for start in range(0, rows.shape[0], CHUNK_ROWS)]
    body = b"".join(parts)[:-2]  # no comma after the last item
    return "[\n" + body.decode("ascii") + "\n" + indent + "]"


def _chunk_bytes(rows: npt.NDArray[np.integer], seps: list[str],
                 table: npt.NDArray[np.uint8], width: int) -> bytes:
    count, numbers = rows.shape
    line = sum(map(len, seps)) + numbers * width
    matrix = np.empty((count, line), dtype=np.uint8)
    col = 0
    for k in range(numbers + 1):
        sep = seps[k].encode("ascii")
        if sep:
            matrix[:, col:col + len(sep)] = np.frombuffer(sep, dtype=np.uint8)
            col += len(sep)
        if k < numbers:
            matrix[:, col:col + width] = table[rows[:, k]]
            col += width
    flat = matrix.ravel()
    packed: bytes = flat[flat != 0].tobytes()
    return packed
