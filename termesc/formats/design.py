"""YAML and JSON design files: ``name``, ``description``, ``heights`` or ``layers``,
``temporary``, ``entry``; checked against ``grammars/design.schema.json`` when read.

Schema errors name the JSON path of the offending value and its line and column in the file.

>>> p = parse_json('{"name": "w", "heights": [[1, 2, 1]], "entry": [0, 0]}', "w.json")
>>> p.name, p.heights.tolist(), p.entry
('w', [[1, 2, 1]], (0, 0))
"""

from __future__ import annotations

import dataclasses
import json
import re
from collections.abc import Sequence
from functools import lru_cache
from typing import TYPE_CHECKING, Any

import numpy as np
import yaml

from termesc.errors import InputError
from termesc.formats._common import MAX_HEIGHT, Parsed, decode_text, voxels_to_parsed
from termesc.formats.design_schema import SCHEMA
from termesc.structure import Structure

if TYPE_CHECKING:
    import jsonschema

YAML_NAME = "yaml"
YAML_EXTENSIONS = (".yaml", ".yml")
JSON_NAME = "json"
JSON_EXTENSIONS = (".json",)
#: libyaml's safe loader when PyYAML has it (ten times faster), else the pure-Python one.
SAFE_LOADER: type[yaml.SafeLoader] = getattr(yaml, "CSafeLoader", yaml.SafeLoader)
#: How a YAML document can start; no height map, CSV or layer row starts like this.
YAML_START = re.compile(r"^(---|%YAML|- |-$|[A-Za-z_][\w-]*\s*:(\s|$)|[\"'][^\"']*[\"']\s*:)")


class _UniqueKeyLoader(SAFE_LOADER):  # type: ignore[valid-type,misc]
    """The safe loader, refusing a key written twice in one mapping (YAML keeps the last)."""

    def construct_mapping(self, node: yaml.MappingNode, deep: bool = False) -> dict[Any, Any]:
        seen: set[tuple[str, str]] = set()
        for key_node, _ in node.value:
            if isinstance(key_node, yaml.ScalarNode) and key_node.tag != MERGE_TAG:
                key = (key_node.tag, key_node.value)
                if key in seen:
                    raise yaml.constructor.ConstructorError(
                        None, None, f"key {key_node.value!r} is written twice",
                        key_node.start_mark)
                seen.add(key)
        result: dict[Any, Any] = super().construct_mapping(node, deep=deep)
        return result


MERGE_TAG = "tag:yaml.org,2002:merge"


class _DuplicateKey(ValueError):
    pass


