"""Checking structpath documents against ``grammars/structpath.schema.json`` in linear time.

jsonschema is exact but slow (tens of microseconds per array item, milliseconds for the
smallest file), so validity is decided here by :class:`SchemaCheck`, a small interpreter of
the keywords the schema uses, read from the schema itself:

* an array whose schema is a plain shape (nested arrays of fixed or bounded length ending in
  bounded integers or numbers, such as sites, edges and height rows) is checked by whole-array
  tests: one C-level pass per nesting level over a list, or vectorised tests over a numpy
  array (the compiler's in-memory document); so a new optional array in the schema takes the
  fast path with no new code;
* everything else is interpreted node by node (documents are small apart from their arrays);
* a keyword the interpreter does not know sends the document to jsonschema whole.

When a document is refused, the first bad item of a big array is found by halving, and
jsonschema runs on a copy whose big arrays are cut short (keeping that item), so the message
and the JSON pointer are jsonschema's own.

>>> check = SchemaCheck({"type": "array", "items": {"type": "integer", "maximum": 3}})
>>> check.valid(list(range(4))), check.valid(list(range(100))), check.valid(list(range(3)) + [9])
(True, False, False)
"""

from __future__ import annotations

import json
import re
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from functools import lru_cache
from itertools import chain
from pathlib import Path
from typing import Any

import numpy as np

from termesc import jsontext
from termesc.errors import InputError, excerpt

# termesc/grammars links to the top-level grammars/ folder and is shipped as package data
SCHEMA_PATH = Path(__file__).resolve().parents[1] / "grammars" / "structpath.schema.json"
#: The schema's bounds: heights as the readers allow, coordinates within a 4096-cell side.
MAX_HEIGHT = 4096
MAX_COORDINATE = 4095
#: Arrays with more items than this are cut to this many items (around their first bad one)
#: when jsonschema is asked where a refused document breaks the schema.
FULL_SCHEMA_MAX_ITEMS = 64

#: Keywords that never make a document invalid (jsonschema does not check "format" unless
#: asked to).
_ANNOTATIONS = frozenset({
    "$schema", "$id", "$anchor", "$comment", "$defs", "definitions", "title", "description",
    "default", "examples", "deprecated", "readOnly", "writeOnly", "format",
    "contentMediaType", "contentEncoding",
})


@lru_cache(maxsize=1)
def schema() -> dict[str, Any]:
    """The structpath JSON Schema (2020-12)."""
    with open(SCHEMA_PATH, encoding="utf-8") as handle:
        loaded: dict[str, Any] = json.load(handle)
    return loaded


class _Unsupported(Exception):
    """The schema uses a keyword the interpreter does not implement."""


class _FoundBadItem(Exception):
    """The first item of a big array that breaks its item schema."""

    def __init__(self, where: list[str | int]) -> None:
        super().__init__(where)
        self.where = where


def _is_array(value: Any) -> bool:
    return isinstance(value, list | np.ndarray)


def _is_number(value: Any) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool)


def _is_integer(value: Any) -> bool:
    # as jsonschema's 2020-12 checker: 1.0 is an integer, True is not
    if isinstance(value, bool):
        return False
    return isinstance(value, int) or (isinstance(value, float) and value.is_integer())


_TYPES: dict[str, Callable[[Any], bool]] = {
    "object": lambda v: isinstance(v, dict),
    "array": _is_array,
    "string": lambda v: isinstance(v, str),
    "integer": _is_integer,
    "number": _is_number,
    "boolean": lambda v: isinstance(v, bool),
    "null": lambda v: v is None,
}


def _equal(a: Any, b: Any) -> bool:
    """JSON equality as jsonschema has it: True is not 1, 1.0 is 1."""
    if isinstance(a, bool) or isinstance(b, bool):
        return isinstance(a, bool) and isinstance(b, bool) and a == b
    if isinstance(a, np.ndarray):
        a = a.tolist()
    if isinstance(b, np.ndarray):
        b = b.tolist()
    if isinstance(a, list) and isinstance(b, list):
        return len(a) == len(b) and all(_equal(x, y) for x, y in zip(a, b, strict=True))
    if isinstance(a, dict) and isinstance(b, dict):
        return a.keys() == b.keys() and all(_equal(a[k], b[k]) for k in a)
    return bool(a == b)


