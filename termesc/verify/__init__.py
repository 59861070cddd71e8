"""The independent verifier: reads a structpath document and decides whether it is safe.

It never imports the compiler (``termesc.search``, ``termesc.plans.structpath``): it has its own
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

import dataclasses
import time
from typing import Any

from termesc.callable_module import make_callable
from termesc.collector import gc_paused
from termesc.defaults import ROBOTS
from termesc.structure import Structure
from termesc.verify.document import (
    ParsedStructpath,
    document_for,
    load_document,
    locate,
    parse_document,
    read_document,
    validate_schema,
)
from termesc.verify.report import RULES, Verdict, VerifyReport, Violation
from termesc.verify.static import check_static

__all__ = [
    "DEFAULT_ROBOTS",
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


#: Ways to check every attachment order: enumerate the states, decide by confluence, or
#: enumerate and, where the states outgrow the budget, decide by confluence (``auto``).
METHODS = ("auto", "states", "confluence")
#: Robots explored one by one (1..K) through build, hand-over and removal by default.
DEFAULT_ROBOTS = ROBOTS


def verify(structure: Structure | None, document: dict[str, Any], *, exhaustive: bool = False,
           max_states: int = 1_000_000, path: str | None = None,
           progress: Any = None, method: str = "states", robots: int = DEFAULT_ROBOTS,
           handover: str | None = None) -> VerifyReport:
    """Verify a structpath document against ``structure`` (or its embedded one).

    Raises InputError (E402, E403) when the document cannot be read as a structpath for it.
    With ``exhaustive``, every attachment order the robot rule permits is explored as well, up
    to ``max_states`` states, whenever the structpath is a well-formed DAG (no failure of
    :data:`STRUCTURAL_CODES`); an exploration violation carries its witness. ``method``
    "states" enumerates every state (:mod:`termesc.verify.explore`); "confluence" decides the
    same question with one run per site and level (:mod:`termesc.verify.confluence`), far
    beyond the reach of enumeration; "auto" enumerates, and where the states outgrow
    ``max_states`` decides by confluence instead (the report's ``enumerated_states`` says how
    many were enumerated first).

    A document with a ``removal`` plan (format 1.1) is also checked for its removal rules R0-R3
    and its hand-over (:mod:`termesc.verify.removal`, :mod:`termesc.verify.handover`), and with
    ``exhaustive`` 1, 2, ... ``robots`` explicit robots are explored through build, hand-over
    and removal (:mod:`termesc.verify.phases`) under the document's hand-over protocol, or
    ``handover`` when given.

    A staged structpath (format 1.2, kind "stages") is judged stage by stage
    (:mod:`termesc.verify.stages`); ``method`` and ``handover`` do not apply to it.

    A plan whose grid grew around ``structure`` (format 1.3's ``structure.offset``), or that
    adds temporary blocks to a design that marks none, is checked against the design padded
    into its grid (:mod:`termesc.verify.fit`).
    """
    with gc_paused():
        if structure is not None:
            from termesc.verify.fit import fit_design

            structure = fit_design(structure, document, path=path).structure
        if isinstance(document, dict) and document.get("kind") == "stages":
            from termesc.verify.stages import verify_staged

            return verify_staged(structure, document, exhaustive=exhaustive, robots=robots,
                                 max_states=max_states, path=path, progress=progress)
        parsed = parse_document(document, structure, path=path)
        return verify_parsed(parsed, exhaustive=exhaustive, max_states=max_states,
                             progress=progress, method=method, robots=robots,
                             handover=handover)


def verify_parsed(parsed: ParsedStructpath, *, exhaustive: bool = False,
                  max_states: int = 1_000_000, progress: Any = None,
                  method: str = "states", robots: int = DEFAULT_ROBOTS,
                  handover: str | None = None) -> VerifyReport:
    """Verify an already parsed structpath (see :func:`verify`)."""
    from termesc.verify.handover import handover_violations
    from termesc.verify.removal import HANDOVERS, check_removal

    start = time.perf_counter()
    if handover is not None and parsed.removal is not None:
        if handover not in HANDOVERS:
            raise ValueError(f"unknown hand-over {handover!r}; choose from {HANDOVERS}")
        parsed = dataclasses.replace(
            parsed, removal=dataclasses.replace(parsed.removal, handover=handover))
    violations, omitted = check_static(parsed)
    removal_rules = check_removal(parsed)
    violations += removal_rules
    if not any(v.code in STRUCTURAL_CODES for v in violations) and not any(
            v.code == "E614" for v in removal_rules):
        violations += handover_violations(parsed)
    states = 0
    budget_exhausted = False
    enumerated: int | None = None
    explored = exhaustive and not any(v.code in STRUCTURAL_CODES for v in violations)
    if explored:
        # the explorer needs a well-formed DAG; broken height, trench or sandwich rules
        # still leave one, and exploring then finds a witness of what goes wrong
        from termesc.verify.confluence import decide
        from termesc.verify.explore import explore

        if method not in METHODS:
            raise ValueError(f"unknown verification method {method!r}; choose from {METHODS}")
        search = decide if method == "confluence" else explore
        outcome = search(parsed, max_states=max_states, progress=progress)
        if method == "auto" and outcome.budget_exhausted:
            enumerated = outcome.states_explored
            outcome = decide(parsed, max_states=max_states, progress=progress)
        violations = [*violations, *outcome.violations]
        states = outcome.states_explored
        budget_exhausted = outcome.budget_exhausted
    removal: dict[str, Any] | None = None
    if parsed.removal is not None:
        removal = {"handover": parsed.removal.handover, "paths": len(parsed.removal.routes),
                   "robots": None, "states": {}}
        if explored and not any(v.code == "E614" for v in removal_rules):
            from termesc.verify.phases import PhaseModel, explore_phases

            model = PhaseModel.from_parsed(parsed)
            removal["robots"] = robots
            for k in range(1, robots + 1):
                phase = explore_phases(model, robots=k, protocol=parsed.removal.handover,
                                       max_states=max_states, progress=progress)
                removal["states"][str(k)] = phase.states_explored
                states += phase.states_explored
                budget_exhausted = budget_exhausted or phase.budget_exhausted
                if phase.violations:
                    violations = [*violations, *(dataclasses.replace(
                        v, message=f"with {k} robot{'s' * (k != 1)}: {v.message}")
                        for v in phase.violations)]
                    break
                if phase.budget_exhausted:
                    removal["budget_exhausted_robots"] = k
                    break
    return VerifyReport.from_violations(
        violations, states_explored=states, seconds=time.perf_counter() - start,
        exhaustive=explored, budget_exhausted=budget_exhausted, omitted=omitted,
        method=("confluence" if enumerated is not None else "states") if method == "auto"
        else method, removal=removal, enumerated_states=enumerated)


make_callable(__name__, verify)
