"""One stage of a staged structpath explored with 1..K explicit robots, every interleaving.

The stage runs alone (the barrier hand-over keeps the stages apart: docs/stages.md), from its
start heights with every robot at the cache: builders climb onto the stage's entry, or, in a
removal stage, removers onto its first removal path. The explorer of
:mod:`termesc.verify.phases` does the rest: sandwiches, strands, permanent blocks taken,
premature switches (a builder that finds the stage complete before it is), and a state from
which the stage's end heights with every robot done can no longer be reached.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

from termesc.structure import OFFSETS, Site
from termesc.verify.phases import PhaseModel, explore_phases
from termesc.verify.report import Violation
from termesc.verify.stages import StageSpec


@dataclass(frozen=True)
class StageExploration:
    """States explored per number of robots, and the first violation found (if any)."""

    robots: int
    states: dict[str, int] = field(default_factory=dict)
    violations: tuple[Violation, ...] = ()
    budget_exhausted: bool = False


def stage_model(stage: StageSpec) -> PhaseModel:
    """The stage as the explorer's model: its sites (with the fixed neighbours of the sites it
    changes, so that a sandwich against them is seen), its heights and paths."""
    start, end = stage.start, stage.end
    depth, width = start.shape
    own: set[Site] = set()
    if stage.is_build:
        assert stage.entry is not None
        own.add(stage.entry)
        for a, b in stage.edges:
            own.update((a, b))
    else:
        for route in stage.routes:
            own.update(route)
    extra: set[Site] = set()
    for x, y in stage.changed():
        for dx, dy in OFFSETS:
            c = (x + dx, y + dy)
            if 0 <= c[0] < width and 0 <= c[1] < depth and c not in own \
                    and max(start[c[1], c[0]], end[c[1], c[0]]) > 0:
                extra.add(c)
    sites = sorted(own | extra, key=lambda c: (c[1], c[0]))

    def at(grid: object, c: Site) -> int:
        return int(grid[c[1], c[0]])  # type: ignore[index]

    if stage.is_build:
        assert stage.entry is not None
        return PhaseModel.build(sites, [at(end, c) for c in sites], [at(end, c) for c in sites],
                                stage.edges, stage.entry, (), (),
                                start=[at(start, c) for c in sites])
    first = stage.routes[0][0]
    return PhaseModel.build(sites, [at(start, c) for c in sites], [at(end, c) for c in sites],
                            (), first, stage.routes, [None] * len(stage.routes),
                            start=[at(start, c) for c in sites], removing_first=True)


def explore_stage(stage: StageSpec, *, robots: int, max_states: int = 1_000_000,
                  progress: Callable[[int], None] | None = None) -> StageExploration:
    """Explore the stage with 1, 2, ... ``robots`` robots; stop at the first violation or when
    the state budget runs out."""
    model = stage_model(stage)
    states: dict[str, int] = {}
    for k in range(1, robots + 1):
        found = explore_phases(model, robots=k, protocol="barrier", max_states=max_states,
                               progress=progress)
        states[str(k)] = found.states_explored
        if found.violations:
            return StageExploration(robots, states, tuple(
                Violation(v.code, v.rule, f"with {k} robot{'s' * (k != 1)}: {v.message}",
                          v.sites, v.witness, v.events) for v in found.violations))
        if found.budget_exhausted:
            return StageExploration(robots, states, (), True)
    return StageExploration(robots, states)