def _unique_pairs(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for key, value in pairs:
        if key in out:
            raise _DuplicateKey(key)
        out[key] = value
    return out


def sniff_json(text: str) -> bool:
    return text.lstrip().startswith("{")


def sniff_yaml(text: str) -> bool:
    for raw in text.splitlines():
        if raw.strip() and not raw.lstrip().startswith("#"):
            return YAML_START.match(raw) is not None
    return False


@lru_cache(maxsize=1)
def _validator() -> jsonschema.protocols.Validator:
    import jsonschema  # only design files need it: other formats load without it

    cls = jsonschema.validators.validator_for(SCHEMA)
    cls.check_schema(SCHEMA)
    return cls(SCHEMA)


def _locate(text: str, json_path: Sequence[str | int], char: int | None = None,
            at_key: bool = False) -> tuple[int | None, int | None]:
    """1-based line and column of the value at ``json_path``, found in the YAML node tree.

    With ``char``, the column of that character of a string value (quotes skipped); with
    ``at_key``, the place of the last key rather than its value. JSON is
    read back through the YAML composer only to find places; when that fails the place is
    unknown rather than wrong.
    """
    try:
        node = yaml.compose(text, Loader=yaml.SafeLoader)
    except yaml.YAMLError:
        return None, None
    if node is None:
        return 1, 1
    depth = 0
    for step, key in enumerate(json_path):
        found = None
        if isinstance(node, yaml.MappingNode):
            for k, v in node.value:
                if getattr(k, "value", None) == key:
                    found = k if at_key and step == len(json_path) - 1 else v
                    break
        elif (isinstance(node, yaml.SequenceNode) and isinstance(key, int)
              and 0 <= key < len(node.value)):
            found = node.value[key]
        if found is None:
            break
        node = found
        depth += 1
    line, col = node.start_mark.line + 1, node.start_mark.column + 1
    if char is not None and depth == len(json_path) and isinstance(node, yaml.ScalarNode):
        col += char + (1 if node.style in ('"', "'") else 0)
    return line, col


def _json_path(parts: Sequence[str | int]) -> str:
    out = "$"
    for p in parts:
        out += f"[{p}]" if isinstance(p, int) else f".{p}"
    return out


def _schema_error(err: jsonschema.ValidationError, text: str, path: str) -> InputError:
    parts = list(err.absolute_path)
    line, col = _locate(text, parts)
    where = _json_path(parts)
    code = "E302"
    message = err.message
    top = parts[0] if parts else None
    value = err.instance
    if top in ("heights", "temporary") and len(parts) == 3:
        if err.validator == "minimum":
            code = "E103" if top == "heights" else "E205"
            message = f"negative {'height' if top == 'heights' else 'temporary count'} {value}"
        elif err.validator == "maximum":
            code = "E107"
            message = f"{value} is above the limit of {MAX_HEIGHT}"
        elif err.validator == "type":
            code = "E101"
            message = f"not an integer height: {_short(json.dumps(value))}"
    elif err.validator == "additionalProperties" and isinstance(value, dict):
        known = SCHEMA["properties"] if not parts else {}
        extra = sorted(str(k) for k in value if k not in known)
        if extra:
            line, col = _locate(text, [*parts, extra[0]], at_key=True)
            message = (f"unknown key {extra[0]!r}; a design has only "
                       f"{', '.join(repr(k) for k in known)}")
    elif err.validator == "oneOf" and not parts:
        message = "a design needs exactly one of 'heights' or 'layers'"
    elif err.validator == "then":
        message = "'temporary' goes with 'heights'; in 'layers' mark temporary blocks with '+'"
    return InputError(code, f"{where}: {_short(message, 300)}", path=path, line=line, col=col,
                      details={"json_path": where})


def _short(text: str, limit: int = 60) -> str:
    """``text`` cut to ``limit`` characters: a message never repeats a whole document.

    >>> _short("[" + "1, " * 40 + "1]")
    '[1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1 ...'
    """
    return text if len(text) <= limit else text[:limit - 4].rstrip(", ") + " ..."


#: More values than any design the readers accept can hold (a 4096 x 4096 map, or its layers).
MAX_VALUES = 2 * 4096 * 4096


def expanded_size(document: Any, limit: int = MAX_VALUES) -> int:
    """How many values ``document`` holds once YAML aliases are expanded (stops past ``limit``).

    Aliases share one object, so the count is kept per object: a "billion laughs" document of
    a few lines is measured in time linear in its text, not in its expansion.

    >>> row = [1, 1, 1]
    >>> expanded_size({"heights": [row, row]})
    10
    """
    sizes: dict[int, int] = {}

    def size(value: Any) -> int:
        if not isinstance(value, list | dict):
            return 1
        known = sizes.get(id(value))
        if known is not None:
            return known
        children = value.values() if isinstance(value, dict) else value
        total = 1
        for child in children:
            total += size(child)
            if total > limit:
                break
        sizes[id(value)] = total
        return total

    return size(document)



def build(document: Any, text: str, path: str) -> Parsed:
    """A parsed YAML/JSON document, checked against the schema, into a :class:`Parsed`."""
    if isinstance(document, dict) and document.get("format") == "termesc.structpath":
        line, col = _locate(text, ["format"])
        raise InputError(
            "E302", "this is a structpath file, not a structure: give the structure file "
            "(the one it was compiled from) where a structure is expected",
            path=path, line=line, col=col)
    if expanded_size(document) > MAX_VALUES:
        raise InputError("E302", f"the document holds more than {MAX_VALUES:,} values once "
                         "its YAML aliases are expanded; no design is that large",
                         path=path, line=1, col=1)
    errors = sorted(_validator().iter_errors(document),
                    key=lambda e: (len(list(e.absolute_path)), list(map(str, e.absolute_path))))
    if errors:
        # The deepest error is the most precise; schema keywords at the root come last.
        raise _schema_error(max(errors, key=lambda e: len(list(e.absolute_path))), text, path)
    name = document.get("name")
    description = document.get("description", "")
    entry = None
    if "entry" in document:
        x, y = document["entry"]
        entry = (int(x), int(y))
    if "layers" in document:
        parsed = _from_layers(document["layers"], text, path, name, description)
        return dataclasses.replace(parsed, entry=entry)
    heights = _grid(document["heights"], "heights", text, path)
    temporary = None
    if "temporary" in document:
        temporary = _grid(document["temporary"], "temporary", text, path)
        if temporary.shape != heights.shape:
            line, col = _locate(text, ["temporary"])
            raise InputError(
                "E205",
                f"$.temporary is {temporary.shape[1]}x{temporary.shape[0]} (width x depth), "
                f"but $.heights is {heights.shape[1]}x{heights.shape[0]}",
                path=path, line=line, col=col,
            )
    return Parsed(heights, temporary, entry, name, description,
                  lambda x, y: _locate(text, ["heights", y, x]))


def _grid(rows: list[list[int]], key: str, text: str, path: str) -> np.ndarray[Any, Any]:
    width = len(rows[0])
    for y, row in enumerate(rows):
        if len(row) != width:
            line, col = _locate(text, [key, y])
            raise InputError(
                "E102",
                f"$.{key}[{y}]: ragged row: {len(row)} cells, but $.{key}[0] has {width}",
                path=path, line=line, col=col,
            )
    return np.array(rows, dtype=np.int64)


def _from_layers(layers: list[list[str]], text: str, path: str, name: str | None,
                 description: str) -> Parsed:
    first = layers[0]
    for z, layer in enumerate(layers):
        if len(layer) != len(first):
            line, col = _locate(text, ["layers", z])
            raise InputError("E106", f"$.layers[{z}] has {len(layer)} rows, $.layers[0] has "
                             f"{len(first)}", path=path, line=line, col=col)
        for y, row in enumerate(layer):
            if len(row) != len(first[0]):
                line, col = _locate(text, ["layers", z, y])
                raise InputError("E102", f"$.layers[{z}][{y}]: ragged row: {len(row)} cells, "
                                 f"expected {len(first[0])}", path=path, line=line, col=col)
    symbols = {"#": 1, "+": 2, ".": 0}
    occ = np.array([[[symbols[c] for c in row] for row in layer] for layer in layers],
                   dtype=np.int64)

    def locate(x: int, y: int, z: int) -> dict[str, Any]:
        line, col = _locate(text, ["layers", z, y], char=x)
        return {"line": line, "col": col, "where": f"voxel({x},{y},{z})"}

    return voxels_to_parsed(occ, path, locate, name=name, description=description)


def parse_yaml(text: str, path: str) -> Parsed:
    try:
        document = yaml.load(text, Loader=_UniqueKeyLoader)
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        raise InputError(
            "E301", f"not valid YAML: {', '.join(t for t in (exc.context, exc.problem) if t)}",
            path=path,
            line=mark.line + 1 if mark else None, col=mark.column + 1 if mark else None,
        ) from exc
    except yaml.YAMLError as exc:
        raise InputError("E301", f"not valid YAML: {exc}", path=path) from exc
    except RecursionError as exc:
        raise _too_deep(path) from exc
    return _build_guarded(document, text, path)


def _too_deep(path: str) -> InputError:
    return InputError("E301", "nested too deeply: a design holds lists of lists, no deeper",
                      path=path)


def _build_guarded(document: Any, text: str, path: str) -> Parsed:
    try:
        return build(document, text, path)
    except RecursionError as exc:  # deep nesting the parser accepted, in the schema checks
        raise _too_deep(path) from exc


def parse_json(text: str, path: str) -> Parsed:
    try:
        document = json.loads(text, object_pairs_hook=_unique_pairs)
    except json.JSONDecodeError as exc:
        raise InputError("E301", f"not valid JSON: {exc.msg}", path=path, line=exc.lineno,
                         col=exc.colno) from exc
    except _DuplicateKey as exc:
        line, col = _duplicate_place(text)
        raise InputError("E301", f"not valid JSON: key {exc.args[0]!r} is written twice",
                         path=path, line=line, col=col) from None
    except RecursionError as exc:
        raise _too_deep(path) from exc
    return _build_guarded(document, text, path)


def _duplicate_place(text: str) -> tuple[int | None, int | None]:
    """Where a JSON text writes a key the second time, found by the YAML reader if it can."""
    try:
        yaml.load(text, Loader=_UniqueKeyLoader)
    except yaml.MarkedYAMLError as exc:
        if exc.problem_mark is not None and "twice" in (exc.problem or ""):
            return exc.problem_mark.line + 1, exc.problem_mark.column + 1
    except yaml.YAMLError:
        pass
    return None, None


def read_yaml(data: bytes, path: str) -> Parsed:
    return parse_yaml(decode_text(data, path), path)


def read_json(data: bytes, path: str) -> Parsed:
    return parse_json(decode_text(data, path), path)


def _rows(array: np.ndarray[Any, Any]) -> list[str]:
    return ["[" + ", ".join(str(int(v)) for v in row) + "]" for row in array]


def write_yaml(structure: Structure) -> bytes:
    """Rows as flow sequences, so the height map stays readable."""
    lines = [f"name: {json.dumps(structure.name, ensure_ascii=False)}"]
    if structure.description:
        lines.append(f"description: {json.dumps(structure.description, ensure_ascii=False)}")
    lines.append("heights:")
    lines += [f"  - {r}" for r in _rows(structure.heights)]
    if structure.temporary is not None:
        lines.append("temporary:")
        lines += [f"  - {r}" for r in _rows(structure.temporary)]
    if structure.entry is not None:
        lines.append(f"entry: [{structure.entry[0]}, {structure.entry[1]}]")
    return ("\n".join(lines) + "\n").encode("utf-8")


def write_json(structure: Structure) -> bytes:
    fields = [f'  "name": {json.dumps(structure.name, ensure_ascii=False)}']
    if structure.description:
        fields.append(f'  "description": {json.dumps(structure.description, ensure_ascii=False)}')
    fields.append('  "heights": [\n' + ",\n".join(f"    {r}" for r in _rows(structure.heights))
                  + "\n  ]")
    if structure.temporary is not None:
        fields.append('  "temporary": [\n'
                      + ",\n".join(f"    {r}" for r in _rows(structure.temporary)) + "\n  ]")
    if structure.entry is not None:
        fields.append(f'  "entry": [{structure.entry[0]}, {structure.entry[1]}]')
    return ("{\n" + ",\n".join(fields) + "\n}\n").encode("utf-8")
