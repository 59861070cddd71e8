"""Grayscale PNG height maps: one grey level is one block (black, 0, is empty).

Accepted modes: ``1``, ``L`` (8 bit), ``I;16``/``I;16B`` and ``I`` (16/32 bit integers).
``LA``, ``RGB``, ``RGBA`` and palette images are accepted only when every pixel is grey
(all colour channels equal) and fully opaque; otherwise E306 names the first coloured pixel.
Pixel row 0 (the top of the picture) is ``y = 0``. PNG is read only (no writer).
"""

from __future__ import annotations

import io
import warnings
import zlib
from typing import TYPE_CHECKING, Any

import numpy as np

from termesc.errors import InputError
from termesc.formats._common import MAX_HEIGHT, MAX_SIDE, Parsed

if TYPE_CHECKING:
    from PIL import Image

NAME = "png"
EXTENSIONS = (".png",)
MAGIC = b"\x89PNG\r\n\x1a\n"
GREY_MODES = ("1", "L", "I;16", "I;16B", "I;16L", "I")


def sniff(data: bytes) -> bool:
    return data.startswith(MAGIC)


def read(data: bytes, path: str) -> Parsed:
    from PIL import Image, UnidentifiedImageError  # only PNG files need Pillow

    if not data.startswith(MAGIC):
        raise InputError("E304", "corrupt PNG: the file does not start with the PNG signature",
                         path=path, where="byte(0)")
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            image = Image.open(io.BytesIO(data))
            width, height = image.size
            if max(width, height) > MAX_SIDE:
                raise InputError("E107", f"a {width}x{height} image is larger than {MAX_SIDE} "
                                 "on a side", path=path, where="byte(16)")
            image.load()
    except UnidentifiedImageError as exc:
        if b"IEND" not in data and b"IHDR".startswith(data[12:16]):
            # Cut off inside the header chunks: Pillow only says it cannot identify it.
            raise InputError("E303", f"truncated PNG: the file ends at byte {len(data)}, "
                             "before its image data", path=path,
                             where=f"byte({len(data)})") from exc
        raise _chunk_error(data, path) or InputError(
            "E304", "corrupt PNG: Pillow cannot identify it", path=path,
            where="byte(0)") from exc
    except (OSError, SyntaxError, ValueError, Image.DecompressionBombError) as exc:
        text = str(exc)
        code = "E303" if "truncat" in text.lower() or "EOF" in text else "E304"
        kind = "truncated" if code == "E303" else "corrupt"
        if code == "E304":
            raise _chunk_error(data, path) or InputError(
                code, f"corrupt PNG: {text}", path=path, where="byte(8)") from exc
        raise InputError(code, f"{kind} PNG: {text}", path=path,
                         where=f"byte({len(data)})") from exc
    if image.mode in GREY_MODES:
        array: np.ndarray[Any, Any] = np.asarray(image).astype(np.int64)
    else:
        array = _grey_from_colour(image, path)
    high = np.argwhere(array > MAX_HEIGHT)
    if len(high):
        y, x = (int(v) for v in high[0])
        raise InputError("E107", f"grey level {int(array[y, x])} at (x={x}, y={y}) is above "
                         f"the height limit of {MAX_HEIGHT}", path=path, where=f"cell({x},{y})")
    negative = np.argwhere(array < 0)
    if len(negative):
        y, x = (int(v) for v in negative[0])
        raise InputError("E103", f"negative grey level at (x={x}, y={y})", path=path,
                         where=f"cell({x},{y})")
    return Parsed(np.ascontiguousarray(array))


def _chunk_error(data: bytes, path: str) -> InputError | None:
    """The first chunk that is cut short or fails its checksum, placed at its byte; None when
    every chunk is whole (the fault is inside the image data)."""
    offset = len(MAGIC)
    while offset + 8 <= len(data):
        length = int.from_bytes(data[offset:offset + 4], "big")
        kind = data[offset + 4:offset + 8]
        end = offset + 12 + length
        if not kind.isalpha():
            return InputError("E304", f"corrupt PNG: the chunk at byte {offset} has no valid "
                              "type", path=path, where=f"byte({offset})")
        name = kind.decode("ascii")
        if end > len(data):
            return InputError("E303", f"truncated PNG: chunk {name} at byte {offset} needs "
                              f"{length} bytes, the file ends first", path=path,
                              where=f"byte({offset})")
        crc = int.from_bytes(data[end - 4:end], "big")
        if zlib.crc32(data[offset + 4:end - 4]) != crc:
            return InputError("E304", f"corrupt PNG: chunk {name} at byte {offset} fails its "
                              "checksum", path=path, where=f"byte({offset})")
        if kind == b"IEND":
            return None
        offset = end
    return None


def _grey_from_colour(image: Image.Image, path: str) -> np.ndarray[Any, Any]:
    mode = image.mode
    rgba = np.asarray(image.convert("RGBA")).astype(np.int64)
    alpha_bad = rgba[:, :, 3] != 255
    colour_bad = (rgba[:, :, 0] != rgba[:, :, 1]) | (rgba[:, :, 1] != rgba[:, :, 2])
    for bad, why in ((colour_bad, "is coloured"), (alpha_bad, "is not fully opaque")):
        where = np.argwhere(bad)
        if len(where):
            y, x = (int(v) for v in where[0])
            r, g, b, a = (int(v) for v in rgba[y, x])
            raise InputError(
                "E306",
                f"{mode} image: pixel (x={x}, y={y}) {why} (RGBA {r},{g},{b},{a}); height "
                "maps must be grayscale (save as 8- or 16-bit grey)",
                path=path, where=f"cell({x},{y})",
            )
    return rgba[:, :, 0]
