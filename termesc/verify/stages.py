"""Multi-stage construction: reading and judging a staged structpath (format 1.2).

A staged document (``"kind": "stages"``) holds an ordered list of stages. Stage 1 starts from
the empty ground with the marker block on its entry; every later stage starts from the heights
the previous one leaves. A *build* stage (kind "path" or "graph") is a structpath over the
sites robots walk in that stage: they build by the rule of docs/robot-model.md from the start
heights up to the stage's heights, walking over finished sites where they need to. A *removal*
stage (kind "removal") lowers sites along removal paths by Alg. 2 (docs/staircases.md), taking
only blocks above the heights the stage leaves. The last stage must leave the permanent design.

Between stages robots hand over with the barrier of docs/staircases.md: a robot that finds its
stage complete leaves its block at the cache and waits there until every robot has found it
complete, and only then does anyone start the next stage. A builder finds its stage complete
when it walks from the stage's entry to an exit still holding its block and every site it
passed was finished (on a single path, exactly Alg. 2's condition 1); a remover, when it walks
every removal path without seeing a block above the stage's heights. So each stage runs alone,
from its start heights with every robot off the structure, and the plan is safe when every
stage is safe on its own and its trigger cannot fire before it is complete (docs/stages.md).
:mod:`termesc.verify.stage_rules` checks one stage; this module reads the document and checks
the plan.
"""

from __future__ import annotations

import functools
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from termesc.errors import InputError
from termesc.structure import Site, Structure
from termesc.verify.report import RULES, VerifyReport, Violation

IntArray = npt.NDArray[np.int64]

#: The stage kinds: two kinds of build structpath, and removal.
STAGE_KINDS = ("path", "graph", "removal")


@dataclass(frozen=True, eq=False)
class StageSpec:
    """One stage as read: its kind, the heights it starts from and leaves (rows ``[y][x]``),
    and its structpath (build) or removal paths (removal)."""

    index: int
    kind: str
    start: IntArray
    end: IntArray
    entry: Site | None = None
    exits: tuple[Site, ...] = ()
    edges: tuple[tuple[Site, Site], ...] = ()
    path: tuple[Site, ...] | None = None
    probabilities: tuple[float, ...] | None = None
    routes: tuple[tuple[Site, ...], ...] = ()

    @property
    def is_build(self) -> bool:
        return self.kind != "removal"

    @property
    def label(self) -> str:
        return f"stage {self.index + 1}"

    def changed(self) -> list[Site]:
        """The sites this stage changes, in row-major order."""
        ys, xs = np.nonzero(self.start != self.end)
        return list(zip(xs.tolist(), ys.tolist(), strict=True))


@dataclass(frozen=True, eq=False)
class StagePlan:
    """A staged structpath: the permanent design, the stages in order, the hand-over."""

    structure: Structure
    stages: tuple[StageSpec, ...]
    #: "barrier", or "sensed" with ``switches[k]`` ("immediate" or "sweep") between stage
    #: ``k + 1`` and ``k + 2`` (docs/handover.md)
    handover: str = "barrier"
    switches: tuple[str, ...] = ()

    @property
    def marker(self) -> Site | None:
        """The entry of stage 1, where the marker block stands from the start."""
        return self.stages[0].entry if self.stages and self.stages[0].is_build else None

    @property
    def peak(self) -> IntArray:
        """Per cell the greatest height any stage reaches."""
        peak: IntArray = np.max(np.stack([s.end for s in self.stages]), axis=0)
        return peak

    @property
    def temporary_blocks(self) -> int:
        """Blocks placed and taken away again: what the build places beyond the design."""
        placed = sum(int(np.clip(s.end - s.start, 0, None).sum()) for s in self.stages)
        return placed + 1 - int(self.structure.heights.sum())


def is_staged(document: object) -> bool:
    """Whether a parsed JSON document is a staged structpath (kind "stages")."""
    return isinstance(document, dict) and document.get("kind") == "stages"


# -- reading ----------------------------------------------------------------------------------

def _fit(message: str, pointer: str, path: str | None) -> InputError:
    return InputError("E403", f"staged structpath does not fit at {pointer}: {message}",
                      path=path, details={"pointer": pointer})