@dataclass(frozen=True)
class Numbers:
    """Bounded numbers, as a schema's ``type`` integer or number with its bounds."""

    integer: bool
    minimum: float | None = None
    maximum: float | None = None
    exclusive_minimum: float | None = None
    exclusive_maximum: float | None = None

    def holds(self, level: list[Any]) -> bool:
        if not level:
            return True
        kinds = set(map(type, level))
        if not kinds <= {int, float}:
            return False  # bool, str, None, list... are never numbers here
        if float in kinds:
            if self.integer and not all(v.is_integer() for v in level if type(v) is float):
                return False
            # as jsonschema: NaN is never below a minimum nor above a maximum
            level = [v for v in level if v == v]
            if not level:
                return True
        return self._within(min(level), max(level))

    def holds_array(self, values: np.ndarray) -> bool:
        if values.size == 0:
            return True
        if values.dtype.kind == "f":
            if self.integer and not bool((np.isfinite(values)
                                          & (values == np.floor(values))).all()):
                return False
            values = values[~np.isnan(values)]  # as jsonschema: NaN meets every bound
            if values.size == 0:
                return True
        return self._within(values.min(), values.max())

    def _within(self, low: Any, high: Any) -> bool:
        return bool((self.minimum is None or low >= self.minimum)
                    and (self.maximum is None or high <= self.maximum)
                    and (self.exclusive_minimum is None or low > self.exclusive_minimum)
                    and (self.exclusive_maximum is None or high < self.exclusive_maximum))


@dataclass(frozen=True)
class ArrayShape:
    """An item schema as a shape: per nesting level the (min, max) length (max None: any),
    then either bounded :class:`Numbers` or, for arrays whose positions differ (``[site,
    site, chance]``), one shape per position. Sites are ``((2, 2),)`` then integers, edges
    ``((2, 2), (2, 2))``, height rows ``((1, None),)``; a bare number has no levels."""

    dims: tuple[tuple[int, int | None], ...]
    numbers: Numbers | None = None
    parts: tuple[ArrayShape, ...] | None = None

    def holds(self, items: Sequence[Any] | np.ndarray) -> bool:
        """Whether every one of ``items`` (a list, or a numpy array of them) has the shape."""
        if isinstance(items, np.ndarray) and self.parts is None:
            return self._holds_array(items)
        level: Sequence[Any] = items.tolist() if isinstance(items, np.ndarray) else items
        for low, high in self.dims:
            if not level:
                return True
            if set(map(type, level)) != {list}:
                return False
            lengths = set(map(len, level))  # a few distinct lengths: cheaper than a list
            if min(lengths) < low or (high is not None and max(lengths) > high):
                return False
            level = list(chain.from_iterable(level))
        if self.parts is not None:
            if not level:
                return True
            if set(map(type, level)) != {list} or set(map(len, level)) != {len(self.parts)}:
                return False
            return all(part.holds([row[j] for row in level])
                       for j, part in enumerate(self.parts))
        assert self.numbers is not None
        return self.numbers.holds(list(level))

    def _holds_array(self, items: np.ndarray) -> bool:
        if items.ndim != 1 + len(self.dims) or items.dtype.kind not in "iuf":
            return False
        for (low, high), size in zip(self.dims, items.shape[1:], strict=True):
            if items.shape[0] and (size < low or (high is not None and size > high)):
                return False
        assert self.numbers is not None
        return self.numbers.holds_array(items)


