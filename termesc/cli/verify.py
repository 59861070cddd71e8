"""``termesc verify``: decide whether a structpath is safe for a structure."""

from __future__ import annotations

import json
import sys
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import click

from termesc.cli import (
    LazyChoice,
    common_options,
    detail,
    note,
    note_ignored,
    report_errors,
    robots_option,
)
from termesc.cli.info import FORMAT_CHOICE
from termesc.cli.plans import DROP_STEEP
from termesc.cli.reading import note_not_read, reader_arguments, reader_options
from termesc.cli.streams import shown
from termesc.errors import (
    EXIT_GAVE_UP,
    EXIT_OK,
    EXIT_REJECTED,
    REMEDIES,
    InputError,
    UsageError,
)
from termesc.formats.options import ReadOptions

if TYPE_CHECKING:
    from termesc.verify import VerifyReport
    from termesc.verify.fit import DesignFit

#: Robot events of an explicit-robot witness printed in the text report (the end of it).
EVENTS_SHOWN = 15
#: The most explicit robots --robots explores (each one multiplies the states).
MAX_ROBOTS = 8
#: The state budget of an exploration when --max-states is not given.
DEFAULT_MAX_STATES = 1_000_000
#: Stages listed one by one with -v.
DETAIL_STAGES = 20


def _methods() -> tuple[str, ...]:
    from termesc.verify import METHODS

    return METHODS


def _handovers() -> tuple[str, ...]:
    from termesc.verify.removal import HANDOVERS

    return HANDOVERS


def _progress_printer() -> Callable[[int], None] | None:
    """Exploration progress on stderr, only when stderr is a terminal."""
    if not sys.stderr.isatty():
        return None

    def show(states: int) -> None:
        click.echo(f"\rexploring: {states:,} states", err=True, nl=False)

    return show


def _robots_range(most: int) -> str:
    """``1 explicit robot``, ``1 to 3 explicit robots``."""
    return "1 explicit robot" if most == 1 else f"1 to {most} explicit robots"


def _states(count: int) -> str:
    return f"{count:,} state{'s' * (count != 1)}"


def _pairs_text(pairs: list[dict[str, object]] | None) -> str:
    """What the stage-pair explorer covered, for the summary line."""
    if not pairs:
        return ""
    done = [p for p in pairs if p["explored"] == "yes"]
    left = len(pairs) - len(done)
    return (f"; {len(done)} of {len(pairs)} pair(s) of consecutive stages explored through "
            f"their switch" + ((" with 1 robot" if done[0]["robots"] == 1 else
                                 f" with 1 to {done[0]['robots']} robots") if done else "")
            + (f" ({left} left to the static rules: see --json)" if left else ""))


def _text(report: VerifyReport, structpath: str, asked_exhaustive: bool = False) -> str:
    lines: list[str] = []
    how = (f"static rules and every attachment order ({_states(report.states_explored)})"
           if report.exhaustive else "static rules")
    removal = report.removal
    orders = "every attachment order"
    if report.exhaustive and report.method == "confluence":
        orders += " by confluence"
        if report.enumerated_states is not None:
            orders += (f" (the {_states(report.enumerated_states)} enumerated first outgrew "
                       "the state budget)")
        how = f"static rules and {orders} ({_states(report.states_explored)} in the runs)"
    if report.exhaustive and removal is not None and removal.get("robots"):
        how = (f"static rules, {orders}, and build, hand-over and removal with "
               f"{_robots_range(removal['robots'])} ({removal['handover']} hand-over; "
               f"{_states(report.states_explored)} in all)")
    if report.stages is not None:
        st = report.stages
        robots = [e for e in st["each"] if e.get("robots")]
        how = (f"{st['stages']} stages ({st['builds']} builds, {st['removals']} removals), "
               f"{st['handover']} hand-over; each stage's rules decided exactly"
               + (f", and {len(robots)} stage(s) explored with "
                  f"{_robots_range(robots[0]['robots'])} ({_states(report.states_explored)})"
                  if robots else "")
               + _pairs_text(st.get("pairs")))
    elif asked_exhaustive and not report.exhaustive:
        how = ("static rules; not explored: a structural rule fails (edges, coverage, "
               "cycle, entry, exits, reachability or path shape), so there is no process "
               "to explore")
    if report.verdict == "safe":
        lines.append(f"{structpath}: safe ({how}, {report.seconds:.3f} s)")
    elif report.verdict == "budget_exhausted":
        where = (" in the confluence runs" if report.exhaustive and report.method == "confluence"
                 else "")
        lines.append(f"{structpath}: not proven: the static rules hold, but the state budget "
                     f"ran out{where} after {_states(report.states_explored)}")
    else:
        count = len(report.violations) + sum(report.omitted.values())
        lines.append(f"{structpath}: unsafe: {count} violation{'s' * (count != 1)} ({how})")
        for v in report.violations:
            sites = " ".join(f"({x},{y})" for x, y in v.sites)
            lines.append(f"  error[{v.code}] {v.rule}: {v.message}")
            if v.code in REMEDIES:
                lines.append(f"    remedy: {REMEDIES[v.code]}")
            if sites:
                lines.append(f"    sites: {sites}")
            if v.witness is not None:
                steps = " ".join(f"({x},{y})" for x, y in v.witness)
                lines.append(f"    witness ({len(v.witness)} attachments from the start): "
                             f"{steps}")
            if v.events is not None:
                shown = v.events[-EVENTS_SHOWN:]
                tail = (f"; the last {len(shown)} shown, --json has them all"
                        if len(shown) < len(v.events) else "")
                lines.append(f"    witness ({len(v.events)} robot events from the start{tail}):")
                lines.extend(f"      {event}" for event in shown)
        for code, more in sorted(report.omitted.items()):
            lines.append(f"  ... and {more} more error[{code}]")
    return "\n".join(lines)