def _schema(message: str, pointer: str, path: str | None) -> InputError:
    return InputError("E402", f"structpath breaks its schema at {pointer}: {message}",
                      path=path, details={"pointer": pointer})


@functools.cache
def _stage_validator() -> Any:
    """The validator of ``$defs/stage`` of the schema, made once."""
    import jsonschema

    from termesc.verify.schema import schema

    root = schema()
    try:
        stage = _inlined(root["$defs"]["stage"], root["$defs"], frozenset())
    except RecursionError:  # a definition that refers to itself stays a reference
        stage = {**root["$defs"]["stage"], "$defs": root["$defs"]}
    return jsonschema.Draft202012Validator(stage)


def _inlined(node: Any, defs: dict[str, Any], within: frozenset[str]) -> Any:
    """``node`` with each ``{"$ref": "#/$defs/NAME"}`` replaced by that definition, itself
    inlined: the same schema, validated without looking references up (a fifth of the time a
    plan of thousands of stages took to read). RecursionError where a definition refers to
    itself (``within``: the definitions being inlined)."""
    if isinstance(node, list):
        return [_inlined(v, defs, within) for v in node]
    if not isinstance(node, dict):
        return node
    out = {k: _inlined(v, defs, within) for k, v in node.items() if k != "$ref"}
    ref = node.get("$ref")
    if not isinstance(ref, str) or not ref.startswith("#/$defs/"):
        return out if ref is None else {**out, "$ref": ref}
    name = ref[len("#/$defs/"):]
    if name in within:
        raise RecursionError(f"$defs/{name} refers to itself")
    target = _inlined(defs[name], defs, within | {name})
    # a reference beside other keywords applies with them (draft 2020-12)
    return {**out, "allOf": [*out.get("allOf", []), target]} if out else target


def _stage_schema_check(item: Any, k: int, path: str | None) -> None:
    """The stage against ``$defs/stage`` of the schema: jsonschema on a skeleton (the long
    arrays cut to their first item, the removal paths to their first 8, whose sites are cut
    so: no array of a stage needs more than one item), whole-array tests on the arrays, the
    first bad item named."""
    where = f"/stages/{k}"
    if not isinstance(item, dict):
        raise _schema("a stage must be a JSON object", where, path)
    validator = _stage_validator()
    skeleton = {key: (value[:8 if key == "paths" else 1]
                      if key in _LONG and isinstance(value, list) else value)
                for key, value in item.items()}
    if isinstance(skeleton.get("paths"), list):
        skeleton["paths"] = [{**r, "path": r["path"][:1]} if isinstance(r, dict)
                             and isinstance(r.get("path"), list) else r
                             for r in skeleton["paths"]]
    errors = list(validator.iter_errors(skeleton))
    if errors:
        error = max(errors, key=lambda e: len(e.absolute_path))
        pointer = where + "".join(f"/{p}" for p in error.absolute_path)
        message = error.message if len(error.message) <= 200 else error.message[:196] + " ..."
        raise _schema(message, pointer, path)
    _check_arrays(item, where, path)


#: The arrays of a stage that :func:`_check_arrays` checks item by item.
_LONG = frozenset({"exits", "path", "edges", "heights", "probabilities", "paths"})


def _bad_site(value: Any) -> bool:
    if type(value) is not list or len(value) != 2:
        return True
    x, y = value
    return type(x) is not int or type(y) is not int or not (0 <= x <= 4095 and 0 <= y <= 4095)