class SchemaCheck:
    """Validity of documents under a JSON Schema (2020-12), for the keywords the structpath
    schema uses; raises :class:`_Unsupported` on any other keyword."""

    def __init__(self, root: dict[str, Any]) -> None:
        self.root = root
        self._shapes: dict[int, ArrayShape | None] = {}
        self._refs: dict[str, Any] = {}

    def valid(self, instance: Any, subschema: Any = None) -> bool:
        return self._check(instance, self.root if subschema is None else subschema, [], False)

    def first_bad_item(self, instance: Any) -> list[str | int] | None:
        """Where the first bad item of a big array is, if a big array has one."""
        try:
            self._check(instance, self.root, [], True)
        except _FoundBadItem as found:
            return found.where
        return None

    # -- the keywords ----------------------------------------------------------------------------

    def _check(self, instance: Any, node: Any, where: list[str | int], locating: bool) -> bool:
        if node is True or node is False:
            return node
        if not isinstance(node, dict):
            return _unsupported(f"schema {node!r}")
        if not locating and isinstance(instance, list | np.ndarray):
            shape = self._shape(node)
            if shape is not None:  # a whole array judged in a few C-level passes
                return shape.holds([instance] if isinstance(instance, list)
                                   else instance[np.newaxis])
        ok = True
        for key, value in node.items():
            if key in _ANNOTATIONS:
                continue
            if not self._keyword(key, value, node, instance, where, locating):
                ok = False
                if not locating:
                    return False
        return ok

    def _keyword(self, key: str, value: Any, node: dict[str, Any], instance: Any,
                 where: list[str | int], locating: bool) -> bool:
        check = self._check
        if key == "type":
            names = value if isinstance(value, list) else [value]
            return any(_TYPES[name](instance) for name in names)
        if key == "const":
            return _equal(instance, value)
        if key == "enum":
            return any(_equal(instance, v) for v in value)
        if key == "$ref":
            return check(instance, self._resolve(value), where, locating)
        if key == "allOf":
            return all([check(instance, sub, where, locating) for sub in value])
        if key == "anyOf":
            return any(check(instance, sub, where, False) for sub in value)
        if key == "oneOf":
            return sum(check(instance, sub, where, False) for sub in value) == 1
        if key == "not":
            return not check(instance, value, where, False)
        if key == "if":
            branch = "then" if check(instance, value, where, False) else "else"
            return branch not in node or check(instance, node[branch], where, locating)
        if key in ("then", "else"):
            return True  # applied with "if"
        if isinstance(instance, dict):
            return self._object_keyword(key, value, node, instance, where, locating)
        if _is_array(instance):
            return self._array_keyword(key, value, node, instance, where, locating)
        if key in ("minimum", "maximum", "exclusiveMinimum", "exclusiveMaximum"):
            if not _is_number(instance):
                return True
            return bool({"minimum": instance >= value, "maximum": instance <= value,
                         "exclusiveMinimum": instance > value,
                         "exclusiveMaximum": instance < value}[key])
        if key in ("minLength", "maxLength", "pattern"):
            if not isinstance(instance, str):
                return True
            if key == "pattern":
                return re.search(value, instance) is not None
            return bool(len(instance) >= value if key == "minLength" else len(instance) <= value)
        if key in _OBJECT_KEYWORDS or key in _ARRAY_KEYWORDS:
            return True  # applies to another type
        return _unsupported(key)

    def _object_keyword(self, key: str, value: Any, node: dict[str, Any],
                        instance: dict[str, Any], where: list[str | int],
                        locating: bool) -> bool:
        if key == "required":
            return all(k in instance for k in value)
        if key == "properties":
            return all([self._check(instance[k], sub, [*where, k], locating)
                        for k, sub in value.items() if k in instance])
        if key == "additionalProperties":
            if "patternProperties" in node:
                return _unsupported("patternProperties")
            known = node.get("properties", {})
            return all([self._check(v, value, [*where, k], locating)
                        for k, v in instance.items() if k not in known])
        if key == "minProperties":
            return bool(len(instance) >= value)
        if key == "maxProperties":
            return bool(len(instance) <= value)
        if key in _ARRAY_KEYWORDS or key in _NUMBER_STRING_KEYWORDS:
            return True
        return _unsupported(key)

    def _array_keyword(self, key: str, value: Any, node: dict[str, Any], instance: Any,
                       where: list[str | int], locating: bool) -> bool:
        if key == "minItems":
            return bool(len(instance) >= value)
        if key == "maxItems":
            return bool(len(instance) <= value)
        if key == "prefixItems":
            return all([self._check(instance[i], sub, [*where, i], locating)
                        for i, sub in enumerate(value[:len(instance)])])
        if key == "items":
            start = len(node.get("prefixItems", ()))
            return self._items(instance, start, value, where, locating)
        if key in _OBJECT_KEYWORDS or key in _NUMBER_STRING_KEYWORDS:
            return True
        return _unsupported(key)

    def _items(self, instance: Any, start: int, item_schema: Any, where: list[str | int],
               locating: bool) -> bool:
        count = len(instance)
        big = count - start > FULL_SCHEMA_MAX_ITEMS
        shape = self._shape(item_schema)
        if shape is not None:
            rest = instance[start:]
            if shape.holds(rest):
                return True
            if not locating:
                return False
            if big:
                raise _FoundBadItem([*where, start + _first_failing(shape, rest)])
            # a small array of a refused document: item by item, as jsonschema sees it
        if isinstance(instance, np.ndarray):
            instance = instance.tolist()
        if locating and big:
            for i in range(start, count):
                if not self._check(instance[i], item_schema, [*where, i], False):
                    raise _FoundBadItem([*where, i])
            return True
        return all([self._check(instance[i], item_schema, [*where, i], locating)
                    for i in range(start, count)])

    # -- schema helpers --------------------------------------------------------------------------

    def _resolve(self, ref: str) -> Any:
        found = self._refs.get(ref)
        if found is not None:
            return found
        if not ref.startswith("#"):
            return _unsupported(f"$ref {ref}")
        node: Any = self.root
        for part in ref[1:].split("/")[1:]:
            node = node[part.replace("~1", "/").replace("~0", "~")]
        self._refs[ref] = node
        return node

    def _shape(self, node: Any) -> ArrayShape | None:
        """The item schema as an :class:`ArrayShape`, or None if it is more than a shape."""
        key = id(node)
        if key not in self._shapes:
            self._shapes[key] = self._compile(node)
        return self._shapes[key]

    def _compile(self, node: Any) -> ArrayShape | None:
        if not isinstance(node, dict):
            return None
        if "$ref" in node:
            if set(node) - _ANNOTATIONS != {"$ref"}:
                return None
            return self._compile(self._resolve(node["$ref"]))
        keys = set(node) - _ANNOTATIONS
        kind = node.get("type")
        if kind in ("integer", "number"):
            if keys - {"type", *_BOUNDS}:
                return None
            return ArrayShape((), Numbers(kind == "integer", *(node.get(k) for k in _BOUNDS)))
        if kind != "array" or keys - {"type", "items", "prefixItems", "minItems", "maxItems"}:
            return None
        low, high = int(node.get("minItems", 0)), node.get("maxItems")
        if "prefixItems" in node:
            prefix = node["prefixItems"]
            inner = [self._compile(sub) for sub in prefix]
            closed = node.get("items", False) is False or high == len(prefix)
            if not inner or not closed or low != len(prefix) or None in inner:
                return None
            shapes = [s for s in inner if s is not None]
            if any(s != shapes[0] for s in shapes):
                return ArrayShape((), parts=tuple(shapes))  # positions differ
            sub = shapes[0]
            high = len(prefix)
        elif "items" in node:
            found = self._compile(node["items"])
            if found is None:
                return None
            sub = found
        else:
            return None
        return ArrayShape(((low, high), *sub.dims), sub.numbers, sub.parts)