@click.command()
@click.argument("files", metavar="[STRUCTURE] STRUCTPATH", nargs=-1, required=True,
                type=click.Path(allow_dash=True, path_type=str))
@click.option("--exhaustive", is_flag=True,
              help="Also explore every attachment order the robot rule permits.")
@click.option("--max-states", type=click.IntRange(min=1), default=DEFAULT_MAX_STATES,
              show_default=True,
              help="State budget of the exhaustive exploration.")
@click.option("--method", type=LazyChoice(_methods), default="auto", show_default=True,
              help="How --exhaustive covers every attachment order: enumerate the states "
                   "(states), decide by confluence (one run per site and level, for large "
                   "structures), or enumerate and decide by confluence where the states "
                   "outgrow --max-states (auto).")
@robots_option("With --exhaustive and a removal plan: explore 1 to this many explicit robots "
               "through build, hand-over and removal; on a staged plan, through each stage "
               "and (sensed hand-over) each pair of stages and its switch (0: the static "
               "hand-over rules only).", lowest=0, highest=MAX_ROBOTS)
@click.option("--handover", type=LazyChoice(_handovers), default=None,
              help="Check the removal under this hand-over protocol instead of the one the "
                   "structpath names.")
@click.option("--json", "as_json", is_flag=True, help="Machine-readable JSON alone on stdout.")
@click.option("--format", "fmt", type=FORMAT_CHOICE, default=None,
              help="Force the format of STRUCTURE instead of sniffing it.")
