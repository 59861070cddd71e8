"""The structpath JSON Schema, and checking a document against it quickly however big it is.

Small documents are checked by ``jsonschema`` alone. In big ones the big arrays (heights,
edges, path, exits, probabilities, removal paths) are checked by whole-array tests that mirror
the schema's item rules, ``jsonschema`` checks the rest, and on a failure the first bad item is
located directly, so that the reported place is exact.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from functools import lru_cache
from itertools import chain
from pathlib import Path
from typing import Any

from termesc import jsontext
from termesc.errors import InputError, excerpt, excerpt_value

# termesc/grammars links to the top-level grammars/ folder and is shipped as package data
SCHEMA_PATH = Path(__file__).resolve().parents[1] / "grammars" / "structpath.schema.json"
#: Documents with fewer array items than this are validated by jsonschema alone.
FULL_SCHEMA_MAX_ITEMS = 2_000
_BIG_ARRAYS = (("structure", "heights"), ("structure", "temporary"), ("edges",), ("path",),
               ("exits",), ("probabilities",))
#: The schema's bounds: heights as the readers allow, coordinates within a 4096-cell side.
MAX_HEIGHT = 4096
MAX_COORDINATE = 4095


@lru_cache(maxsize=1)
def schema() -> dict[str, Any]:
    """The structpath JSON Schema (2020-12)."""
    with open(SCHEMA_PATH, encoding="utf-8") as handle:
        loaded: dict[str, Any] = json.load(handle)
    return loaded


def validate_schema(document: Any, *, path: str | None = None, text: str | None = None) -> None:
    """Raise InputError E402 unless ``document`` follows the structpath schema."""
    if not isinstance(document, dict):
        _schema_error("the document must be a JSON object", [], path, text)
    if _item_count(document) <= FULL_SCHEMA_MAX_ITEMS:
        _full_validation(document, path, text)
        return
    skeleton = dict(document)
    for keys in _BIG_ARRAYS:
        holder = skeleton
        for key in keys[:-1]:
            value = holder.get(key)
            if not isinstance(value, dict):
                break
            holder[key] = holder = dict(value)
        else:
            value = holder.get(keys[-1])
            if isinstance(value, list):
                holder[keys[-1]] = value[:8]
    routes = _removal_routes(skeleton)
    if routes:
        skeleton["removal"] = {**skeleton["removal"], "paths": [
            {**r, "path": r["path"][:8]}
            if isinstance(r, dict) and isinstance(r.get("path"), list) else r for r in routes]}
    _full_validation(skeleton, path, text)
    if not _big_arrays_follow_schema(document):
        found = _first_bad_item(document)
        if found is None:  # cannot happen if the two tests agree; the full validator decides
            _full_validation(document, path, text)
            return
        _schema_error(found[1], found[0], path, text)


def _item_count(document: dict[str, Any]) -> int:
    count = 0
    structure = document.get("structure")
    if isinstance(structure, dict):
        for key in ("heights", "temporary"):
            rows = structure.get(key)
            if isinstance(rows, list):
                count += sum(len(r) if isinstance(r, list) else 1 for r in rows)
    for key in ("edges", "path", "exits", "probabilities"):
        value = document.get(key)
        if isinstance(value, list):
            count += len(value)
    for route in _removal_routes(document):
        if isinstance(route, dict) and isinstance(route.get("path"), list):
            count += len(route["path"])
    return count


def _removal_routes(document: dict[str, Any]) -> list[Any]:
    """The removal paths' objects, when the document has a well-shaped ``removal``."""
    removal = document.get("removal")
    if isinstance(removal, dict) and isinstance(removal.get("paths"), list):
        return list(removal["paths"])
    return []


@lru_cache(maxsize=1)
def _validator() -> Any:
    import jsonschema

    return jsonschema.Draft202012Validator(schema())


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


def _is_int_list(values: Sequence[Any], length: int | None) -> bool:
    if length is not None and len(values) != length:
        return False
    return all(type(v) is int and v >= 0 for v in values)


def _big_arrays_follow_schema(document: dict[str, Any]) -> bool:
    """The schema's item rules for the big arrays, as whole-array tests (no locations).

    Each test is one pass of C-level iteration (map, chain, set, min) over the items.
    """
    structure = document.get("structure", {})
    for key in ("heights", "temporary"):
        rows = structure.get(key)
        if rows is None:
            continue
        if set(map(type, rows)) != {list} or min(map(len, rows)) == 0:
            return False
        if set(map(type, chain.from_iterable(rows))) != {int} \
                or min(chain.from_iterable(rows)) < 0 \
                or max(chain.from_iterable(rows)) > MAX_HEIGHT:
            return False
    edges = document.get("edges", [])
    if edges and (set(map(type, edges)) != {list} or set(map(len, edges)) != {2}):
        return False
    chances = document.get("probabilities", [])
    if chances and (not set(map(type, chances)) <= {int, float} or min(chances) <= 0
                    or max(chances) > 1):
        return False
    groups = [chain.from_iterable(edges), document.get("path", []), document.get("exits", []),
              chain.from_iterable(r["path"] for r in _removal_routes(document))]
    for sites_group in groups:
        sites = list(sites_group)
        if not sites:
            continue
        if set(map(type, sites)) != {list} or set(map(len, sites)) != {2}:
            return False
        if set(map(type, chain.from_iterable(sites))) != {int} \
                or min(chain.from_iterable(sites)) < 0 \
                or max(chain.from_iterable(sites)) > MAX_COORDINATE:
            return False
    return True


def _bad_number(value: Any, maximum: int) -> str | None:
    if type(value) is not int:
        return f"{excerpt_value(value)} is not of type 'integer'"
    if value < 0:
        return f"{value} is less than the minimum of 0"
    if value > maximum:
        return f"{value} is greater than the maximum of {maximum}"
    return None


def _bad_site(value: Any, where: list[str | int]) -> tuple[list[str | int], str] | None:
    if type(value) is not list or len(value) != 2:
        return where, f"{excerpt_value(value)} is not a site [x, y]"
    for k, number in enumerate(value):
        problem = _bad_number(number, MAX_COORDINATE)
        if problem:
            return [*where, k], problem
    return None


def _first_bad_item(document: dict[str, Any]) -> tuple[list[str | int], str] | None:
    """The first item of a big array that breaks the schema, and why (for the error place)."""
    structure = document.get("structure", {})
    for key in ("heights", "temporary"):
        for y, row in enumerate(structure.get(key) or []):
            if type(row) is not list or not row:
                return ["structure", key, y], f"{excerpt_value(row)} is not a non-empty array"
            for x, value in enumerate(row):
                problem = _bad_number(value, MAX_HEIGHT)
                if problem:
                    return ["structure", key, y, x], problem
    for i, edge in enumerate(document.get("edges", [])):
        if type(edge) is not list or len(edge) != 2:
            return ["edges", i], f"{excerpt_value(edge)} is not an edge [[x, y], [x, y]]"
        for j, site in enumerate(edge):
            found = _bad_site(site, ["edges", i, j])
            if found:
                return found
    for key in ("path", "exits"):
        for i, site in enumerate(document.get(key, [])):
            found = _bad_site(site, [key, i])
            if found:
                return found
    for i, chance in enumerate(document.get("probabilities", [])):
        if type(chance) not in (int, float) or not 0 < chance <= 1:
            return ["probabilities", i], f"{excerpt_value(chance)} is not a number in (0, 1]"
    for k, route in enumerate(_removal_routes(document)):
        for i, site in enumerate(route["path"]):
            found = _bad_site(site, ["removal", "paths", k, "path", i])
            if found:
                return found
    return None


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