#: The bounds a shape's numbers may carry, in the order of :class:`Numbers`.
_BOUNDS = ("minimum", "maximum", "exclusiveMinimum", "exclusiveMaximum")
_OBJECT_KEYWORDS = frozenset({"required", "properties", "additionalProperties",
                              "minProperties", "maxProperties"})
_ARRAY_KEYWORDS = frozenset({"minItems", "maxItems", "prefixItems", "items"})
_NUMBER_STRING_KEYWORDS = frozenset({"minimum", "maximum", "exclusiveMinimum",
                                     "exclusiveMaximum", "minLength", "maxLength", "pattern"})


def _unsupported(what: str) -> bool:
    raise _Unsupported(what)


def _first_failing(shape: ArrayShape, items: Any) -> int:
    """Index of the first item of ``items`` (which fail as a whole) that breaks ``shape``,
    found by halving: about two whole-array passes."""
    low, high = 0, len(items)
    while high - low > 8:
        mid = (low + high) // 2
        if shape.holds(items[low:mid]):
            low = mid
        else:
            high = mid
    for i in range(low, high):
        if not shape.holds(items[i:i + 1]):
            return i
    return low


@lru_cache(maxsize=1)
def _checker() -> SchemaCheck:
    return SchemaCheck(schema())


@lru_cache(maxsize=1)
def _validator() -> Any:
    import jsonschema

    return jsonschema.Draft202012Validator(schema())