@DROP_STEEP
@common_options
@report_errors
@reader_options
def verify(files: tuple[str, ...], exhaustive: bool, max_states: int,
           method: str, robots: int, handover: str | None, as_json: bool,
           fmt: str | None, drop_steep: bool, reading: ReadOptions) -> None:
    """Check STRUCTPATH against STRUCTURE and the robot rules of the TERMES model.

    STRUCTPATH is a structpath's JSON, or a plan graph (.pkl, the TERMES group's pickled
    networkx.DiGraph, read without unpickling). Without STRUCTURE the plan is checked against
    the heights it holds itself (every structpath and plan graph holds them); with it, those
    heights must also be the design's. Either file may be - to read standard input.
    STRUCTURE is read with the reader options, as compile reads it. A plan whose grid grew
    around the design (room for staircases and a marker) is checked with the design padded
    into its grid where the plan says it lies; temporary blocks the design does not mark are
    the plan's help, checked to come down.

    Exit codes: 0 safe, 1 unsafe (each violation with its rule, sites and witness), 3 the files
    cannot be read or do not fit each other (with --json, also printed on stdout as
    {"error": {...}}), 4 the state budget ran out before a verdict.

    \b
    Examples:
      termesc verify samples/fig1c.hmap fig1c.structpath.json --exhaustive
      termesc compile wall.csv | termesc verify wall.csv - --json
      termesc verify plan.pkl --exhaustive
    """
    from termesc.cli.info import json_errors, read_structure
    from termesc.cli.plans import placed, read_plan
    from termesc.verify import verify as verify_document
    from termesc.verify.fit import fit_design

    if len(files) > 2:
        raise UsageError("E503", f"verify takes [STRUCTURE] STRUCTPATH, not {len(files)} "
                         "files")
    with json_errors(as_json):
        structure = None
        structure_file = None
        if len(files) == 2:
            # a design in several parts is read: compile joins its parts with bridges
            structure = read_structure(files[0], fmt, reading, "STRUCTURE",
                                       parts=True).structure
            structure.validate(connected=False)
            structure_file = shown(files[0])
        structpath_file = shown(files[-1])
        plan = read_plan(files[-1], "STRUCTPATH", design=structure, drop_steep=drop_steep)
        document = plan.document
        if structure is None:
            note_not_read(structpath_file, "plan graph" if plan.structpath else "structpath",
                          reading)
            note_ignored(structpath_file, ("fmt",), "without STRUCTURE")
        _note_ignored(structpath_file, document, exhaustive)
        progress = _progress_printer() if exhaustive else None
        fit = None
        try:
            if structure is not None:
                fit = fit_design(structure, document, path=structpath_file,
                                 schema_checked=plan.text is not None)
                structure = fit.structure
            report = verify_document(structure, document, exhaustive=exhaustive,
                                     max_states=max_states, path=structpath_file,
                                     progress=progress, method=method, robots=robots,
                                     handover=handover)
        except InputError as err:
            raise placed(err, plan, structpath_file) from None
    if progress is not None:
        click.echo("\r\033[K", err=True, nl=False)
    if fit is not None and fit.is_changed:
        note(f"{structpath_file}: note: {_fit_text(fit, document)}")
    if plan.structpath is not None and any(v.code == "E607" for v in report.violations):
        note(f"{structpath_file}: note: robots cannot walk an edge between sites 2 or more "
             "apart in height once both are built; --drop-steep-edges reads the plan graph "
             "without such edges")
    if as_json:
        record = {"structure": structure_file, "structpath": structpath_file,
                  **report.to_json()}
        for violation in record["violations"]:
            if violation["code"] in REMEDIES:
                violation["remedy"] = REMEDIES[violation["code"]]
        if fit is not None and fit.is_changed:
            record["design_fit"] = fit.to_json()
        click.echo(json.dumps(record, indent=2))
    else:
        click.echo(_text(report, structpath_file, exhaustive))
        _details(report, document, structpath_file, max_states)
    if report.verdict == "budget_exhausted":
        if not as_json:
            click.echo(f"{structpath_file}: error[E613]: state budget of {max_states:,} states "
                       f"exhausted before the verdict", err=True)
            hint, options = _budget_way_out(report, max_states, _blocks(document))
            note(f"{structpath_file}: hint: {hint}: "
                 + _command_line(structure_file, structpath_file, fmt,
                                 options + (reader_arguments(reading) if structure_file
                                            else [])))
        sys.exit(EXIT_GAVE_UP)
    sys.exit(EXIT_OK if report.is_safe else EXIT_REJECTED)


def _fit_text(fit: DesignFit, document: dict[str, Any]) -> str:
    """How the plan holds the design, in one line."""
    from termesc.wording import count_text, site_text

    parts = []
    if fit.is_grown:
        width, depth = fit.design_grid
        how = ("as the plan records (structure.offset)" if fit.is_recorded else
               "found by lining up the sites: the plan does not record it")
        parts.append(f"the plan's grid grew to {fit.structure.width} x {fit.structure.depth} "
                     f"around the design's {width} x {depth}; the design's (0,0) lies at "
                     f"{site_text(fit.offset)}, {how}; its permanent heights are the design's")
    if fit.temporary_added:
        removed = ("checked to come down" if document.get("removal") is not None else
                   "but no removal plan: checked for the build only")
        parts.append(f"the plan adds {count_text(fit.temporary_added)} temporary "
                     f"block{'s' * (fit.temporary_added != 1)} the design does not mark, "
                     f"{removed}")
    return "; ".join(parts)


def _note_ignored(structpath: str, document: dict[str, Any], exhaustive: bool) -> None:
    """Notes for the options given that do nothing for this document or without --exhaustive."""
    if not exhaustive:
        note_ignored(structpath, ("max_states", "method", "robots"), "without --exhaustive")
    if document.get("kind") == "stages":
        note_ignored(structpath, ("method", "handover"), "for a staged structpath (format 1.2)")
    elif document.get("removal") is None:
        note_ignored(structpath, ("handover",) + (("robots",) if exhaustive else ()),
                     "for a structpath without a removal plan (no temporary blocks)")


