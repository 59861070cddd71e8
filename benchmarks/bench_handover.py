"""Benchmark the sensed hand-over against the barrier; writes ``docs/handover-benchmark.md``.

Run from the project root: ``.venv/bin/python benchmarks/bench_handover.py`` (about half an
hour on 2 cores, most of it samurai; ``--quick`` checks the script in a few minutes on small
plans, 10 failure runs each). ``--plan FILE`` (repeatable) benchmarks plan files as they are
(staged structpaths or structpaths with a removal plan, the compiler's sensed plans) instead of
the built-in list. For each plan, with L = 10:

* build time under the barrier and under the sensed rule, in one run each (no outer loop),
  with K = 10 and K = 100 robots: the median over ``--seeds`` seeds, the ratio sensed/barrier,
  the sweeps' share of the sensed run and the median wall time of a run;
* ``--failure-runs`` seeded runs (default 100) with 10 robots under the sensed rule, one robot
  (random, numbered 1-10) taken off at a random step of the clean run's duration: how many
  finish, why the others stopped, and the extra steps against the clean median.

The built-in plans: the staircase samples compiled (format 1.1, rewritten with the sensed
hand-over: one sweep between build and removal); hand-made terraced plans (valid sensed
plans: immediate switches, sweeps, both); samurai's staged plan and the generated walls,
spires and arches of ``termesc.search.stages.examples`` (format 1.2, rewritten as sensed with a
sweep after every stage; their stages do not all enter at the marker, and those entering
elsewhere before the plan's footprint stands the verifier's E654 refuses: robots walk the ring
to those entries from the marker's foot).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import re
import statistics
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from termesc.fileio import atomic_write_text  # noqa: E402
from termesc.formats import load  # noqa: E402
from termesc.plans.staged import dumps_staged  # noqa: E402
from termesc.plans.structpath import dumps  # noqa: E402
from termesc.search import compile_structure  # noqa: E402
from termesc.search.stages.examples import FAMILIES, generated  # noqa: E402
from termesc.simulate import SimulationReport, simulate  # noqa: E402
from termesc.simulate.examples import sensed_document, terraced_plan_document  # noqa: E402
from termesc.structure import Structure  # noqa: E402
from termesc.verify import verify  # noqa: E402

OUT = ROOT / "docs" / "handover-benchmark.md"
PEER = ROOT.parent / "shared" / "benchmarks" / "peer-structures"
L = 10
STAIRCASE_SAMPLES = ["fig1g.hmap", "tower6.hmap", "tower.npy", "tower.vox", "wall_towers.hmap",
                     "structpaths/tower_with_stairs.hmap"]


def staircase_plan(rel: str) -> dict[str, Any] | str:
    """A sample compiled with ``staircase="auto"`` as a sensed removal plan (or why not)."""
    result = compile_structure(load(str(ROOT / "samples" / rel)), staircase="auto",
                               time_limit_s=60)
    if result.structpath is None:
        return f"not compiled: {result.status}: {result.reason[:160]}"
    doc = json.loads(dumps(result.structpath))
    if "removal" not in doc:
        return "no staircase needed"
    return sensed_document(doc)


def staged_plan(structure: Structure) -> dict[str, Any] | str:
    """A structure compiled in stages, rewritten as sensed with a sweep after every stage."""
    result = compile_structure(structure, stages="auto", time_limit_s=600)
    if result.staged is None:
        return f"not compiled: {result.status}: {result.reason[:160]}"
    return sensed_document(json.loads(dumps_staged(result.staged)))


def plans(args: argparse.Namespace) -> list[tuple[str, Callable[[], dict[str, Any] | str]]]:
    """(name, maker) for every plan benchmarked."""
    if args.plan:
        return [(Path(p).name, lambda p=p: json.loads(Path(p).read_text(encoding="utf-8")))
                for p in args.plan]
    found: list[tuple[str, Callable[[], dict[str, Any] | str]]] = []
    samples = STAIRCASE_SAMPLES[:2] if args.quick else STAIRCASE_SAMPLES
    found += [(f"{rel} (staircase)", lambda rel=rel: staircase_plan(rel)) for rel in samples]
    found += [("terraces 12x6, immediate", lambda: terraced_plan_document(12, 6)),
              ("terraces 12x6, sweeps", lambda: terraced_plan_document(12, 6, ["sweep"] * 5)),
              ("terraces 12x6, mixed", lambda: terraced_plan_document(
                  12, 6, ["immediate", "sweep"] * 2 + ["immediate"]))]
    for family in sorted(FAMILIES):
        for copies in ((1, 1),) if args.quick else ((1, 1), (3, 3)):
            name = f"{family} x{copies[0]}x{copies[1]}"
            found.append((name, lambda f=family, c=copies: staged_plan(
                Structure(heights=generated(f, c), name=f"{f} x{c[0]}x{c[1]}"))))
    samurai = PEER / "samurai_small_structure.csv"
    if samurai.is_file() and not args.quick:
        found.append(("samurai_small_structure", lambda: staged_plan(load(samurai))))
    return found


def describe(doc: dict[str, Any]) -> dict[str, Any]:
    """The plan's shape and what the verifier says of it."""
    if doc.get("kind") == "stages":
        kinds = doc["handover"]["switches"] if isinstance(doc["handover"], dict) else []
        marker = doc["stages"][0]["entry"]
        off = sum(1 for s in doc["stages"] if s["kind"] != "removal" and s["entry"] != marker)
        stages = len(doc["stages"])
    else:
        kinds, off, stages = ["sweep"], 0, 2
    report = verify(None, doc)
    codes = sorted({v.code for v in report.violations})
    return {"stages": stages, "sweeps": kinds.count("sweep"),
            "immediate": kinds.count("immediate"), "entries_off_marker": off,
            "verifier": "safe" if report.is_safe else ", ".join(codes)}