def _check_arrays(item: dict[str, Any], where: str, path: str | None) -> None:
    """The item rules of the long arrays (sites, edges, height triples, chances)."""
    for key in ("exits", "path"):
        for i, site in enumerate(item.get(key, [])):
            if _bad_site(site):
                raise _schema(f"{site!r} is not a site [x, y]", f"{where}/{key}/{i}", path)
    for i, edge in enumerate(item.get("edges", [])):
        if type(edge) is not list or len(edge) != 2 or any(map(_bad_site, edge)):
            raise _schema(f"{edge!r} is not an edge [[x, y], [x, y]]", f"{where}/edges/{i}",
                          path)
    for i, triple in enumerate(item.get("heights", [])):
        if type(triple) is not list or len(triple) != 3 or any(
                type(v) is not int or v < 0 for v in triple) or triple[2] > 4096:
            raise _schema(f"{triple!r} is not [x, y, height]", f"{where}/heights/{i}", path)
    for i, chance in enumerate(item.get("probabilities", [])):
        if type(chance) not in (int, float) or not 0 < chance <= 1:
            raise _schema(f"{chance!r} is not a number in (0, 1]",
                          f"{where}/probabilities/{i}", path)
    for r, route in enumerate(item.get("paths", [])):
        for i, site in enumerate(route.get("path", [])):
            if _bad_site(site):
                raise _schema(f"{site!r} is not a site [x, y]",
                              f"{where}/paths/{r}/path/{i}", path)


def _site(value: list[int], width: int, depth: int, pointer: str, path: str | None) -> Site:
    x, y = int(value[0]), int(value[1])
    if x >= width or y >= depth:
        raise _fit(f"(x={x}, y={y}) is outside the {width} x {depth} grid", pointer, path)
    return (x, y)


def parse_stage_plan(document: dict[str, Any], structure: Structure | None = None, *,
                     path: str | None = None) -> StagePlan:
    """Read a staged structpath document (E402 for schema breaks, E403 where it does not fit
    its grid or structure). Without ``structure`` the embedded permanent heights are used."""
    from termesc.verify.document import _compare, _grid
    from termesc.verify.schema import validate_schema

    validate_schema(document, path=path)
    embedded = document["structure"]
    width, depth = int(embedded["width"]), int(embedded["depth"])
    heights = _grid(embedded["heights"], width, depth, "heights", path)
    if "temporary" in embedded:
        raise _fit("a staged structpath gives the permanent heights only; temporary blocks "
                   "are the ones its stages place and take away", "/structure/temporary", path)
    if structure is None:
        structure = Structure(heights=heights, name=str(embedded["name"]),
                              description=str(embedded.get("description", "")), source=path)
    else:
        _compare(heights, structure.heights, "heights", path,
                 (str(embedded["name"]), structure.name))
    current = np.zeros((depth, width), dtype=np.int64)
    stages: list[StageSpec] = []
    for k, item in enumerate(document["stages"]):
        _stage_schema_check(item, k, path)
        where = f"/stages/{k}"
        kind = str(item["kind"])
        start = current.copy()
        if k == 0:
            if kind == "removal":
                raise _fit("the first stage must build: nothing stands yet to remove", where,
                           path)
            ex, ey = _site(item["entry"], width, depth, f"{where}/entry", path)
            start[ey, ex] = 1  # the marker block
        end = start.copy()
        seen: set[Site] = set()
        for i, (x, y, h) in enumerate(item["heights"]):
            site = _site([x, y], width, depth, f"{where}/heights/{i}", path)
            if site in seen:
                raise _fit(f"(x={x}, y={y}) is listed twice", f"{where}/heights/{i}", path)
            seen.add(site)
            end[y, x] = h
        spec = StageSpec(k, kind, start, end)
        if kind == "removal":
            routes = tuple(tuple(_site(s, width, depth, f"{where}/paths/{r}/path/{i}", path)
                                 for i, s in enumerate(route["path"]))
                           for r, route in enumerate(item["paths"]))
            for r, route in enumerate(item["paths"]):
                for key, expected in (("entry", routes[r][0]), ("exit", routes[r][-1])):
                    if tuple(route[key]) != expected:
                        raise _fit(f"the {key} {route[key]} is not the path's "
                                   f"{'first' if key == 'entry' else 'last'} site "
                                   f"{list(expected)}", f"{where}/paths/{r}/{key}", path)
            spec = StageSpec(k, kind, start, end, routes=routes)
        else:
            spec = _build_spec(item, spec, width, depth, where, path)
        stages.append(spec)
        current = end
    rule, switches = _handover(document.get("handover", "barrier"), len(stages), path)
    return StagePlan(structure, tuple(stages), rule, switches)


