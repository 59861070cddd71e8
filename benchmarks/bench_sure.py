"""The plan by construction on every design of the benchmarks (docs/sure-benchmark.md).

For each design of ``bench_helped.py`` under 2,000 sites and the 64 random designs of
``bench_random_designs.py``: whether it is of the plan by construction's class (docs/helped.md,
"A plan by construction") or which condition it breaks, and where it is, the plan made
directly (``compile_sure``, with the default time limit): its temporary blocks against the
lower bound, stages, sweeps and time; the verifier's verdict; and, where it moves at most
--simulate-max blocks, the build by 10 robots (L = 10, seed 0).

    python benchmarks/bench_sure.py              # writes docs/sure-benchmark.md
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

from bench_helped import designs  # noqa: E402
from bench_random_designs import design  # noqa: E402

from termesc.errors import TermescError  # noqa: E402
from termesc.plans.staged import dumps_staged  # noqa: E402
from termesc.search import verify_staged_result  # noqa: E402
from termesc.search.options import CompileOptions  # noqa: E402
from termesc.search.stages.sure import compile_sure  # noqa: E402
from termesc.simulate import simulate  # noqa: E402
from termesc.structure import Structure  # noqa: E402

ROBOTS = 10
CACHE = 10
#: Blocks moved (permanent ones, and each temporary one twice) up to which a plan is simulated.
SIMULATE_MAX = 30_000
RANDOM = 64


def run_one(structure: Structure, simulate_max: int) -> dict[str, Any]:
    clock = time.perf_counter()
    result = compile_sure(structure, CompileOptions())
    row: dict[str, Any] = {"sites": structure.site_count, "status": result.status,
                           "seconds": time.perf_counter() - clock, "reason": result.reason}
    if result.staged is None:
        return row
    staged = result.staged
    row.update(temporary=staged.temporary_blocks, bound=result.stats["lower_bound"],
               stages=len(staged.stages), sweeps=staged.handover.switches.count("sweep"),
               handover=staged.handover.rule)
    try:
        verify_staged_result(staged, CompileOptions())
        row["verified"] = True
    except TermescError as exc:
        row["verified"] = f"refused: {exc}"
    moved = structure.block_count + 2 * staged.temporary_blocks
    if moved <= simulate_max:
        clock = time.perf_counter()
        report = simulate(json.loads(dumps_staged(staged)), robots=ROBOTS,
                          cache_distance_steps=CACHE, seed=0)
        row.update(sim_steps=report.completion_time_steps, sim_clean=report.is_clean,
                   ends_at_design=(report.stages or {}).get("ends_at_design", False),
                   sim_seconds=time.perf_counter() - clock)
    return row


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--simulate-max", type=int, default=SIMULATE_MAX)
    parser.add_argument("--out", default=str(ROOT / "docs" / "sure-benchmark.md"))
    args = parser.parse_args()
    rows: list[tuple[str, str, dict[str, Any]]] = []
    cases: list[tuple[str, str, Structure | str]] = list(designs(False))
    for seed in range(RANDOM):
        kind, heights = design(seed)
        cases.append(("random", f"seed {seed} ({kind})", Structure(heights=heights)))
    for group, name, structure in cases:
        if isinstance(structure, str):
            continue
        if structure.site_count > 2000:
            rows.append((group, name, {"status": "large", "sites": structure.site_count,
                                       "reason": "over 2,000 sites: fill and carve, and so "
                                                 "this plan, is not tried"}))
            continue
        row = run_one(structure, args.simulate_max)
        rows.append((group, name, row))
        print(f"{group:9} {name:34} {row['status']:8} temp {row.get('temporary', '-')!s:>7} "
              f"stages {row.get('stages', '-')!s:>6} sweeps {row.get('sweeps', '-')!s:>4} "
              f"{row['seconds']:6.2f}s {row.get('verified', '')} sim {row.get('sim_steps', '-')}"
              f" {row.get('ends_at_design', '')} {row['reason'][:90]}", flush=True)
    Path(args.out).write_text(_table(rows, args.simulate_max), encoding="utf-8")


def _table(rows: list[tuple[str, str, dict[str, Any]]], simulate_max: int) -> str:
    found = [r for _, _, r in rows if r["status"] == "found"]
    lines = [
        "# The plan by construction on the benchmarks' designs", "",
        "Written by `benchmarks/bench_sure.py` (one run on the shared machine). Each design "
        "under 2,000 sites of `bench_helped.py` and the 64 random designs of "
        "`bench_random_designs.py`, given to the plan by construction directly "
        "(docs/helped.md#a-plan-by-construction; compile uses it only where fill and carve's "
        "shapes give up). *class*: found, or the condition the design breaks; *temporary*: "
        "blocks placed and taken away, against the lower bound of docs/helped.md; *seconds*: "
        "the plan and its switches; *verified*: the verifier's verdict; *10 robots*: the "
        f"simulated build (L = 10, seed 0), where it moves at most {simulate_max:,} blocks.",
        "",
        "| group | design | sites | class | temporary (bound) | stages | sweeps | seconds "
        "| verified | 10 robots: steps, clean, at design |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for group, name, r in rows:
        if r["status"] == "found":
            sim = (f"{r['sim_steps']:,}, {r['sim_clean']}, {r['ends_at_design']}"
                   if "sim_steps" in r else "not simulated")
            lines.append(f"| {group} | {name} | {r['sites']} | found | {r['temporary']:,} "
                         f"({r['bound']}) | {r['stages']:,} | {r['sweeps']} | "
                         f"{r['seconds']:.2f} | {r['verified']} | {sim} |")
        else:
            why = r["reason"].removeprefix("plan by construction: ")
            lines.append(f"| {group} | {name} | {r['sites']} | {why} | | | | | | |")
    simulated = [r for r in found if "sim_steps" in r]
    clean = sum(1 for r in simulated if r["sim_clean"] and r["ends_at_design"])
    verified = sum(1 for r in found if r["verified"] is True)
    small = sum(1 for _, _, r in rows if r["status"] != "large")
    lines += ["", f"{len(found)} of the {small} designs under 2,000 sites are of the class and "
              "got a plan; "
              f"{verified} of them verified, {len(simulated)} simulated, {clean} of those "
              "built clean to the design."]
    if found:
        lines.append(f"Median time {statistics.median(r['seconds'] for r in found):.2f} s, "
                     f"at most {max(r['seconds'] for r in found):.2f} s.")
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    main()
