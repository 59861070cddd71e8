"""What the verifier says: violations of named rules, and the verdict.

>>> v = Violation("E607", "height-step", "step of 2", [(0, 0), (1, 0)])
>>> report = VerifyReport.from_violations([v], states_explored=0, seconds=0.0, exhaustive=False)
>>> report.verdict, report.is_safe
('unsafe', False)
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Literal

from termesc.structure import Site

Verdict = Literal["safe", "unsafe", "budget_exhausted"]

#: The rule each verification code stands for (names used in messages and JSON).
RULES: dict[str, str] = {
    "E601": "adjacent-edges",
    "E602": "coverage",
    "E603": "acyclic",
    "E604": "entry",
    "E605": "exits",
    "E606": "reachable",
    "E607": "height-step",
    "E608": "trench",
    "E609": "no-sandwich",
    "E610": "deadlock",
    "E611": "final-state",
    "E612": "simple-path",
    "E613": "state-budget",
    "E614": "removal-path",
    "E615": "removal-walkable",
    "E616": "removal-permanent-walkable",
    "E617": "removal-drain",
    "E618": "premature-switch",
    "E619": "strand",
    "E620": "reattachment-loop",
    "E621": "permanent-taken",
    "E622": "removal-end-state",
    "E623": "removal-way-out",
    "E624": "entry-way-in",
    "E640": "stage-end-state",
    "E641": "stage-direction",
    "E650": "sweep-route",
    "E651": "walkable-later",
    "E652": "waiting-cycle",
    "E653": "phase-switch",
    "E654": "marker-entry",
    "E655": "removal-start",
    "E660": "switch-deadlock",
    "E661": "wrong-stage-block",
    "E662": "pair-end-state",
}


def _site_list(sites: list[Site] | None) -> list[list[int]] | None:
    return None if sites is None else [[int(x), int(y)] for x, y in sites]


@dataclass(frozen=True)
class Violation:
    """One broken rule: its code, rule name, a message, the sites concerned.

    ``witness`` is the attachment sequence (sites, in order, from the start state) that leads to
    the failure; only the exhaustive explorer gives one. ``events`` is the same for the explorer
    of explicit robots (:mod:`termesc.verify.phases`): what each robot did, in order.
    """

    code: str
    rule: str
    message: str
    sites: list[Site] = field(default_factory=list)
    witness: list[Site] | None = None
    events: list[str] | None = None

    def render(self) -> str:
        where = " ".join(f"({x},{y})" for x, y in self.sites)
        text = f"error[{self.code}] {self.rule}: {self.message}"
        if where:
            text += f" [sites {where}]"
        return text

    def to_json(self) -> dict[str, Any]:
        return {
            "code": self.code,
            "rule": self.rule,
            "message": self.message,
            "sites": _site_list(self.sites),
            "witness": _site_list(self.witness),
            **({"events": list(self.events)} if self.events is not None else {}),
        }


@dataclass(frozen=True)
class VerifyReport:
    """The verdict on one structpath: safe, unsafe (with violations) or budget exhausted."""

    is_safe: bool
    verdict: Verdict
    violations: list[Violation]
    states_explored: int
    seconds: float
    exhaustive: bool
    #: violations left out of ``violations`` per code (only the first few are kept)
    omitted: dict[str, int] = field(default_factory=dict)
    #: how every order was covered when ``exhaustive``: "states" or "confluence"
    method: str = "states"
    #: for a structpath with a removal plan: its hand-over, paths, and the states explored per
    #: number of robots (``{"handover", "paths", "robots", "states"}``); None without a plan
    removal: dict[str, Any] | None = None
    #: for a staged structpath (format 1.2): the stages, hand-over and per-stage counts
    stages: dict[str, Any] | None = None
    #: method "auto": the states enumerated before they outgrew the budget and confluence
    #: decided instead (None: enumeration was enough, or another method was asked for)
    enumerated_states: int | None = None

    @classmethod
    def from_violations(cls, violations: list[Violation], *, states_explored: int,
                        seconds: float, exhaustive: bool, budget_exhausted: bool = False,
                        omitted: dict[str, int] | None = None,
                        method: str = "states",
                        removal: dict[str, Any] | None = None,
                        stages: dict[str, Any] | None = None,
                        enumerated_states: int | None = None) -> VerifyReport:
        verdict: Verdict
        if violations:
            verdict = "unsafe"
        elif budget_exhausted:
            verdict = "budget_exhausted"
        else:
            verdict = "safe"
        return cls(verdict == "safe", verdict, violations, states_explored, seconds,
                   exhaustive, dict(omitted or {}), method, removal, stages, enumerated_states)

    def to_json(self) -> dict[str, Any]:
        return {
            "verdict": self.verdict,
            "is_safe": self.is_safe,
            "exhaustive": self.exhaustive,
            "method": self.method if self.exhaustive else None,
            "states_explored": self.states_explored,
            "seconds": round(self.seconds, 6),
            "violations": [v.to_json() for v in self.violations],
            "omitted": dict(self.omitted),
            **({"enumerated_states": self.enumerated_states}
               if self.enumerated_states is not None else {}),
            **({"removal": self.removal} if self.removal is not None else {}),
            **({"stages": self.stages} if self.stages is not None else {}),
        }
