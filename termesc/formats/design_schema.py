"""The JSON Schema (2020-12) of YAML/JSON design files.

``grammars/design.schema.json`` is this dictionary written out by
``python -m termesc.formats.design_schema > grammars/design.schema.json``; a test keeps the two
in step. The schema lives in the package so an installed termesc can validate without sources.
"""

from __future__ import annotations

import json
from typing import Any

from termesc.formats._common import MAX_HEIGHT

_GRID: dict[str, Any] = {
    "type": "array",
    "minItems": 1,
    "items": {
        "type": "array",
        "minItems": 1,
        "items": {"type": "integer", "minimum": 0, "maximum": MAX_HEIGHT},
    },
}

SCHEMA: dict[str, Any] = {
    "$schema": "https://json-schema.org/draft/2020-12/schema",
    "$id": "urn:termesc:design",
    "title": "termesc design file",
    "description": (
        "A target structure for TERMES construction: heights[y][x] (rows, y down the page) or "
        "voxel layers (z-slices, bottom first), optional temporary blocks and a fixed entry."
    ),
    "type": "object",
    "properties": {
        "format": {"const": "termesc.design"},
        "name": {"type": "string", "minLength": 1},
        "description": {"type": "string"},
        "heights": {"$ref": "#/$defs/grid",
                    "description": "permanent target heights, one row per y"},
        "temporary": {"$ref": "#/$defs/grid",
                      "description": "temporary blocks on top of each cell, heights' shape"},
        "layers": {
            "type": "array",
            "minItems": 1,
            "description": "z-slices bottom first; '#' block, '+' temporary block, '.' empty",
            "items": {
                "type": "array",
                "minItems": 1,
                "items": {"type": "string", "pattern": "^[#+.]+$"},
            },
        },
        "entry": {
            "type": "array",
            "description": "the fixed entry site [x, y]",
            "prefixItems": [
                {"type": "integer", "minimum": 0},
                {"type": "integer", "minimum": 0},
            ],
            "items": False,
            "minItems": 2,
        },
    },
    "additionalProperties": False,
    "oneOf": [{"required": ["heights"]}, {"required": ["layers"]}],
    "if": {"required": ["layers"]},
    "then": {"not": {"required": ["temporary"]}},
    "$defs": {"grid": _GRID},
}


def dumps() -> str:
    return json.dumps(SCHEMA, indent=2) + "\n"


if __name__ == "__main__":
    print(dumps(), end="")