def _budget_way_out(report: VerifyReport, max_states: int, blocks: int
                    ) -> tuple[str, list[str]]:
    """Where the state budget ran out: what gets a verdict, and the options that ask for it
    (a fresh command line: only the options named here)."""
    ran_out_at = (report.removal or {}).get("budget_exhausted_robots")
    same_budget = [] if max_states == DEFAULT_MAX_STATES else ["--max-states", str(max_states)]
    if report.stages is not None:
        # a stage's exploration (or a pair of stages' across its switch) that reached the
        # budget ran out at that many robots
        explorations = [*report.stages.get("each", []), *report.stages.get("pairs", [])]
        ran_out_at = min((int(k) for each in explorations
                          for k, n in (each.get("states") or {}).items()
                          if int(n) >= max_states), default=None)
        if ran_out_at is None:
            return (f"raise --max-states above {max_states:,}",
                    ["--exhaustive", "--max-states", str(10 * max_states)])
    if ran_out_at is not None:
        # 1 .. ran_out_at - 1 robots were explored in full, within this budget
        done = ran_out_at - 1
        return (f"with {ran_out_at} explicit robots the states outgrew the budget; "
                + (f"{f'1 to {done} were' if done > 1 else '1 was'} explored in full, so ask "
                   f"for {done}" if done else
                   "-k 0 checks the hand-over by its static rules alone")
                + f" (or raise --max-states above {max_states:,})",
                ["--exhaustive", "-k", str(done), *same_budget])
    # confluence makes at most one run of at most blocks + 1 states per block, and one more
    need = (blocks + 1) ** 2
    confluence = ["--exhaustive", "--method", "confluence",
                  *(["--max-states", str(need)] if need > DEFAULT_MAX_STATES else [])]
    if report.method == "confluence":
        return (f"the confluence runs outgrew the budget; they need at most {need:,} states "
                f"here ({blocks:,} blocks)", ["--exhaustive", "--method", "confluence",
                                              "--max-states", str(need)])
    return ("--method confluence decides every attachment order with one run per site and "
            "level, without enumerating states", confluence)


def _blocks(document: dict[str, Any]) -> int:
    """Blocks a document's embedded structure holds, permanent and temporary."""
    embedded = document.get("structure") or {}
    total = 0
    for key in ("heights", "temporary"):
        for row in embedded.get(key) or []:
            total += int(sum(row))
    return total


def _command_line(structure: str | None, structpath: str, fmt: str | None,
                  options: list[str]) -> str:
    """The verify command that the hint means, quoted for a POSIX shell."""
    import shlex

    words = ["termesc", "verify", *([structure] if structure else []), structpath, *options]
    if fmt:
        words += ["--format", fmt]
    return " ".join(shlex.quote(w) for w in words)


def _details(report: VerifyReport, document: dict[str, Any], structpath: str,
             max_states: int) -> None:
    """What ``-v`` adds: what was checked, and where the states went."""
    from termesc.wording import site_text, sites_text

    kind = document.get("kind", "graph")
    if kind != "stages":
        exits = document.get("exits") or []
        entry = document.get("entry")
        detail(f"{structpath}: {kind} of {len(document.get('edges') or [])} edges, entry "
               f"{site_text(entry) if entry else 'none'}, exit{'s' * (len(exits) != 1)} "
               f"{sites_text(exits)}")
    if report.exhaustive:
        removal_states = sum((report.removal or {}).get("states", {}).values())
        orders = report.states_explored - removal_states
        how = {"states": "enumerated", "confluence": "decided by confluence",
               "stages": "stage by stage"}.get(report.method, report.method)
        detail(f"{structpath}: attachment orders {how}: {_states(orders)} "
               f"(budget {max_states:,} per exploration)")
        if report.enumerated_states is not None:
            detail(f"{structpath}: enumeration stopped at {_states(report.enumerated_states)}, "
                   "the budget; confluence decided instead")
        per_k = (report.removal or {}).get("states", {})
        if per_k:
            detail(f"{structpath}: build, hand-over and removal with explicit robots: "
                   + ", ".join(f"{k} robot{'s' * (k != '1')} {int(n):,} states"
                               for k, n in per_k.items()))
    if report.stages is not None:
        for each in report.stages.get("each", [])[:DETAIL_STAGES]:
            detail(f"{structpath}: stage {each.get('stage', '?')}: "
                   + ", ".join(f"{key.replace('_', ' ')} {value}" for key, value in each.items()
                               if key != "stage" and not isinstance(value, (dict, list))))
    detail(f"{structpath}: verdict {report.verdict} in {report.seconds:.3f} s")


COMMANDS: list[click.Command] = [verify]
