"""Staged structpaths (format 1.2): an ordered list of stages and its JSON form.

A stage either builds, from the heights the stage before it left, over a structpath of its own
(the sites it raises and finished sites robots walk over), or removes blocks along removal
paths down to the heights it leaves. Robots pass from one stage to the next by the plan's
hand-over: the sensed rule of docs/handover.md (format 1.3: an immediate switch or a sweep
between each two stages, read from a station of pads beside the marker), or the barrier
(format 1.2, docs/stages.md). The compiler writes these with :func:`dumps_staged`; the
verifier reads them with a parser of its own (:mod:`termesc.verify.stages`).

>>> from termesc.structure import Structure
>>> s = Structure.from_rows([[1, 1]])
>>> one = Stage("path", (((1, 0), 1),), entry=(0, 0), exits=((1, 0),),
...             edges=(((0, 0), (1, 0)),), path=((0, 0), (1, 0)))
>>> dumps_staged(StagedStructpath(s, (one,))).splitlines()[2]
'  "format_version": "1.2",'
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from termesc.collector import gc_paused
from termesc.plans.structpath import FORMAT, CompilerInfo, Edge
from termesc.structure import Site, Structure

FORMAT_VERSION_STAGES = "1.2"
#: Staged structpaths with the sensed hand-over (docs/handover.md).
FORMAT_VERSION_SENSED = "1.3"
#: The switches between two stages under the sensed hand-over.
SWITCHES = ("immediate", "sweep")


@dataclass(frozen=True)
class Handover:
    """How robots pass from stage to stage: ``rule`` "sensed" with one switch per boundary
    (``switches[k]`` between stage ``k + 1`` and ``k + 2``), or "barrier"."""

    rule: str = "barrier"
    switches: tuple[str, ...] = ()

    @property
    def pads(self) -> int:
        """Pads of the signal station beside the marker: two per sweep."""
        return 2 * self.switches.count("sweep")

    def to_json(self) -> str | dict[str, Any]:
        if self.rule == "barrier":
            return "barrier"
        return {"rule": self.rule, "switches": list(self.switches),
                "station": {"pads": self.pads}}


@dataclass(frozen=True)
class Stage:
    """One stage: its kind ("path", "graph" or "removal"), the height it leaves at each site it
    changes, and its structpath (a build) or removal paths (a removal)."""

    kind: str
    heights: tuple[tuple[Site, int], ...]
    entry: Site | None = None
    exits: tuple[Site, ...] = ()
    edges: tuple[Edge, ...] = ()
    path: tuple[Site, ...] | None = None
    routes: tuple[tuple[Site, ...], ...] = ()
    #: what the stage does, for people ("level 3: part 2 of 4")
    label: str = ""

    @property
    def is_build(self) -> bool:
        return self.kind != "removal"

    def to_json(self) -> dict[str, Any]:
        doc: dict[str, Any] = {"kind": self.kind}
        if self.label:
            doc["label"] = self.label
        doc["heights"] = [[x, y, h] for (x, y), h in self.heights]
        if self.is_build:
            assert self.entry is not None
            doc["entry"] = list(self.entry)
            doc["exits"] = [list(e) for e in self.exits]
            doc["edges"] = [[list(a), list(b)] for a, b in self.edges]
            if self.path is not None:
                doc["path"] = [list(s) for s in self.path]
        else:
            doc["paths"] = [{"entry": list(r[0]), "exit": list(r[-1]),
                             "path": [list(s) for s in r]} for r in self.routes]
        return doc


@dataclass(frozen=True, eq=False)
class StagedStructpath:
    """The stages that build ``structure`` (its permanent heights), in order."""

    structure: Structure
    stages: tuple[Stage, ...]
    compiler: CompilerInfo | None = None
    handover: Handover = field(default_factory=Handover)
    #: what the compiler found on the way (per stage counts, the levels, scaffolds)
    notes: dict[str, Any] = field(default_factory=dict)
    #: where the design's cell (0, 0) lies in this plan's grid, when the grid grew (room for
    #: staircases or a marker beside the design)
    offset: tuple[int, int] = (0, 0)

    @property
    def kind(self) -> str:
        return "stages"

    @property
    def entry(self) -> Site | None:
        """The first stage's entry, where the marker block stands."""
        return self.stages[0].entry if self.stages else None

    def heights_after(self) -> list[np.ndarray]:
        """The heights each stage leaves, in order (the first starts with the marker)."""
        current = np.zeros_like(self.structure.heights)
        if self.entry is not None:
            current[self.entry[1], self.entry[0]] = 1
        out = []
        for stage in self.stages:
            current = current.copy()
            for (x, y), h in stage.heights:
                current[y, x] = h
            out.append(current)
        return out

    @property
    def temporary_blocks(self) -> int:
        """Blocks placed that the design does not keep (scaffolds and staircases)."""
        placed = 0
        before = np.zeros_like(self.structure.heights)
        if self.entry is not None:
            before[self.entry[1], self.entry[0]] = 1  # the marker is there from the start
        for after in self.heights_after():
            placed += int(np.clip(after - before, 0, None).sum())
            before = after
        return placed + 1 - int(self.structure.heights.sum()) if self.entry else placed

    def to_json(self, *, include_time: bool = True) -> dict[str, Any]:
        s = self.structure
        sensed = self.handover.rule == "sensed" or self.offset != (0, 0)
        version = FORMAT_VERSION_SENSED if sensed else FORMAT_VERSION_STAGES
        embedded: dict[str, Any] = {"name": s.name, "width": s.width, "depth": s.depth}
        if self.offset != (0, 0):
            embedded["offset"] = list(self.offset)
        embedded["heights"] = s.heights.tolist()
        doc: dict[str, Any] = {
            "format": FORMAT,
            "format_version": version,
            "structure": embedded,
            "kind": "stages",
            "handover": self.handover.to_json(),
            "stages": [stage.to_json() for stage in self.stages],
        }
        if self.compiler is not None:
            doc["compiler"] = self.compiler.to_json(include_time=include_time)
        return doc