def _handover(value: Any, count: int, path: str | None) -> tuple[str, tuple[str, ...]]:
    """The hand-over rule and its switches; E403 where they do not fit the stages."""
    if not isinstance(value, dict):
        return str(value), ()
    switches = tuple(str(v) for v in value["switches"])
    if len(switches) != count - 1:
        raise _fit(f"{len(switches)} switches for {count} stages: one between each two",
                   "/handover/switches", path)
    pads = int(value["station"]["pads"])
    if pads != 2 * switches.count("sweep"):
        raise _fit(f"the station has {pads} pads for {switches.count('sweep')} sweeps: two "
                   "per sweep", "/handover/station/pads", path)
    return str(value["rule"]), switches


def _build_spec(item: dict[str, Any], spec: StageSpec, width: int, depth: int, where: str,
                path: str | None) -> StageSpec:
    entry = _site(item["entry"], width, depth, f"{where}/entry", path)
    exits = tuple(_site(s, width, depth, f"{where}/exits/{i}", path)
                  for i, s in enumerate(item["exits"]))
    edges: list[tuple[Site, Site]] = []
    seen: set[tuple[Site, Site]] = set()
    for i, (a, b) in enumerate(item["edges"]):
        edge = (_site(a, width, depth, f"{where}/edges/{i}/0", path),
                _site(b, width, depth, f"{where}/edges/{i}/1", path))
        if edge in seen:
            raise _fit(f"the edge {a} -> {b} is listed twice", f"{where}/edges/{i}", path)
        seen.add(edge)
        edges.append(edge)
    route = None
    if spec.kind == "path":
        route = tuple(_site(s, width, depth, f"{where}/path/{i}", path)
                      for i, s in enumerate(item["path"]))
    chances = None
    if "probabilities" in item:
        values = [float(v) for v in item["probabilities"]]
        if len(values) != len(edges):
            raise _fit(f"{len(values)} chances for {len(edges)} edges: one per edge",
                       f"{where}/probabilities", path)
        totals: dict[Site, float] = {}
        for (a, _b), p in zip(edges, values, strict=True):
            totals[a] = totals.get(a, 0.0) + p
        for i, (a, _b) in enumerate(edges):
            if abs(totals[a] - 1.0) > 1e-6:
                raise _fit(f"the chances of the edges out of {list(a)} sum to "
                           f"{totals[a]:.9g}, not 1", f"{where}/probabilities/{i}", path)
        chances = tuple(values)
    return StageSpec(spec.index, spec.kind, spec.start, spec.end, entry, exits, tuple(edges),
                     route, chances)


# -- judging ----------------------------------------------------------------------------------

def _stage_violation(stage: StageSpec, v: Violation) -> Violation:
    return Violation(v.code, v.rule, f"{stage.label} ({stage.kind}): {v.message}", v.sites,
                     v.witness, v.events)


def plan_violations(plan: StagePlan) -> list[Violation]:
    """The rules of the plan as a whole: a first stage that builds from the marker, stages
    that only raise (build) or only lower (removal), the marker kept, and the permanent design
    at the end."""
    found: list[Violation] = []
    final = plan.stages[-1].end
    design = plan.structure.heights
    differ = np.argwhere(final != design)
    if len(differ):
        y, x = (int(v) for v in differ[0])
        found.append(Violation("E640", RULES["E640"],
                               f"the last stage leaves (x={x}, y={y}) at {final[y, x]}, the "
                               f"design has {design[y, x]} ({len(differ)} cell"
                               f"{'s' * (len(differ) != 1)} differ)", [(x, y)]))
    from termesc.verify.sensed import sensed_violations

    found.extend(sensed_violations(plan))
    marker = plan.marker
    for stage in plan.stages:
        wrong = (stage.end < stage.start) if stage.is_build else (stage.end > stage.start)
        for y, x in np.argwhere(wrong)[:4].tolist():
            verb = "lowers" if stage.is_build else "raises"
            found.append(Violation("E641", RULES["E641"],
                                   f"{stage.label} ({stage.kind}) {verb} (x={x}, y={y}) from "
                                   f"{stage.start[y, x]} to {stage.end[y, x]}", [(x, y)]))
        if marker is not None and stage.index < len(plan.stages) - 1 \
                and stage.end[marker[1], marker[0]] != 1:
            found.append(Violation("E641", RULES["E641"],
                                   f"{stage.label} leaves the marker's site {marker} at "
                                   f"{stage.end[marker[1], marker[0]]}: the marker must stay "
                                   "in sight at height 1 until the last stage", [marker]))
    return found


