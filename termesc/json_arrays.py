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


def _words(text: bytes, size: int) -> npt.NDArray[np.uint8]:
    """``text`` padded with zero bytes (dropped later) to a whole number of ``size``-byte words."""
    padded = np.zeros(-(-len(text) // size) * size, dtype=np.uint8)
    padded[:len(text)] = np.frombuffer(text, dtype=np.uint8)
    return padded


def array_text(values: npt.ArrayLike, indent: str) -> str:
    """``values`` (shape (N, ...)) as a JSON array: one item per line at ``indent`` plus two
    spaces, each item a nested list on its line (``[[x, y], [x, y]]``), the closing bracket at
    ``indent``; ``[]`` when N is 0."""
    return b"".join(array_pieces(values, indent)).decode("ascii")


def array_pieces(values: npt.ArrayLike, indent: str) -> list[bytes | memoryview]:
    """The ASCII bytes of :func:`array_text` in pieces, to be joined once with the rest of a
    document (a 60 MB array is then copied once, not once per concatenation)."""
    arr = np.asarray(values)
    if arr.shape[0] == 0:
        return [b"[]"]
    rows = arr.reshape(arr.shape[0], -1)
    inner = indent + "  "
    if (rows.size == 0 or rows.dtype.kind not in "iu" or int(rows.min()) < 0
            or int(rows.max()) > TABLE_MAX):
        items = [json.dumps(item) for item in arr.tolist()]
        return [("[\n" + ",\n".join(inner + item for item in items) + "\n" + indent
                 + "]").encode("ascii")]
    seps = _separators(tuple(arr.shape[1:]))
    seps[0] = inner + seps[0]
    seps[-1] = seps[-1] + ",\n"
    line = _Line(seps, len(str(int(rows.max()))))
    parts: list[bytes | memoryview] = [b"[\n"]
    parts += [line.bytes(rows[start:start + CHUNK_ROWS])
              for start in range(0, rows.shape[0], CHUNK_ROWS)]
    parts[-1] = parts[-1][:-2]  # no comma after the last item (a view: no copy)
    parts.append(("\n" + indent + "]").encode("ascii"))
    return parts


class _Line:
    """One item's line as a row of machine words: the separators (padded with zero bytes to
    whole words) stay the same on every line, each number is one word looked up in a table of
    digits. Zero bytes are squeezed out at the end."""

    def __init__(self, seps: list[str], width: int) -> None:
        self.size = 4 if width <= 4 else 8
        kind = np.uint32 if self.size == 4 else np.uint64
        table = np.zeros((10 ** width, self.size), dtype=np.uint8)
        table[:, self.size - width:] = _digit_table(width)
        self.table = table.view(kind).ravel()
        template: list[npt.NDArray[np.uint8]] = []
        self.number_columns: list[int] = []
        column = 0
        for k, sep in enumerate(seps):
            words = _words(sep.encode("ascii"), self.size)
            template.append(words)
            column += words.size // self.size
            if k < len(seps) - 1:
                template.append(np.zeros(self.size, dtype=np.uint8))
                self.number_columns.append(column)
                column += 1
        self.template = np.concatenate(template).view(kind)

    def bytes(self, rows: npt.NDArray[np.integer]) -> memoryview:
        matrix = np.tile(self.template, (rows.shape[0], 1))
        matrix[:, self.number_columns] = self.table[rows]
        flat = matrix.view(np.uint8).ravel()
        return memoryview(flat[flat != 0])
