"""What a simulation run found: completion, per-robot statistics, violations, stuck robots."""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from typing import Any

from termesc.simulate.frames import Frame
from termesc.wording import count_text, ratio_text, site_text

#: Why a run stopped.
FINISHED = "finished"
DEADLOCK = "deadlock"
STALLED = "stalled"
STEP_LIMIT = "step_limit"


@dataclass(frozen=True)
class RobotStats:
    """One robot's totals over the run."""

    robot: int
    trips: int  # times it climbed onto the entry
    blocks_placed: int
    waiting_steps: int  # steps it wanted to act and could not (blocked, yielding, cliff ahead)
    steps_walked: int  # moves on the ground ring and on the structure, climbs and step-downs

    def to_json(self) -> dict[str, Any]:
        return {"robot": self.robot, "trips": self.trips, "blocks_placed": self.blocks_placed,
                "waiting_steps": self.waiting_steps, "steps_walked": self.steps_walked}


@dataclass(frozen=True)
class Violation:
    """A broken rule of the model, seen at ``step``.

    Kinds: ``sandwich`` (a block pushed between two blocks at its level on opposite sides),
    ``step_of_two`` (a height step of 2 or more on an edge before completion), ``over_target``,
    ``deadlock`` (nobody can act) and ``stalled`` (robots move, but the rule holds at no
    unfinished site: nothing can ever be attached).
    """

    kind: str
    step: int
    message: str
    robot: int | None = None
    sites: tuple[tuple[int, int], ...] = ()

    def to_json(self) -> dict[str, Any]:
        return {"kind": self.kind, "step": self.step, "robot": self.robot,
                "sites": [list(s) for s in self.sites], "message": self.message}


@dataclass(frozen=True)
class StuckRobot:
    """A robot that could not act for ``waited_steps`` consecutive steps."""

    robot: int
    step: int  # when it was found stuck
    x: int
    y: int
    is_on_structure: bool
    waited_steps: int
    reason: str

    def to_json(self) -> dict[str, Any]:
        return {"robot": self.robot, "step": self.step, "position": [self.x, self.y],
                "is_on_structure": self.is_on_structure, "waited_steps": self.waited_steps,
                "reason": self.reason}


@dataclass(frozen=True)
class SimulationReport:
    """The outcome of :func:`termesc.simulate.simulate`; :meth:`to_json` leaves frames out."""

    is_finished: bool
    completion_time_steps: int | None
    steps_run: int
    stop_reason: str
    blocks_placed: int
    blocks_expected: int
    robots: tuple[RobotStats, ...]
    violations: tuple[Violation, ...]
    violations_total: int  # violations seen, also those beyond the stored list's cap
    stuck: tuple[StuckRobot, ...]
    seed: int
    parameters: dict[str, Any]
    frames: list[Frame] = field(default_factory=list, compare=False)
    #: Wall-clock seconds; not part of the JSON so that reports are reproducible byte for byte.
    wall_time_s: float = field(default=0.0, compare=False)
    #: Times a robot was found stuck (``stuck`` keeps the first 1000).
    stuck_total: int = 0
    #: Which step loop ran ("compiled" or "python"); both give the same report.
    implementation: str = field(default="python", compare=False)
    #: The structpath's lower bound on completion time (termesc.simulate.bounds), JSON form.
    lower_bound: dict[str, Any] | None = None
    #: For a structpath with a removal plan (format 1.1): build, removal and total steps,
    #: switches and premature switches, strands (see :mod:`termesc.simulate.removal`).
    removal: dict[str, Any] | None = None
    #: For a plan run (staged structpaths, the sensed hand-over, failed robots): per stage its
    #: steps, blocks, stragglers and sweep, the switches, failures and why the run stopped
    #: (see :mod:`termesc.simulate.plan_report`).
    stages: dict[str, Any] | None = None
    #: 1 in a plan run (staged structpaths, the sensed hand-over, failures), whose robots are
    #: numbered from 1 as ``--fail`` numbers them; 0 in the build and removal loops
    robots_numbered_from: int = 0

    @property
    def bound_ratio(self) -> float | None:
        """Completion time over the lower bound (1.0 is the best any run could do)."""
        if self.completion_time_steps is None or not self.lower_bound:
            return None
        steps = int(self.lower_bound["steps"])
        return self.completion_time_steps / steps if steps > 0 else None

    @property
    def is_clean(self) -> bool:
        """Finished with no violation (robots reported stuck for a while may still have got
        going again: in a finished run they are a warning, not a broken rule)."""
        return self.is_finished and self.violations_total == 0

    @property
    def robot_steps(self) -> int:
        """Robots times steps simulated: the unit of the simulator's speed."""
        return self.steps_run * len(self.robots)

    def to_json(self) -> dict[str, Any]:
        return {
            "format": "termesc.simulation",
            "format_version": "1.0",
            "is_finished": self.is_finished,
            "stop_reason": self.stop_reason,
            "completion_time_steps": self.completion_time_steps,
            "lower_bound": None if self.lower_bound is None else {
                **self.lower_bound,
                "ratio": None if self.bound_ratio is None else round(self.bound_ratio, 4)},
            "steps_run": self.steps_run,
            "blocks_placed": self.blocks_placed,
            "blocks_expected": self.blocks_expected,
            "seed": self.seed,
            "parameters": self.parameters,
            "violations_total": self.violations_total,
            "violations": [v.to_json() for v in self.violations],
            "stuck_total": self.stuck_total,
            "stuck": [s.to_json() for s in self.stuck],
            "robots": [r.to_json() for r in self.robots],
            **({"removal": self.removal} if self.removal is not None else {}),
            **({"stages": self.stages} if self.stages is not None else {}),
            **({"robots_numbered_from": 1} if self.robots_numbered_from else {}),
        }

    def dumps(self) -> str:
        """Deterministic JSON text: the same run gives the same bytes."""
        return json.dumps(self.to_json(), indent=2) + "\n"

    def summary(self) -> str:
        """A few human lines about the run."""
        k = len(self.robots)
        head = (f"finished in {count_text(self.completion_time_steps or 0)} steps"
                if self.is_finished
                else f"not finished ({self.stop_reason}) after {count_text(self.steps_run)} steps")
        if self.lower_bound is not None:
            ratio = self.bound_ratio
            head += (f" (lower bound {count_text(self.lower_bound['steps'])}"
                     + (f", {ratio_text(ratio)}" if ratio is not None else "") + ")")
        lines = [f"{self.parameters.get('structure', '')}: {k} robot{'s' * (k != 1)}, "
                 f"L={self.parameters.get('cache_distance_steps')}, seed {self.seed}: {head}",
                 f"blocks placed {count_text(self.blocks_placed)}/"
                 f"{count_text(self.blocks_expected)} (not counting the entry's marker block, "
                 f"there from the start); trips {count_text(sum(r.trips for r in self.robots))}; "
                 f"waiting steps {count_text(sum(r.waiting_steps for r in self.robots))}"]
        if self.removal is not None:
            rm = self.removal
            lines.append(f"{rm['handover']} hand-over: build {rm['build_steps']} steps, removal "
                         f"{rm['removal_steps']}, total {rm['total_steps']}; "
                         f"{rm['blocks_removed']}/{rm['temporary_blocks']} temporary blocks "
                         f"taken; {rm['switches']} switches, {rm['premature_switches']} "
                         f"premature; {rm['robots_retired']}/{len(self.robots)} robots off")
        if self.stages is not None:
            lines.extend(plan_lines(self.stages, k))
        if self.violations_total:
            lines.append(f"{self.violations_total} violation(s):")
            lines.extend(f"  step {v.step}: {v.kind}: {v.message}" for v in self.violations[:10])
        if self.stuck:
            lines.append(f"{len(self.stuck)} stuck robot(s):")
            lines.extend(f"  robot {s.robot} at {site_text((s.x, s.y))} since step "
                         f"{s.step - s.waited_steps}: {s.reason}" for s in self.stuck[:10])
        return "\n".join(lines)