def timed(doc: dict[str, Any], **options: Any) -> tuple[SimulationReport, float]:
    clock = time.perf_counter()
    report = simulate(doc, cache_distance_steps=L, **options)
    return report, time.perf_counter() - clock


def compare(doc: dict[str, Any], robots: int, seeds: int) -> dict[str, Any]:
    """Barrier and sensed, ``seeds`` seeds each: medians of steps and wall time."""
    out: dict[str, Any] = {"robots": robots}
    for handover in ("barrier", "sensed"):
        steps: list[int] = []
        walls: list[float] = []
        sweep_steps: list[int] = []
        for seed in range(seeds):
            report, wall = timed(doc, robots=robots, seed=seed, handover=handover)
            if not report.is_clean or report.completion_time_steps is None:
                out[f"{handover}_failed"] = f"seed {seed}: {report.stop_reason}"
                break
            steps.append(report.completion_time_steps)
            walls.append(wall)
            if report.stages is not None:
                sweep_steps.append(report.stages["sweeps"]["steps_total"])
        if len(steps) == seeds:
            out[handover] = int(statistics.median(steps))
            out[f"{handover}_wall_s"] = round(statistics.median(walls), 2)
            if handover == "sensed" and sweep_steps:
                out["sweep_share"] = round(statistics.median(sweep_steps) / out["sensed"], 3)
    if "barrier" in out and "sensed" in out:
        out["ratio"] = round(out["sensed"] / out["barrier"], 3)
    return out


def failures(doc: dict[str, Any], runs: int, clean: int) -> dict[str, Any]:
    """``runs`` sensed runs of 10 robots, one taken off at a random step up to ``clean``."""
    finished: list[int] = []
    reasons: dict[str, int] = {}
    for seed in range(runs):
        rng = np.random.default_rng(10_000 + seed)
        robot = int(rng.integers(1, 11))
        step = int(rng.integers(1, clean + 1))
        report = simulate(doc, robots=10, cache_distance_steps=L, seed=seed,
                          handover="sensed", failures=[(robot, step)])
        if report.is_clean and report.completion_time_steps is not None:
            finished.append(report.completion_time_steps - clean)
        else:
            stall = (report.stages or {}).get("stall") or {}
            why = str(stall.get("reason", report.stop_reason))
            reasons[why] = reasons.get(why, 0) + 1
    out: dict[str, Any] = {"runs": runs, "finished": len(finished), "stopped": reasons}
    if finished:
        out["extra_median"] = int(statistics.median(finished))
        out["extra_max"] = max(finished)
        out["extra_ratio"] = round(1 + statistics.median(finished) / clean, 3)
    return out


