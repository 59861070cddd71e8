"""NBT written and read byte by byte (gzip + struct), independent of the nbtlib termesc uses.

Tests build Minecraft files with these helpers, so a mistake shared by termesc and nbtlib cannot
hide, and decode what termesc writes with :func:`decode`.
"""

from __future__ import annotations

import gzip
import struct
from typing import Any

END, BYTE, SHORT, INT, LONG, FLOAT, DOUBLE = 0, 1, 2, 3, 4, 5, 6
BYTE_ARRAY, STRING, LIST, COMPOUND, INT_ARRAY, LONG_ARRAY = 7, 8, 9, 10, 11, 12


def text(value: str) -> bytes:
    data = value.encode("utf-8")
    return struct.pack(">H", len(data)) + data


def entry(tag: int, name: str, payload: bytes) -> bytes:
    """A named tag inside a compound."""
    return bytes([tag]) + text(name) + payload


def compound(*entries: bytes) -> bytes:
    return b"".join(entries) + b"\x00"


def short(v: int) -> bytes:
    return struct.pack(">h", v)


def int_(v: int) -> bytes:
    return struct.pack(">i", v)


def byte_array(values: bytes | list[int], declared: int | None = None) -> bytes:
    data = bytes(v & 0xFF for v in values)
    return int_(len(data) if declared is None else declared) + data


def int_array(values: list[int]) -> bytes:
    return int_(len(values)) + b"".join(int_(v) for v in values)


def long_array(values: list[int]) -> bytes:
    return int_(len(values)) + b"".join(struct.pack(">q", v) for v in values)


def list_of(tag: int, payloads: list[bytes], declared: int | None = None) -> bytes:
    return bytes([tag]) + int_(len(payloads) if declared is None else declared) + b"".join(
        payloads)


def root(payload: bytes, name: str = "") -> bytes:
    """Uncompressed NBT: a root compound named ``name`` holding ``payload`` (a compound body)."""
    return bytes([COMPOUND]) + text(name) + payload


def gz(raw: bytes) -> bytes:
    return gzip.compress(raw, mtime=0)


def varints(values: list[int]) -> bytes:
    out = bytearray()
    for v in values:
        while True:
            low = v & 0x7F
            v >>= 7
            if v:
                out.append(low | 0x80)
            else:
                out.append(low)
                break
    return bytes(out)


def pack_longs(values: list[int], bits: int) -> list[int]:
    """Litematica's packing: entry i in bits [i*bits, (i+1)*bits), spanning longs, signed."""
    total = 0
    for i, v in enumerate(values):
        total |= v << (i * bits)
    count = -(-len(values) * bits // 64)
    words = [(total >> (64 * i)) & (2 ** 64 - 1) for i in range(count)]
    return [w - 2 ** 64 if w >= 2 ** 63 else w for w in words]


# -- decoding, for what termesc writes ------------------------------------------------------------
def decode(data: bytes) -> tuple[str, dict[str, Any]]:
    """``(root name, root compound)`` of gzip or plain NBT, as Python values."""
    if data[:2] == b"\x1f\x8b":
        data = gzip.decompress(data)
    assert data[0] == COMPOUND
    name, at = _text(data, 1)
    value, _ = _payload(data, at, COMPOUND)
    return name, value


def _text(data: bytes, at: int) -> tuple[str, int]:
    (n,) = struct.unpack_from(">H", data, at)
    return data[at + 2:at + 2 + n].decode("utf-8"), at + 2 + n


def _payload(data: bytes, at: int, tag: int) -> tuple[Any, int]:
    fixed = {BYTE: ">b", SHORT: ">h", INT: ">i", LONG: ">q", FLOAT: ">f", DOUBLE: ">d"}
    if tag in fixed:
        (v,) = struct.unpack_from(fixed[tag], data, at)
        return v, at + struct.calcsize(fixed[tag])
    if tag in (BYTE_ARRAY, INT_ARRAY, LONG_ARRAY):
        (n,) = struct.unpack_from(">i", data, at)
        size = {BYTE_ARRAY: "b", INT_ARRAY: "i", LONG_ARRAY: "q"}[tag]
        values = list(struct.unpack_from(f">{n}{size}", data, at + 4))
        return values, at + 4 + n * struct.calcsize(size)
    if tag == STRING:
        return _text(data, at)
    if tag == LIST:
        element = data[at]
        (n,) = struct.unpack_from(">i", data, at + 1)
        at += 5
        items = []
        for _ in range(n):
            item, at = _payload(data, at, element)
            items.append(item)
        return items, at
    assert tag == COMPOUND
    out: dict[str, Any] = {}
    while data[at] != END:
        inner = data[at]
        name, at = _text(data, at + 1)
        out[name], at = _payload(data, at, inner)
    return out, at + 1
