"""Reading structpath files: JSON, the schema of ``grammars/structpath.schema.json``, the fit.

The verifier reads structpaths with this parser of its own and never with the compiler's code;
the schema check is :mod:`termesc.verify.schema`. A document is what ``json.load`` gives, or
the compiler's document before it is written, whose big arrays (heights, edges, path, exits)
are numpy integer arrays: the same values the writer writes, without the text round trip.

>>> doc = {"format": "termesc.structpath", "format_version": "1.0",
...        "structure": {"name": "line", "width": 2, "depth": 1, "heights": [[1, 1]]},
...        "kind": "path", "entry": [0, 0], "exits": [[1, 0]],
...        "edges": [[[0, 0], [1, 0]]], "path": [[0, 0], [1, 0]]}
>>> parsed = parse_document(doc)
>>> parsed.successors[(0, 0)], parsed.exits
(((1, 0),), ((1, 0),))
"""

from __future__ import annotations

import json
import re
from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import cached_property
from itertools import chain
from pathlib import Path
from typing import TYPE_CHECKING, Any, TypeVar

import numpy as np
import numpy.typing as npt

from termesc import jsontext
from termesc.collector import gc_paused
from termesc.errors import InputError, Location, TermescError, excerpt
from termesc.fileio import read_bounded
from termesc.structure import Site, Structure
from termesc.verify.schema import (
    FULL_SCHEMA_MAX_ITEMS,
    MAX_COORDINATE,
    MAX_HEIGHT,
    SCHEMA_PATH,
    locate,
    schema,
    schema_error,
    validate_schema,
)
from termesc.wording import is_digits, site_text

__all__ = ["FULL_SCHEMA_MAX_ITEMS", "MAX_COORDINATE", "MAX_HEIGHT", "SCHEMA_PATH",
           "ParsedStructpath", "document_for", "load_document", "locate",
           "parse_document", "placed_in_file", "schema", "validate_schema"]
#: How far the probabilities out of one split may sum away from 1 (they are written rounded).
PROBABILITY_SUM_TOLERANCE = 1e-6

if TYPE_CHECKING:
    from termesc.verify.removal import RemovalPlan

IdArray = npt.NDArray[np.int64]
ErrorT = TypeVar("ErrorT", bound=TermescError)