def validate_schema(document: Any, *, path: str | None = None, text: str | None = None) -> None:
    """Raise InputError E402 unless ``document`` follows the structpath schema.

    The big arrays of ``document`` may be numpy integer arrays (the compiler's own document
    before it is written) as well as lists.
    """
    if not isinstance(document, dict):
        _schema_error("the document must be a JSON object", [], path, text)
    check = _checker()
    try:
        if check.valid(document):
            return
    except _Unsupported:
        _full_validation(_as_json(document, None), path, text)
        return
    bad = check.first_bad_item(document)
    shortened = _as_json(document, bad)
    errors = list(_validator().iter_errors(shortened))
    if not errors:  # the two disagree: trust jsonschema on the whole document
        _full_validation(_as_json(document, None, cut=False), path, text)
        return
    error = max(errors, key=lambda e: len(e.absolute_path))
    message, parts = _plain_words(error)
    if bad is not None and parts[:len(bad)] == [*bad[:-1], 0]:
        parts = [*bad, *parts[len(bad):]]  # the kept item stood first in its array
    _schema_error(message, parts, path, text)


def _as_json(value: Any, keep: list[str | int] | None, *, cut: bool = True,
             where: tuple[str | int, ...] = ()) -> Any:
    """``value`` with numpy arrays as lists and, with ``cut``, big arrays cut to their first
    items; the array holding the item at ``keep`` is reduced to that one item."""
    if isinstance(value, dict):
        return {k: _as_json(v, keep, cut=cut, where=(*where, k)) for k, v in value.items()}
    if not isinstance(value, list | np.ndarray):
        return value
    if keep is not None and len(keep) == len(where) + 1 and list(where) == keep[:-1]:
        index = keep[-1]
        assert isinstance(index, int)
        return [_as_json(value[index], None, cut=cut, where=(*where, 0))]
    if cut and len(value) > FULL_SCHEMA_MAX_ITEMS:
        value = value[:FULL_SCHEMA_MAX_ITEMS]
    if isinstance(value, np.ndarray):
        return value.tolist()
    return [_as_json(v, keep, cut=cut, where=(*where, i)) for i, v in enumerate(value)]


def _full_validation(document: Any, path: str | None, text: str | None) -> None:
    errors = list(_validator().iter_errors(document))
    if errors:
        # the deepest error names the place best (a wrong item, not the array holding it)
        error = max(errors, key=lambda e: len(e.absolute_path))
        message, parts = _plain_words(error)
        _schema_error(message, parts, path, text)


def _plain_words(error: Any) -> tuple[str, list[str | int]]:
    """The schema error's message and place, reworded where jsonschema would dump a document."""
    parts: list[str | int] = list(error.absolute_path)
    instance = error.instance
    if error.validator == "additionalProperties" and isinstance(instance, dict):
        allowed = error.schema.get("properties", {})
        extra = sorted(str(k) for k in instance if k not in allowed)
        if extra:
            return (f"unknown key {excerpt(extra[0])}; allowed here: "
                    f"{', '.join(repr(k) for k in allowed)}", [*parts, extra[0]])
    if error.validator == "not" and isinstance(instance, dict) and "path" in instance:
        return ('kind "graph" takes no "path"; a single path says kind "path"',
                [*parts, "path"])
    if error.validator == "required" and isinstance(instance, dict):
        missing = [k for k in error.validator_value if k not in instance]
        if missing:
            return f"the key {excerpt(missing[0])} is missing", parts
    return error.message, parts


def _schema_error(message: str, pointer_parts: list[str | int], path: str | None,
                  text: str | None) -> None:
    pointer = "/" + "/".join(str(p).replace("~", "~0").replace("/", "~1")
                             for p in pointer_parts) if pointer_parts else ""
    line = col = None
    if text is not None:
        found = locate(text, pointer_parts)
        if found is not None:
            line, col = found
    where = f"at {pointer}" if pointer else "at the document root"
    if len(message) > 200:  # jsonschema quotes the bad value whole; it may be huge
        message = message[:196].rstrip() + " ..."
    raise InputError("E402", f"structpath breaks its schema {where}: {message}", path=path,
                     line=line, col=col, details={"pointer": pointer or "/"})


locate = jsontext.locate
#: E402 at a JSON pointer, for the checks of the reader that the schema cannot express.
schema_error = _schema_error