#: A plan's stages are listed one a line in the summary up to this many.
SUMMARY_STAGES = 12


def plan_lines(st: dict[str, Any], robots: int) -> list[str]:
    """The summary lines of a plan run (the report's ``stages``)."""
    lines: list[str] = []
    rule = st["handover"]
    if st["stages"] > 1:
        kinds = st["switches_rule"]
        how = (f" ({kinds.count('sweep')} sweeps, {kinds.count('immediate')} immediate)"
               if rule == "sensed" else "")
        lines.append(
            f"{st['stages']} stages ({st['builds']} builds, {st['removals']} removals), "
            f"{rule} hand-over{how}{' (--handover)' if st['handover_overridden'] else ''}: "
            f"{st['switches']} switches, {st['premature_switches']} premature; "
            f"{st['stragglers_total']} stragglers; ends at the design: "
            f"{'yes' if st['ends_at_design'] else 'no'}; robots off {st['robots_off']}/{robots}")
    sweeps = st["sweeps"]
    if sweeps["count"]:
        lines.append(f"sweeps: {sweeps['done']}/{sweeps['count']} done, {sweeps['steps_total']} "
                     f"steps in all (longest {sweeps['steps_longest']}); "
                     f"{sweeps['robots_waited']} robot waits at the station, "
                     f"{sweeps['waiting_steps']} steps in all")
    if st["entries_off_marker"]:
        lines.append(f"{st['entries_off_marker']} build stages enter away from the marker: "
                     "robots walk the ring to them from the station")
    if 1 < st["stages"] <= SUMMARY_STAGES:
        for row in st["each"]:
            span = ("not done" if row["done_step"] is None else
                    f"done at step {row['done_step']} ({row['since_previous_steps']} steps, "
                    f"{row['steps']} from its first block)")
            text = (f"  stage {row['stage']} ({row['kind']}): {span}; {row['stragglers']} "
                    "stragglers")
            if row["switch_after"]:
                text += f"; then {row['switch_after']}"
            sweep = row.get("sweep")
            if sweep is not None and sweep["began_step"] is not None:
                text += (f" by robot {sweep['sweeper']}, "
                         + (f"{sweep['steps']} steps" if sweep["steps"] is not None
                            else "never finished"))
            lines.append(text)
    for failed in st["robots_failed"]:
        lines.append(f"robot {failed['robot']} failed at step {failed['step']} "
                     f"({failed['mode']}): {failed['where']}"
                     + (" (the sweeper)" if failed["was_sweeper"] else ""))
    if st["stall"] is not None:
        lines.append(f"stopped: {st['stall']['message']}")
    return lines