@dataclass(frozen=True, eq=False)
class ParsedStructpath:
    """A structpath read from JSON, checked against the schema and its structure.

    ``edge_ids`` holds the distinct edges as flat cell indices ``y * width + x`` (shape (E, 2));
    ``edges``, ``successors`` and ``predecessors`` are built from it on first use.
    """

    structure: Structure
    kind: str
    entry: Site
    exits: tuple[Site, ...]
    edge_ids: IdArray = field(repr=False)
    #: the ``path`` of kind "path" as flat cell indices, in visiting order
    path_ids: IdArray | None = field(default=None, repr=False)
    #: format 1.1: the chance of each edge, aligned with ``edge_ids``; None: splits uniform
    probabilities: tuple[float, ...] | None = None
    #: format 1.1: how the temporary blocks come down; None: the document describes the build
    removal: RemovalPlan | None = None

    @cached_property
    def path(self) -> tuple[Site, ...] | None:
        """The sites of kind "path" in visiting order; None for a graph."""
        if self.path_ids is None:
            return None
        width = self.structure.width
        return tuple(zip((self.path_ids % width).tolist(), (self.path_ids // width).tolist(),
                         strict=True))

    def site_of(self, index: int) -> Site:
        width = self.structure.width
        return (int(index) % width, int(index) // width)

    @cached_property
    def edges(self) -> tuple[tuple[Site, Site], ...]:
        width = self.structure.width
        pairs = self.edge_ids.tolist()
        return tuple(((a % width, a // width), (b % width, b // width)) for a, b in pairs)

    def _adjacency(self, column: int) -> dict[Site, tuple[Site, ...]]:
        table: dict[Site, list[Site]] = {s: [] for s in self.structure.sites}
        for edge in self.edges:
            table.setdefault(edge[1 - column], []).append(edge[column])
        return {s: tuple(v) for s, v in table.items()}

    @cached_property
    def successors(self) -> dict[Site, tuple[Site, ...]]:
        """Every site (and edge endpoint) to its successors, in edge order."""
        return self._adjacency(1)

    @cached_property
    def predecessors(self) -> dict[Site, tuple[Site, ...]]:
        """Every site (and edge endpoint) to its predecessors, in edge order."""
        return self._adjacency(0)


# -- reading -----------------------------------------------------------------------------------

def load_document(path: str | Path) -> dict[str, Any]:
    """Read a structpath JSON file and check it against the schema.

    Raises InputError E001 (missing), E002 (unreadable), E004 (not UTF-8), E401 (bad JSON, with
    line and column), E402 (schema break, with the JSON pointer and its line).
    """
    name = str(path)
    if not name:  # Path("") is the current folder: "it is a directory" would mislead
        raise InputError("E001", "no structpath file name given (the name is empty)")
    try:
        if not Path(path).is_file() and Path(path).exists() and not Path(path).is_dir():
            # a named pipe would wait for a writer forever
            raise InputError("E002", "not a regular file (a pipe, socket or device)", path=name)
        data = read_bounded(path)
    except FileNotFoundError as exc:
        raise InputError("E001", "structpath file not found", path=name) from exc
    except OSError as exc:
        raise InputError("E002", f"cannot read structpath file: {exc.strerror or exc}",
                         path=name) from exc
    return read_document(data, name)


def read_document(data: bytes, name: str) -> dict[str, Any]:
    """The structpath document in ``data`` (a file's bytes, or standard input's), checked
    against the schema; ``name`` places its errors. Raises as :func:`load_document` does."""
    if data.startswith(b"\xef\xbb\xbf"):  # a byte-order mark, as some editors write: no text
        data = data[3:]
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise InputError("E004", f"not UTF-8 text (byte {exc.start})", path=name) from exc
    with gc_paused():
        try:
            document = jsontext.loads(text, path=name, syntax_code="E401",
                                      object_pairs_hook=_unique_keys)
        except _DuplicateKey as exc:
            line, col = _second_key_place(text, exc.args[0])
            raise InputError("E401", f"not valid JSON: key {excerpt(exc.args[0])} is written twice",
                             path=name, line=line, col=col) from None
        except json.JSONDecodeError as exc:
            hint = ""
            if not text.lstrip().startswith("{"):  # so it cannot be a structpath at all
                hint = ("; a structpath is the JSON file termesc compile writes (is this the "
                        "structure file? it goes first)")
            raise InputError("E401", f"not valid JSON: {exc.msg}{hint}", path=name,
                             line=exc.lineno, col=exc.colno) from exc
        validate_schema(document, path=name, text=text)
    return dict(document)


class _DuplicateKey(ValueError):
    pass


def _unique_keys(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    # json keeps the last of two equal keys; a hand-edited structpath then says one thing
    # and means another.
    out = dict(pairs)
    if len(out) != len(pairs):
        seen: set[str] = set()
        for key, _ in pairs:
            if key in seen:
                raise _DuplicateKey(key)
            seen.add(key)
    return out


def _second_key_place(text: str, key: str) -> tuple[int | None, int | None]:
    """Line and column of the second ``"key":`` in ``text``, when the key is written just twice.

    With more copies (the key may be legal in another object) the place is left unknown rather
    than guessed.
    """
    found = list(re.finditer(re.escape(json.dumps(key)) + r"\s*:", text))
    if len(found) != 2:
        return None, None
    pos = found[1].start()
    return text.count("\n", 0, pos) + 1, pos - (text.rfind("\n", 0, pos) + 1) + 1


def placed_in_file(err: ErrorT, path: str | Path, text: str | None = None) -> ErrorT:
    """``err`` with the line and column of its JSON pointer (``details["pointer"]``) in the
    file at ``path`` (or in ``text``, what was read from it), when it has a pointer and no
    line yet and the file can be read."""
    pointer = (err.details or {}).get("pointer")
    if not isinstance(pointer, str) or err.location.line is not None:
        return err
    if text is None:
        try:
            text = Path(path).read_text(encoding="utf-8-sig")
        except (OSError, UnicodeDecodeError):
            return err
    parts: list[str | int] = [int(p) if is_digits(p) else p.replace("~1", "/").replace("~0", "~")
                              for p in pointer.split("/")[1:] if p != ""]
    found = locate(text, parts)
    if found is not None:
        err.location = Location(err.location.path, found[0], found[1], err.location.where)
    return err


# -- parsing ------------------------------------------------------------------------------------

def _fit_error(message: str, pointer: str, path: str | None) -> InputError:
    return InputError("E403", f"structpath does not fit its structure at {pointer}: {message}",
                      path=path, where=None, details={"pointer": pointer})


def _grid(rows: list[list[int]] | npt.NDArray[np.int64], width: int, depth: int, key: str,
          path: str | None) -> npt.NDArray[np.int64]:
    if isinstance(rows, np.ndarray) and rows.shape == (depth, width):
        return rows.astype(np.int64)
    if len(rows) != depth:
        raise _fit_error(f"{len(rows)} rows, but depth is {depth}", f"/structure/{key}", path)
    for y, row in enumerate(rows):
        if len(row) != width:
            raise _fit_error(f"{len(row)} cells, but width is {width}",
                             f"/structure/{key}/{y}", path)
    flat = np.fromiter(chain.from_iterable(rows), dtype=np.int64, count=width * depth)
    return flat.reshape(depth, width)


def _compare(embedded: npt.NDArray[np.int64], actual: npt.NDArray[np.int64], key: str,
             path: str | None, names: tuple[str, str] = ("", "")) -> None:
    if embedded.shape != actual.shape:
        own, given = names
        whose = (f" (the structpath is for {excerpt(own)}, the structure is {excerpt(given)})"
                 if own and given and own != given else "")
        raise _fit_error(f"the structure is {actual.shape[1]} x {actual.shape[0]}, the "
                         f"structpath's {embedded.shape[1]} x {embedded.shape[0]}{whose}",
                         "/structure", path)
    differ = np.argwhere(embedded != actual)
    if len(differ):
        y, x = (int(v) for v in differ[0])
        count = f"{len(differ)} cell{'s differ' if len(differ) != 1 else ' differs'}"
        raise _fit_error(f"{key} of {site_text((x, y))} is {embedded[y, x]} here but "
                         f"{actual[y, x]} in the structure ({count})",
                         f"/structure/{key}/{y}/{x}", path)


def _site_ids(values: Sequence[Any] | IdArray, width: int, depth: int, pointer: str,
              path: str | None, *, per_item: int = 1) -> IdArray:
    arr = _pairs(values)
    outside = np.nonzero((arr[:, 0] >= width) | (arr[:, 1] >= depth))[0]
    if len(outside):
        i = int(outside[0])
        x, y = (int(v) for v in arr[i])
        place = (pointer if per_item == 0 else f"{pointer}/{i}" if per_item == 1
                 else f"{pointer}/{i // per_item}/{i % per_item}")
        raise _fit_error(f"{site_text((x, y))} is outside the {width} x {depth} grid", place, path)
    ids: IdArray = arr[:, 1] * width + arr[:, 0]
    return ids


def _refuse_repeats(keys: IdArray, pointer: str, what: str, items: Any,
                    path: str | None) -> None:
    """E402 at the second place of an item written twice (a hand-edited file says one thing
    twice and may mean something else)."""
    if len(keys) < 2:
        return
    order = np.argsort(keys, kind="stable")
    ordered = keys[order]
    repeated = np.flatnonzero(ordered[1:] == ordered[:-1])
    if len(repeated):
        pairs = [(int(order[k + 1]), int(order[k])) for k in repeated.tolist()]
        second, first = min(pairs)
        item = items[second]
        shown = item.tolist() if isinstance(item, np.ndarray) else item  # in-memory documents
        schema_error(f"{what} {json.dumps(shown)} is written twice (first at "
                      f"{pointer}/{first}); write each {what} once", [pointer[1:], second],
                      path, None)


def _pairs(values: Sequence[Any] | IdArray) -> IdArray:
    """Sites ``[[x, y], ...]`` (a list, or a numpy array of any shape ending in 2) as rows."""
    if isinstance(values, np.ndarray):
        return values.astype(np.int64).reshape(-1, 2)
    # fromiter over a flattening iterator is many times faster than asarray on nested lists
    # (and takes 1.0, which the schema calls an integer, as 1)
    return np.fromiter(chain.from_iterable(values), dtype=np.int64,
                       count=2 * len(values)).reshape(-1, 2)


def parse_document(document: dict[str, Any], structure: Structure | None = None, *,
                   path: str | None = None, schema_checked: bool = False) -> ParsedStructpath:
    """Check ``document`` against the schema (E402) and ``structure`` (E403); parse it.

    Without ``structure``, the structure is built from the embedded heights and temporary.
    ``schema_checked``: the caller has just had :func:`read_document` check this very document
    (a million-site document takes seconds to check), so it is not checked again.
    """
    if not schema_checked:
        validate_schema(document, path=path)
    embedded = document["structure"]
    width, depth = int(embedded["width"]), int(embedded["depth"])
    heights = _grid(embedded["heights"], width, depth, "heights", path)
    temporary = (_grid(embedded["temporary"], width, depth, "temporary", path)
                 if "temporary" in embedded else np.zeros_like(heights))
    if structure is None:
        structure = Structure(heights=heights, temporary=temporary,
                              name=str(embedded["name"]),
                              description=str(embedded.get("description", "")), source=path)
    else:
        _compare(heights, structure.heights, "heights", path,
                 (str(embedded["name"]), structure.name))
        actual_temp = (structure.temporary if structure.temporary is not None
                       else np.zeros_like(structure.heights))
        _compare(temporary, actual_temp, "temporary", path)
    entry_id = int(_site_ids([document["entry"]], width, depth, "/entry", path,
                                   per_item=0)[0])
    exit_ids = _site_ids(document["exits"], width, depth, "/exits", path)
    edges = document["edges"]
    edge_ids = _site_ids(edges if isinstance(edges, np.ndarray) else
                         list(chain.from_iterable(edges)), width, depth,
                         "/edges", path, per_item=2).reshape(-1, 2)
    path_ids: IdArray | None = None
    if document["kind"] == "path":
        path_ids = _site_ids(document["path"], width, depth, "/path", path)
    probabilities = None
    if "probabilities" in document:
        probabilities = _edge_chances(document["probabilities"], edge_ids, width, depth, path)
    if len(edge_ids):
        keys = edge_ids[:, 0] * (width * depth) + edge_ids[:, 1]
        _refuse_repeats(keys, "/edges", "edge", document["edges"], path)
    _refuse_repeats(exit_ids, "/exits", "exit", document["exits"], path)
    removal = None
    if "removal" in document:
        from termesc.verify.removal import parse_removal

        removal = parse_removal(document["removal"], width, depth, path)
    return ParsedStructpath(
        structure=structure,
        kind=str(document["kind"]),
        entry=(entry_id % width, entry_id // width),
        exits=tuple((int(i) % width, int(i) // width) for i in exit_ids.tolist()),
        path_ids=path_ids,
        edge_ids=np.ascontiguousarray(edge_ids, dtype=np.int64),
        probabilities=probabilities,
        removal=removal,
    )


def _edge_chances(chances: list[float], edge_ids: IdArray, width: int, depth: int,
                  path: str | None) -> tuple[float, ...]:
    """The ``probabilities``, checked against the edges: one per edge, no edge listed twice,
    and the chances out of each site summing to 1 (whole-array tests; the first offending
    entry is named)."""
    if len(chances) != len(edge_ids):
        raise _fit_error(f"{len(chances)} chances for {len(edge_ids)} edges: one per edge, in "
                         "the order of edges", "/probabilities", path)
    if not len(chances):
        return ()
    cells = width * depth
    keys = edge_ids[:, 0] * cells + edge_ids[:, 1]
    order = np.argsort(keys, kind="stable")
    repeated = np.flatnonzero(keys[order][1:] == keys[order][:-1])
    if repeated.size:
        i = int(order[repeated + 1].min())
        a, b = (int(v) for v in edge_ids[i])
        raise _fit_error(f"the edge {site_text((a % width, a // width))} -> "
                         f"{site_text((b % width, b // width))} "
                         "is listed twice, so its chance is ambiguous", f"/edges/{i}", path)
    values = np.asarray(chances, dtype=np.float64)
    tails = edge_ids[:, 0]
    totals = np.bincount(tails, weights=values, minlength=cells)
    off = np.abs(totals[tails] - 1.0) > PROBABILITY_SUM_TOLERANCE
    if off.any():
        i = int(np.flatnonzero(off)[0])
        a = int(tails[i])
        raise _fit_error(f"the chances of the edges out of {site_text((a % width, a // width))} "
                         f"sum to {totals[a]:.9g}, not 1", f"/probabilities/{i}", path)
    return tuple(values.tolist())


def document_for(heights: Sequence[Sequence[int]], edges: Sequence[tuple[Site, Site]], *,
                 entry: Site | None = None, kind: str = "graph",
                 path: Sequence[Site] | None = None,
                 temporary: Sequence[Sequence[int]] | None = None,
                 name: str = "structure") -> dict[str, Any]:
    """A structpath document from heights and edges (exits: the sites without successors).

    Without ``entry``, the first site without a predecessor (row-major) is the entry. For hand
    designs and tests; it applies no rule, so the result may well be unsafe.

    >>> doc = document_for([[1, 1]], [((0, 0), (1, 0))])
    >>> doc["entry"], doc["exits"]
    ([0, 0], [[1, 0]])
    """
    rows = [[int(h) for h in row] for row in heights]
    temp_rows = None if temporary is None else [[int(h) for h in row] for row in temporary]
    sites = [(x, y) for y, row in enumerate(rows) for x, h in enumerate(row)
             if h + (temp_rows[y][x] if temp_rows else 0) > 0]
    has_pred = {b for _, b in edges}
    has_succ = {a for a, _ in edges}
    if entry is None:
        entry = path[0] if path else next((s for s in sites if s not in has_pred), sites[0])
    structure: dict[str, Any] = {"name": name, "width": len(rows[0]), "depth": len(rows),
                                 "heights": rows}
    if temp_rows is not None:
        structure["temporary"] = temp_rows
    doc: dict[str, Any] = {
        "format": "termesc.structpath",
        "format_version": "1.0",
        "structure": structure,
        "kind": kind,
        "entry": [int(entry[0]), int(entry[1])],
        "exits": [[x, y] for x, y in sites if (x, y) not in has_succ],
        "edges": [[[int(a[0]), int(a[1])], [int(b[0]), int(b[1])]] for a, b in edges],
    }
    if kind == "path":
        doc["path"] = [[int(x), int(y)] for x, y in (path or [])]
    return doc