def row(name: str, make: Callable[[], dict[str, Any] | str], args: argparse.Namespace
        ) -> dict[str, Any]:
    clock = time.perf_counter()
    doc = make()
    out: dict[str, Any] = {"name": name, "compile_s": round(time.perf_counter() - clock, 1)}
    if isinstance(doc, str):
        out["skipped"] = doc
        return out
    blocks = np.asarray(doc["structure"]["heights"]).sum()
    out.update({"sites": int((np.asarray(doc["structure"]["heights"]) > 0).sum()),
                "blocks": int(blocks), **describe(doc)})
    out["runs"] = [compare(doc, robots, args.seeds) for robots in args.robots]
    ten = next((r for r in out["runs"] if r["robots"] == 10 and "sensed" in r), None)
    if ten is not None and args.failure_runs:
        out["failures"] = failures(doc, args.failure_runs, ten["sensed"])
    return out


def _n(value: Any) -> str:
    return "-" if value is None else f"{value:,}" if isinstance(value, int) else str(value)


def render(rows: list[dict[str, Any]], args: argparse.Namespace, seconds: float) -> str:
    flags = " --quick" if args.quick else ""
    lines = [
        "# The sensed hand-over against the barrier: benchmark",
        "",
        f"Written by `benchmarks/bench_handover.py{flags}` on {platform.machine()}, Python "
        f"{platform.python_version()}, {os.cpu_count()} CPUs, shared with other work "
        f"({time.strftime('%Y-%m-%d')}; {seconds / 60:.0f} minutes). L = {L}. Steps are "
        f"completion times (every robot off, the design standing, no violation), medians "
        f"over {args.seeds} seed(s); both hand-overs run in the same one-run simulator "
        "(docs/simulation.md, \"Plans\"). What the plans are and why: the script's docstring.",
        "",
        "## The plans",
        "",
        "| plan | sites | blocks | stages | sweeps | immediate | entries off the marker | "
        "verifier (sensed) | compile s |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        if "skipped" in r:
            continue
        lines.append(f"| {r['name']} | {r['sites']:,} | {r['blocks']:,} | {r['stages']} | "
                     f"{r['sweeps']} | {r['immediate']} | {r['entries_off_marker']} | "
                     f"{r['verifier']} | {r['compile_s']} |")
    lines += ["", "## Build time, barrier and sensed", "",
              "| plan | robots | barrier steps | sensed steps | sensed / barrier | sweeps' share "
              "of the sensed run | wall s (barrier / sensed) |",
              "|---|---|---|---|---|---|---|"]
    for r in rows:
        for run in r.get("runs", []):
            failed = run.get("barrier_failed") or run.get("sensed_failed")
            lines.append(
                f"| {r['name']} | {run['robots']} | {_n(run.get('barrier'))} | "
                f"{_n(run.get('sensed'))} | {_n(run.get('ratio'))} | "
                f"{_n(run.get('sweep_share'))} | {_n(run.get('barrier_wall_s'))} / "
                f"{_n(run.get('sensed_wall_s'))} |" + (f" did not finish: {failed}" if failed
                                                        else ""))
    lines += ["", "## One of 10 robots taken off at a random step (sensed)", "",
              "| plan | runs | finished | stopped (why) | extra steps, median (max) | "
              "time with the failure / without |", "|---|---|---|---|---|---|"]
    for r in rows:
        f = r.get("failures")
        if not f:
            continue
        why = ", ".join(f"{k} {v}" for k, v in sorted(f["stopped"].items())) or "-"
        lines.append(f"| {r['name']} | {f['runs']} | {f['finished']} | {why} | "
                     f"{_n(f.get('extra_median'))} ({_n(f.get('extra_max'))}) | "
                     f"{_n(f.get('extra_ratio'))} |")
    lines += ["", "## Reading the numbers", "", *reading(rows)]
    skipped = [r for r in rows if "skipped" in r]
    if skipped:
        lines += ["", "Not benchmarked:", ""]
        lines += [f"- {r['name']}: {r['skipped']}" for r in skipped]
    return "\n".join(lines) + "\n"


def reading(rows: list[dict[str, Any]]) -> list[str]:
    """What the tables say, counted from them."""
    out: list[str] = []
    for robots in (10, 100):
        runs = [(r, run) for r in rows for run in r.get("runs", [])
                if run["robots"] == robots and "ratio" in run]
        if not runs:
            continue
        within = [r["name"] for r, run in runs if run["ratio"] <= 1.2]
        above = [f"{r['name']} ({run['ratio']})" for r, run in runs if run["ratio"] > 1.2]
        out.append(f"- K = {robots}: the sensed rule within 1.2x of the barrier on "
                   f"{len(within)} of {len(runs)} plans" + (f"; above it: {', '.join(above)}"
                                                            if above else "") + ".")
    unfinished = [f"{r['name']} (K = {run['robots']})" for r in rows
                  for run in r.get("runs", []) if "barrier_failed" in run
                  or "sensed_failed" in run]
    out.append("- Every run without failures finished at the design with every robot off and "
               "no violation" + ("." if not unfinished else
                                 f", except {', '.join(unfinished)}."))
    fails = [r["failures"] for r in rows if r.get("failures")]
    if fails:
        total = sum(f["runs"] for f in fails)
        done = sum(f["finished"] for f in fails)
        why: dict[str, int] = {}
        for f in fails:
            for k, v in f["stopped"].items():
                why[k] = why.get(k, 0) + v
        out.append(f"- One robot of 10 taken off: {done} of {total} runs finished; the others "
                   "stopped: " + (", ".join(f"{k} {v}" for k, v in sorted(why.items()))
                                  or "none") + ". A robot taken off is harmless to the sensed "
                   "rule except the sweeper between pads A and B (docs/handover.md): the "
                   "others then wait at the station for ever, and the run says so. Under the "
                   "barrier (not measured here) any robot failing before the last stage's "
                   "count stalls the run: the count of K never completes.")
    out.append("- The staged plans of the stage compiler (walls, spires, arches, samurai) are "
               "barrier plans rewritten with a sweep after every stage, and most of their "
               "stages enter away from the marker (E654 where they do so before the footprint "
               "stands): robots walk from the station to "
               "those entries. They measure what sweeps cost, not what the sensed compiler's "
               "plans (immediate switches where the verifier's C3 and C4 allow them) will cost; "
               "the terraced plans show an immediate block beating the barrier.")
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0] if __doc__ else None)
    parser.add_argument("--quick", action="store_true",
                        help="small plans only, one seed, 10 failure runs, K = 10")
    parser.add_argument("--plan", action="append", default=[],
                        help="a plan file to benchmark as it is (repeatable)")
    parser.add_argument("--seeds", type=int, default=None)
    parser.add_argument("--failure-runs", type=int, default=None)
    parser.add_argument("--out", default=str(OUT))
    parser.add_argument("--render", default=None, metavar="LOG",
                        help="write the page again from the JSON lines a run printed")
    args = parser.parse_args(argv)
    args.seeds = args.seeds or (1 if args.quick else 3)
    if args.failure_runs is None:
        args.failure_runs = 10 if args.quick else 100
    args.robots = (10,) if args.quick else (10, 100)
    if args.render:
        lines = Path(args.render).read_text(encoding="utf-8").splitlines()
        rows = [json.loads(line) for line in lines if line.startswith("{")]
        minutes = re.search(r"; (\d+) minutes\)", OUT.read_text(encoding="utf-8")) \
            if OUT.is_file() else None
        atomic_write_text(args.out, render(rows, args, 60 * int(minutes.group(1))
                                           if minutes else 0.0))
        print(f"wrote {args.out}")
        return 0
    clock = time.perf_counter()
    rows = []
    for name, make in plans(args):
        r = row(name, make, args)
        rows.append(r)
        print(json.dumps(r), flush=True)
    atomic_write_text(args.out, render(rows, args, time.perf_counter() - clock))
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