def _sites_text(sites: list[list[int]], indent: str) -> str:
    if not sites:
        return "[]"
    return "[\n" + ",\n".join(f"{indent}  [{x}, {y}]" for x, y in sites) + f"\n{indent}]"


def _stage_text(doc: dict[str, Any]) -> str:
    """One stage (its JSON object) as JSON text: short arrays on one line, long ones a row
    per item."""
    parts = []
    ind = "      "
    for key, value in doc.items():
        if key == "heights":
            rows = ",\n".join(f"{ind}  [{x}, {y}, {h}]" for x, y, h in value)
            parts.append(f'{ind}"heights": [\n{rows}\n{ind}]' if value else f'{ind}"heights": []')
        elif key == "edges":
            rows = ",\n".join(f"{ind}  [[{a[0]}, {a[1]}], [{b[0]}, {b[1]}]]" for a, b in value)
            parts.append(f'{ind}"edges": [\n{rows}\n{ind}]' if value else f'{ind}"edges": []')
        elif key in ("exits", "path"):
            parts.append(f'{ind}"{key}": {_sites_text(value, ind)}')
        elif key == "paths":
            items = []
            for route in value:
                items.append(f'{ind}  {{"entry": {json.dumps(route["entry"])}, "exit": '
                             f'{json.dumps(route["exit"])}, "path": '
                             f'{_sites_text(route["path"], ind + "  ")}}}')
            parts.append(f'{ind}"paths": [\n' + ",\n".join(items) + f"\n{ind}]")
        else:
            parts.append(f"{ind}{json.dumps(key)}: {json.dumps(value)}")
    return "    {\n" + ",\n".join(parts) + "\n    }"


def dumps_staged(staged: StagedStructpath, *, include_time: bool = False) -> str:
    """Deterministic JSON text for a staged structpath (same input, same bytes)."""
    with gc_paused():
        return _staged_text(staged.to_json(include_time=include_time))


def _staged_text(doc: dict[str, Any]) -> str:
    parts = []
    for key, value in doc.items():
        if key == "structure":
            rows = ",\n".join("      [" + ", ".join(map(str, row)) + "]"
                              for row in value["heights"])
            head = ", ".join(f"{json.dumps(k)}: {json.dumps(v)}" for k, v in value.items()
                             if k != "heights")
            parts.append(f'  "structure": {{{head},\n    "heights": [\n{rows}\n    ]}}')
        elif key == "handover" and isinstance(value, dict):
            parts.append(f"  {json.dumps(key)}: {{\"rule\": {json.dumps(value['rule'])}, "
                         f"\"switches\": {json.dumps(value['switches'])}, "
                         f"\"station\": {json.dumps(value['station'])}}}")
        elif key == "stages":
            parts.append('  "stages": [\n' + ",\n".join(_stage_text(s) for s in value)
                         + "\n  ]")
        else:
            parts.append(f"  {json.dumps(key)}: {json.dumps(value)}")
    return "{\n" + ",\n".join(parts) + "\n}\n"
