"""What to draw from a file: a structpath JSON document, or a structure in any readable format.

A ``.json`` file whose ``"format"`` is ``"termesc.structpath"`` is a structpath, read (and
checked against its schema) by the verifier's reader; anything else goes to the structure
readers of :mod:`termesc.formats`.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from termesc.errors import InputError
from termesc.structure import Structure

STRUCTPATH_FORMAT = "termesc.structpath"


def is_structpath_file(path: str | Path) -> bool:
    """Whether ``path`` is a JSON file that says it is a structpath."""
    p = Path(path)
    if p.suffix.lower() != ".json":
        return False
    try:
        data = p.read_bytes()
    except OSError:
        return False  # the reader reports the problem
    if STRUCTPATH_FORMAT.encode() not in data[:4096]:
        return False
    try:
        doc = json.loads(data)
    except ValueError:
        return True  # it names the format: the structpath reader reports the syntax error
    return isinstance(doc, dict) and doc.get("format") == STRUCTPATH_FORMAT


def read_picture_source(path: str | Path) -> Structure | dict[str, Any]:
    """A structpath document or a structure read from ``path`` (InputError when unreadable)."""
    name = str(path)
    p = Path(path)
    if not p.exists():
        raise InputError("E001", "file not found", path=name)
    if p.is_dir():
        raise InputError("E002", "is a directory, not a file", path=name)
    if not p.is_file():
        # a named pipe would wait for a writer forever
        raise InputError("E002", "not a regular file (a pipe, socket or device)", path=name)
    if is_structpath_file(p):
        from termesc.verify import load_document

        return load_document(name)
    from termesc.formats import load

    return load(name)


def picture_source_from_bytes(data: bytes, name: str,
                              format: str | None = None) -> Structure | dict[str, Any]:
    """A structpath document or a structure read from ``data`` (a file's, or standard
    input's); ``name`` places errors. JSON that says it is a structpath is read as one."""
    head = data[:4096]
    looks_like_json = data.lstrip(b"\xef\xbb\xbf \t\r\n")[:1] == b"{"
    if format is None and STRUCTPATH_FORMAT.encode() in head and looks_like_json:
        from termesc.verify import read_document

        try:
            doc = json.loads(data.decode("utf-8-sig"))
        except ValueError:
            doc = {"format": STRUCTPATH_FORMAT}  # it names the format: the reader reports it
        if isinstance(doc, dict) and doc.get("format") == STRUCTPATH_FORMAT:
            return read_document(data, name)
    from termesc.formats import load_bytes

    return load_bytes(data, name, format)
