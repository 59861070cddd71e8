"""Reading structpath files: JSON errors, schema breaks and mismatches, with codes and places."""

from __future__ import annotations

import copy
import itertools
import json
from pathlib import Path
from typing import Any

import pytest

from termesc.errors import InputError
from termesc.structure import Structure
from termesc.verify import document_for, load_document, locate, parse_document, verify
from termesc.verify.document import FULL_SCHEMA_MAX_ITEMS, validate_schema


def line_doc(n: int = 3) -> dict[str, Any]:
    path = [(x, 0) for x in range(n)]
    return document_for([[1] * n], list(itertools.pairwise(path)), kind="path",
                        path=path, name="line")


def write(tmp_path: Path, text: str, name: str = "sp.json") -> Path:
    target = tmp_path / name
    target.write_text(text, encoding="utf-8")
    return target


def raised(func: Any, *args: Any, **kwargs: Any) -> InputError:
    with pytest.raises(InputError) as info:
        func(*args, **kwargs)
    return info.value


def test_round_trip_of_a_written_document(tmp_path: Path) -> None:
    doc = line_doc()
    loaded = load_document(write(tmp_path, json.dumps(doc, indent=1)))
    assert loaded == doc
    parsed = parse_document(loaded)
    assert parsed.kind == "path" and parsed.entry == (0, 0) and parsed.exits == ((2, 0),)
    assert parsed.path == ((0, 0), (1, 0), (2, 0))
    assert parsed.predecessors[(1, 0)] == ((0, 0),) and parsed.successors[(2, 0)] == ()
    assert parsed.structure.name == "line"


def test_missing_and_unreadable_files(tmp_path: Path) -> None:
    assert raised(load_document, tmp_path / "nope.json").code == "E001"
    assert raised(load_document, tmp_path).code == "E002"
    bad = tmp_path / "latin.json"
    bad.write_bytes(b'{"a": "\xe9"}')
    assert raised(load_document, bad).code == "E004"


def test_bad_json_has_line_and_column(tmp_path: Path) -> None:
    err = raised(load_document, write(tmp_path, '{\n  "format": "termesc.structpath",\n  x\n}'))
    assert err.code == "E401" and err.exit_code == 3
    assert (err.location.line, err.location.col) == (3, 3)
    assert err.render().startswith(f"{tmp_path / 'sp.json'}:3:3: error[E401]")


def test_schema_break_names_pointer_and_line(tmp_path: Path) -> None:
    doc = line_doc()
    doc["edges"][1][0] = [1, -1]
    text = json.dumps(doc, indent=2)
    err = raised(load_document, write(tmp_path, text))
    assert err.code == "E402"
    assert err.details["pointer"] == "/edges/1/0/1"
    assert err.location.line is not None
    assert text.splitlines()[err.location.line - 1].strip().startswith("-1")


@pytest.mark.parametrize("change, pointer", [
    (lambda d: d.update(format="other"), "/format"),
    (lambda d: d.update(format_version="2.0"), "/format_version"),
    (lambda d: d.update(kind="tree"), "/kind"),
    (lambda d: d.pop("path"), "/"),
    (lambda d: d.update(entry=[0]), "/entry"),
    (lambda d: d["structure"].update(width="3"), "/structure/width"),
    (lambda d: d["structure"]["heights"][0].__setitem__(1, 1.5), "/structure/heights/0/1"),
    (lambda d: d.update(extra=1), "/extra"),
    (lambda d: d.update(exits=[]), "/exits"),
])
def test_schema_breaks(change: Any, pointer: str) -> None:
    doc = line_doc()
    change(doc)
    err = raised(parse_document, doc, path="sp.json")
    assert err.code == "E402" and err.details["pointer"] == pointer
    assert err.location.path == "sp.json"


def test_graph_may_not_carry_a_path() -> None:
    doc = line_doc()
    doc["kind"] = "graph"
    assert raised(parse_document, doc).code == "E402"


