"""The independent verifier: reads a structpath document and decides whether it is safe.

It never imports the compiler (``termesc.search``, ``termesc.structpath``): it has its own
reader (:mod:`termesc.verify.document`), static rules (:mod:`termesc.verify.static`) and
exhaustive explorer of every attachment order (:mod:`termesc.verify.explore`).

>>> from termesc.structure import Structure
>>> doc = {"format": "termesc.structpath", "format_version": "1.0",
...        "structure": {"name": "line", "width": 3, "depth": 1, "heights": [[1, 1, 1]]},
...        "kind": "path", "entry": [0, 0], "exits": [[2, 0]],
...        "edges": [[[0, 0], [1, 0]], [[1, 0], [2, 0]]], "path": [[0, 0], [1, 0], [2, 0]]}
>>> report = verify(None, doc, exhaustive=True)
>>> report.verdict, report.states_explored
('safe', 3)
"""

from __future__ import annotations

import time
from typing import Any

from termesc.callable_module import make_callable
from termesc.structure import Structure
from termesc.verify.document import (
    ParsedStructpath,
    document_for,
    gc_paused,
    load_document,
    locate,
    parse_document,
    read_document,
    validate_schema,
)
from termesc.verify.report import RULES, Verdict, VerifyReport, Violation
from termesc.verify.static import check_static

__all__ = [
    "METHODS",
    "RULES",
    "ParsedStructpath",
    "Verdict",
    "VerifyReport",
    "Violation",
    "document_for",
    "load_document",
    "locate",
    "parse_document",
    "read_document",
    "validate_schema",
    "verify",
    "verify_parsed",
]


#: Static failures after which the attachment process is not defined (no exploration).
STRUCTURAL_CODES = frozenset({"E601", "E602", "E603", "E604", "E605", "E606", "E612"})


#: Ways to check every attachment order: enumerate the states, or decide by confluence.
METHODS = ("states", "confluence")


def verify(structure: Structure | None, document: dict[str, Any], *, exhaustive: bool = False,
           max_states: int = 1_000_000, path: str | None = None,
           progress: Any = None, method: str = "states") -> VerifyReport:
    """Verify a structpath document against ``structure`` (or its embedded one).

    Raises InputError (E402, E403) when the document cannot be read as a structpath for it.
    With ``exhaustive``, every attachment order the robot rule permits is explored as well, up
    to ``max_states`` states, whenever the structpath is a well-formed DAG (no failure of
    :data:`STRUCTURAL_CODES`); an exploration violation carries its witness. ``method``
    "states" enumerates every state (:mod:`termesc.verify.explore`); "confluence" decides the
    same question with one run per site and level (:mod:`termesc.verify.confluence`), far
    beyond the reach of enumeration.
    """
    with gc_paused():
        parsed = parse_document(document, structure, path=path)
        return verify_parsed(parsed, exhaustive=exhaustive, max_states=max_states,
                             progress=progress, method=method)


def verify_parsed(parsed: ParsedStructpath, *, exhaustive: bool = False,
                  max_states: int = 1_000_000, progress: Any = None,
                  method: str = "states") -> VerifyReport:
    """Verify an already parsed structpath (see :func:`verify`)."""
    start = time.perf_counter()
    violations, omitted = check_static(parsed)
    states = 0
    budget_exhausted = False
    explored = exhaustive and not any(v.code in STRUCTURAL_CODES for v in violations)
    if explored:
        # the explorer needs a well-formed DAG; broken height, trench or sandwich rules
        # still leave one, and exploring then finds a witness of what goes wrong
        from termesc.verify.confluence import decide
        from termesc.verify.explore import explore

        if method not in METHODS:
            raise ValueError(f"unknown verification method {method!r}; choose from {METHODS}")
        search = explore if method == "states" else decide
        outcome = search(parsed, max_states=max_states, progress=progress)
        violations = [*violations, *outcome.violations]
        states = outcome.states_explored
        budget_exhausted = outcome.budget_exhausted
    return VerifyReport.from_violations(
        violations, states_explored=states, seconds=time.perf_counter() - start,
        exhaustive=explored, budget_exhausted=budget_exhausted, omitted=omitted,
        method=method)


make_callable(__name__, verify)