def verify_plan(plan: StagePlan, *, exhaustive: bool = False, robots: int = 3,
                max_states: int = 1_000_000,
                progress: Callable[[int], None] | None = None) -> VerifyReport:
    """Judge a staged structpath: the plan's rules, then every stage on its own.

    Every stage's rules are exact whatever ``exhaustive`` says (docs/stages.md); with
    ``exhaustive``, stages are also explored with 1 to ``robots`` explicit robots through the
    stage and its hand-over (:mod:`termesc.verify.phases`), every interleaving, up to
    ``max_states`` states per stage and number of robots; a plan with the sensed hand-over
    also has each pair of consecutive stages explored through its switch
    (:mod:`termesc.verify.stage_pairs`).
    """
    from termesc.verify.stage_rules import build_stage_violations, removal_stage_violations

    clock = time.perf_counter()
    violations = plan_violations(plan)
    per_stage: list[dict[str, Any]] = []
    states = 0
    budget = False
    failing: set[int] = set()
    for stage in plan.stages:
        found = (build_stage_violations(stage) if stage.is_build
                 else removal_stage_violations(stage))
        info: dict[str, Any] = {"stage": stage.index + 1, "kind": stage.kind,
                                "changed": len(stage.changed()),
                                "blocks": int(np.abs(stage.end - stage.start).sum())}
        if exhaustive and not found and robots > 0:
            from termesc.verify.stage_robots import explore_stage

            explored = explore_stage(stage, robots=robots, max_states=max_states,
                                     progress=progress)
            info["robots"] = explored.robots
            info["states"] = explored.states
            states += sum(explored.states.values())
            budget = budget or explored.budget_exhausted
            found = list(explored.violations)
        violations += [_stage_violation(stage, v) for v in found]
        per_stage.append(info)
        if found:
            failing.add(stage.index)
    pairs = None
    if exhaustive and robots > 0 and plan.handover == "sensed":
        from termesc.verify.stage_pairs import explore_pairs

        pairs, found, count, ran_out = explore_pairs(
            plan, robots=robots, max_states=max_states, skip=frozenset(failing),
            progress=progress)
        violations += found
        states += count
        budget = budget or ran_out
    summary = {"stages": len(plan.stages), "handover": plan.handover,
               "sweeps": plan.switches.count("sweep"),
               "builds": sum(s.is_build for s in plan.stages),
               "removals": sum(not s.is_build for s in plan.stages),
               "temporary_blocks": plan.temporary_blocks, "each": per_stage}
    if pairs is not None:
        summary["pairs"] = pairs
    return VerifyReport.from_violations(
        violations, states_explored=states, seconds=time.perf_counter() - clock,
        exhaustive=exhaustive, budget_exhausted=budget, method="stages", stages=summary)


def verify_staged(structure: Structure | None, document: dict[str, Any], *,
                  exhaustive: bool = False, robots: int = 3, max_states: int = 1_000_000,
                  path: str | None = None,
                  progress: Callable[[int], None] | None = None) -> VerifyReport:
    """Read and judge a staged structpath document (see :func:`verify_plan`)."""
    plan = parse_stage_plan(document, structure, path=path)
    return verify_plan(plan, exhaustive=exhaustive, robots=robots, max_states=max_states,
                       progress=progress)


def stage_item_count(document: dict[str, Any]) -> int:
    """Array entries in the stages (for deciding how hard a document is to check)."""
    total = 0
    for item in document.get("stages", []):
        if isinstance(item, dict):
            total += sum(len(v) for v in item.values() if isinstance(v, list))
            total += sum(len(r.get("path", [])) for r in item.get("paths", [])
                         if isinstance(r, dict))
    return total


def all_sites(plan: StagePlan) -> list[Site]:
    """Every cell some stage raises above 0, row-major."""
    ys, xs = np.nonzero(plan.peak > 0)
    return list(zip(xs.tolist(), ys.tolist(), strict=True))



