"""Arbitrary documents: the verifier answers with a report or an InputError, never a crash."""

from __future__ import annotations

from typing import Any

from hypothesis import given, settings
from hypothesis import strategies as st

from termesc.errors import InputError
from termesc.verify import verify


@st.composite
def documents(draw: st.DrawFn) -> dict[str, Any]:
    width = draw(st.integers(1, 4))
    depth = draw(st.integers(1, 4))
    heights = draw(st.lists(st.lists(st.integers(0, 3), min_size=width, max_size=width),
                            min_size=depth, max_size=depth))
    kind = draw(st.sampled_from(["path", "graph"]))
    # mostly inside the grid, now and then one column or row outside it
    edge = 5 if draw(st.integers(0, 9)) == 0 else 0
    site = st.tuples(st.integers(0, width - 1 + edge // 5),
                     st.integers(0, depth - 1)).map(list)
    doc: dict[str, Any] = {
        "format": "termesc.structpath", "format_version": "1.0",
        "structure": {"name": "fuzz", "width": width, "depth": depth, "heights": heights},
        "kind": kind,
        "entry": draw(site),
        "exits": draw(st.lists(site, min_size=1, max_size=3)),
        "edges": draw(st.lists(st.lists(site, min_size=2, max_size=2), max_size=12)),
    }
    if kind == "path":
        doc["path"] = draw(st.lists(site, min_size=1, max_size=8))
    if draw(st.booleans()):
        doc["structure"]["temporary"] = draw(st.lists(
            st.lists(st.integers(0, 1), min_size=width, max_size=width),
            min_size=depth, max_size=depth))
    return doc


@settings(max_examples=150)
@given(documents())
def test_any_document_gets_a_verdict_or_an_input_error(doc: dict[str, Any]) -> None:
    try:
        report = verify(None, doc, exhaustive=True, max_states=500)
    except InputError as err:
        assert err.code in {"E402", "E403"} and err.exit_code == 3
        return
    assert report.verdict in {"safe", "unsafe", "budget_exhausted"}
    assert report.is_safe == (report.verdict == "safe")
    assert (report.violations == []) == (report.verdict != "unsafe")
    for violation in report.violations:
        assert violation.code.startswith("E6") and violation.sites

