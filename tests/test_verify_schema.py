"""The verifier's own schema check agrees with jsonschema, on lists and on numpy arrays."""

from __future__ import annotations

import copy
import itertools
from typing import Any

import jsonschema
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from termesc.errors import InputError
from termesc.verify import document_for
from termesc.verify.schema import FULL_SCHEMA_MAX_ITEMS, SchemaCheck, schema, validate_schema

VALIDATOR = jsonschema.Draft202012Validator(schema())
CHECK = SchemaCheck(schema())


def line_doc(n: int, kind: str = "path") -> dict[str, Any]:
    path = [(x, 0) for x in range(n)]
    return document_for([[1] * n], list(itertools.pairwise(path)), kind=kind,
                        path=path if kind == "path" else None, name="line")


def nodes(value: Any, where: tuple[Any, ...] = ()) -> list[tuple[Any, ...]]:
    """Every place in a JSON value (as key paths)."""
    found = [where]
    if isinstance(value, dict):
        for k, v in value.items():
            found += nodes(v, (*where, k))
    elif isinstance(value, list):
        for i, v in enumerate(value[:6]):  # a few items of each array are enough
            found += nodes(v, (*where, i))
        if len(value) > 6:
            found += nodes(value[-1], (*where, len(value) - 1))
    return found


JSON_VALUES = st.one_of(
    st.integers(-3, 5000), st.sampled_from([2**64, -1, 0, 1, 4095, 4096, 4097]),
    st.floats(allow_nan=True, allow_infinity=True), st.sampled_from([1.0, 2.0, 0.5, -0.0]),
    st.booleans(), st.none(), st.text(max_size=3),
    st.sampled_from(["termesc.structpath", "1.0", "path", "graph"]),
    st.lists(st.integers(-1, 5), max_size=3),
    st.sampled_from([[], [[0, 0]], [[0, 0], [1, 0]], {}, {"a": 1}, [[1]], [[1.0, 1]], "1.1",
                     [[0, 0], [1, 0], 0.0], [[0, 0], [1, 0], 1], [[0, 0], [1, 0], 1.5]]),
)


def with_chances(doc: dict[str, Any], rows: int) -> dict[str, Any]:
    """``doc`` in format 1.1 with ``rows`` split probability rows (the schema's view only)."""
    doc["format_version"] = "1.1"
    doc["probabilities"] = [[[0, 0], [1, 0], 0.5] if k % 2 else [[0, 0], [0, 1], 0.5]
                            for k in range(rows)]
    return doc


@st.composite
def mutated_documents(draw: st.DrawFn) -> dict[str, Any]:
    n = draw(st.sampled_from([2, 3, FULL_SCHEMA_MAX_ITEMS + 5]))
    doc = line_doc(n, draw(st.sampled_from(["path", "graph"])))
    if draw(st.booleans()):
        doc = with_chances(doc, n)
    for _ in range(draw(st.integers(0, 3))):
        places = nodes(doc)
        where = draw(st.sampled_from(places))
        if not where:
            continue
        holder: Any = doc
        for key in where[:-1]:
            holder = holder[key]
        action = draw(st.sampled_from(["replace", "replace", "delete", "add", "append"]))
        if action == "append" and isinstance(holder[where[-1]], list):
            holder[where[-1]].append(copy.deepcopy(draw(JSON_VALUES)))
        elif action == "replace":
            holder[where[-1]] = copy.deepcopy(draw(JSON_VALUES))
        elif action == "delete" and isinstance(holder, dict):
            del holder[where[-1]]
        elif action == "add" and isinstance(holder, dict):
            holder[draw(st.sampled_from(["extra", "temporary", "description", "path"]))] = \
                copy.deepcopy(draw(JSON_VALUES))
    return doc


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(mutated_documents())
def test_the_interpreter_agrees_with_jsonschema(doc: dict[str, Any]) -> None:
    assert CHECK.valid(doc) == VALIDATOR.is_valid(doc)


@settings(max_examples=80, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(mutated_documents())
def test_refusals_name_the_place_jsonschema_names(doc: dict[str, Any]) -> None:
    errors = list(VALIDATOR.iter_errors(doc))
    if not errors:
        validate_schema(doc)
        return
    with pytest.raises(InputError) as info:
        validate_schema(doc)
    pointers = {"/" + "/".join(map(str, e.absolute_path)) for e in errors}
    pointer = info.value.details["pointer"]
    # the named place is one jsonschema names, or inside it (a key named by its parent)
    assert any(pointer == p or pointer.startswith(p.rstrip("/") + "/") or p == "/"
               for p in pointers) or pointer == "/", (pointer, pointers)


def as_arrays(doc: dict[str, Any]) -> dict[str, Any]:
    out = copy.deepcopy(doc)
    out["structure"]["heights"] = np.asarray(doc["structure"]["heights"], dtype=np.int64)
    for key in ("edges", "exits", "path"):
        if key in doc:
            out[key] = np.asarray(doc[key], dtype=np.int64).reshape(
                (-1, 2, 2) if key == "edges" else (-1, 2))
    return out


@pytest.mark.parametrize("n", [2, 3, FULL_SCHEMA_MAX_ITEMS + 5])
def test_numpy_arrays_are_judged_as_their_lists(n: int) -> None:
    doc = line_doc(n)
    assert CHECK.valid(as_arrays(doc))
    for key, value in [("edges", -1), ("edges", 4096), ("exits", 5000), ("path", -2)]:
        broken = as_arrays(doc)
        broken[key] = broken[key].copy()
        broken[key].flat[-1] = value
        listed = copy.deepcopy(broken)
        listed[key] = broken[key].tolist()
        assert not CHECK.valid(broken) and not VALIDATOR.is_valid(listed)
        with pytest.raises(InputError) as info:
            validate_schema(broken)
        last = len(broken[key]) - 1
        assert info.value.details["pointer"].startswith(f"/{key}/{last}")
    wrong_shape = as_arrays(doc)
    wrong_shape["edges"] = wrong_shape["edges"].reshape(-1, 4)
    assert not CHECK.valid(wrong_shape)
    floats = as_arrays(doc)
    floats["structure"]["heights"] = floats["structure"]["heights"] + 0.5
    assert not CHECK.valid(floats)


def test_an_unknown_keyword_hands_the_document_to_jsonschema() -> None:
    check = SchemaCheck({"type": "array", "uniqueItems": True})
    with pytest.raises(Exception, match="uniqueItems"):
        check.valid([1, 1])


@pytest.mark.parametrize(("key", "index", "value"), [
    ("path", -1, [1, 0, 0]), ("path", 3, [1]), ("path", 5, [True, 0]), ("path", 5, [1.0, 0]),
    ("path", 7, [1.5, 0]), ("edges", 2, [[0, 0], [1, 0], [2, 0]]), ("edges", 4, [[0, 0]]),
    ("edges", 9, [[0, 0], [1, None]]), ("edges", -1, [[0, 0], [4095, 4095]]),
    ("exits", 0, [0, 4096]),
])
def test_items_of_big_arrays_are_judged_as_jsonschema_judges_them(key: str, index: int,
                                                                   value: Any) -> None:
    doc = line_doc(FULL_SCHEMA_MAX_ITEMS + 5)
    doc[key][index] = value
    assert CHECK.valid(doc) == VALIDATOR.is_valid(doc)
    rows = copy.deepcopy(doc)
    rows["structure"]["heights"][0].append(value[0] if isinstance(value[0], int) else 1)
    assert CHECK.valid(rows) == VALIDATOR.is_valid(rows)