def test_large_documents_use_the_fast_checks_and_still_find_the_place() -> None:
    n = 50
    rows = [[1] * n for _ in range(n)]
    edges = [((x, y), (x + 1, y)) for y in range(n) for x in range(n - 1)]
    doc = document_for(rows, edges)
    assert n * n > FULL_SCHEMA_MAX_ITEMS
    validate_schema(doc)  # passes
    for where, value, pointer in [
        (("edges", 2000, 1), [True, 0], "/edges/2000/1/0"),
        (("edges", 1500), [[0, 0]], "/edges/1500"),
        (("structure", "heights", 40), [1] * 49 + [-2], "/structure/heights/40/49"),
    ]:
        broken = copy.deepcopy(doc)
        holder: Any = broken
        for key in where[:-1]:
            holder = holder[key]
        holder[where[-1]] = value
        err = raised(validate_schema, broken)
        assert err.code == "E402" and err.details["pointer"] == pointer


def test_mismatch_with_the_structure_is_e403() -> None:
    doc = line_doc()
    err = raised(parse_document, doc, Structure.from_rows([[1, 2, 1]]), path="sp.json")
    assert err.code == "E403" and err.details["pointer"] == "/structure/heights/0/1"
    err = raised(parse_document, doc, Structure.from_rows([[1, 1, 1, 1]]))
    assert err.code == "E403" and err.details["pointer"] == "/structure"
    temp = Structure(heights=[[1, 1, 1]], temporary=[[0, 1, 0]])
    err = raised(parse_document, doc, temp)
    assert err.code == "E403" and "temporary" in err.message
    assert raised(verify, temp, doc).code == "E403"


def test_ragged_or_wrong_sized_embedded_heights_are_e403() -> None:
    doc = line_doc()
    doc["structure"]["heights"] = [[1, 1]]
    assert raised(parse_document, doc).details["pointer"] == "/structure/heights/0"
    doc["structure"]["heights"] = [[1, 1, 1], [1, 1, 1]]
    assert raised(parse_document, doc).details["pointer"] == "/structure/heights"


def test_sites_outside_the_grid_are_e403_with_their_pointer() -> None:
    doc = line_doc()
    doc["edges"][1][1] = [3, 0]
    assert raised(parse_document, doc).details["pointer"] == "/edges/1/1"
    doc = line_doc()
    doc["exits"] = [[2, 5]]
    assert raised(parse_document, doc).details["pointer"] == "/exits/0"
    doc = line_doc()
    doc["entry"] = [9, 0]
    assert raised(parse_document, doc).details["pointer"] == "/entry"


def test_an_edge_written_twice_is_refused_at_its_second_place() -> None:
    doc = line_doc()
    doc["edges"].append(doc["edges"][0])
    err = raised(parse_document, doc)
    assert err.code == "E402" and err.details["pointer"] == "/edges/2"
    assert "edge [[0, 0], [1, 0]] is written twice (first at /edges/0)" in err.message


def test_locate_finds_nested_values() -> None:
    text = '{\n "a": {"b": [10,\n   20, [30]]},\n "c": 1}'
    assert locate(text, ["a", "b", 2, 0]) == (3, 9)
    assert locate(text, ["c"]) == (4, 7)
    assert locate(text, ["zz"]) is None


def test_documents_written_by_the_compiler_are_read() -> None:
    from termesc.plans.structpath import Structpath, dumps  # the test may use it; verify/ may not

    structure = Structure.from_rows([[1, 2, 1]], name="bump")
    text = dumps(Structpath.from_path(structure, [(0, 0), (1, 0), (2, 0)]))
    report = verify(structure, json.loads(text), exhaustive=True)
    assert report.is_safe and report.states_explored > 0


def test_the_collector_is_restored_after_reading(tmp_path: Path) -> None:
    import gc

    good = write(tmp_path, json.dumps(line_doc()), "good.json")
    bad = write(tmp_path, "{", "bad.json")
    assert gc.isenabled()
    load_document(good)
    assert gc.isenabled()
    assert raised(load_document, bad).code == "E401"
    assert gc.isenabled()
    gc.disable()
    try:
        load_document(good)
        assert not gc.isenabled()  # left as the caller had it
    finally:
        gc.enable()


def test_a_pointer_through_a_key_of_other_digits_is_located() -> None:
    """A key "²" passes ``str.isdigit``; read as an array index it crashed the locating of
    an error in the file."""
    from termesc.errors import InputError
    from termesc.verify.document import placed_in_file

    err = InputError("E601", "x", details={"pointer": "/a/²"})
    placed = placed_in_file(err, "x.json", '{"a": {"²": 5}}')
    assert (placed.location.line, placed.location.col) == (1, 13)
