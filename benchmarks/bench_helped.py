"""Every design termesc reads, compiled with the help it needs (docs/helped-benchmark.md).

The designs: every readable sample, the real meshes of ../shared/benchmarks/meshes (read with
--overhangs fill and, where a mesh is open, --repair), the peer structures of
../shared/benchmarks/peer-structures, and the generated family of :mod:`termesc.designs`.
Each is compiled with the default options (a plain structpath where one exists, else
staircases, bridges and stages), and the plan written is simulated with 10 robots (L = 10,
seed 0) where it holds at most --simulate-max blocks: the report's columns are the outcome, the
temporary blocks against the lower bound, the stages and sweeps, the hand-over, the compile
time, and the simulated build.

    python benchmarks/bench_helped.py            # writes docs/helped-benchmark.md
    python benchmarks/bench_helped.py --quick    # the generated family only, printed
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from termesc.designs import FAMILY  # noqa: E402
from termesc.errors import TermescError  # noqa: E402
from termesc.formats import load  # noqa: E402
from termesc.formats.options import ReadOptions  # noqa: E402
from termesc.search import compile_structure  # noqa: E402
from termesc.structure import Structure  # noqa: E402

SHARED = ROOT.parent / "shared" / "benchmarks"
ROBOTS = 10
CACHE = 10
#: Blocks moved (permanent ones, and each temporary one twice) up to which a plan is simulated:
#: Vittoria's 69,848 take 35 s with 10 robots.
SIMULATE_MAX = 100_000


def designs(quick: bool) -> list[tuple[str, str, Structure | str]]:
    """(group, name, structure or why it was not read)."""
    out: list[tuple[str, str, Structure | str]] = []
    for name, make in FAMILY.items():
        out.append(("generated", name, Structure(heights=make(), name=name)))
    if quick:
        return out
    for path in sorted((ROOT / "samples").iterdir()):
        if path.suffix in (".md", ".py") or path.is_dir():
            continue
        out.append(("samples", path.name, _read(path, ReadOptions())))
    for path in sorted((SHARED / "meshes").glob("*")):
        if path.suffix.lower() in (".md",) or path.name.startswith("LICENSE"):
            continue
        read = _read(path, ReadOptions(overhangs="fill"))
        if isinstance(read, str):
            read = _read(path, ReadOptions(overhangs="fill", repair=True))
        out.append(("meshes", path.name, read))
    for path in sorted((SHARED / "peer-structures").glob("*.csv")):
        out.append(("peer", path.name, _read(path, ReadOptions())))
    return out


def _read(path: Path, options: ReadOptions) -> Structure | str:
    try:
        return load(str(path), options=options, parts=True)
    except TermescError as err:
        return f"{err.code}: {err.message[:80]}"


def run_one(structure: Structure, simulate_max: int) -> dict[str, Any]:
    limit = 60.0 if structure.site_count <= 2000 else 600.0
    clock = time.perf_counter()
    result = compile_structure(structure, time_limit_s=limit)
    row: dict[str, Any] = {"sites": structure.site_count, "blocks": structure.block_count,
                           "status": result.status, "seconds": time.perf_counter() - clock,
                           "reason": result.reason[:160]}
    st = result.stats
    if result.staged is not None:
        staged = result.staged
        kind = {"fill and carve": "fill", "plan by construction": "sure"}.get(st.get("help", ""),
                                                                          "stages")
        row.update(kind=kind, temporary=staged.temporary_blocks,
                   bound=st.get("lower_bound"), stages=len(staged.stages),
                   sweeps=staged.handover.switches.count("sweep"),
                   handover=staged.handover.rule)
        document = json.loads(__import__("termesc.plans.staged", fromlist=["x"]).dumps_staged(
            staged))
    elif result.structpath is not None:
        sp = result.structpath
        row.update(kind=sp.kind, temporary=sp.structure.temporary_count,
                   bound=st.get("lower_bound", 0), stages=1, sweeps=0,
                   handover=sp.removal.handover if sp.removal else "none")
        from termesc.plans.structpath import dumps

        document = json.loads(dumps(sp))
    else:
        return row
    total = structure.block_count + 2 * int(row["temporary"] or 0)
    if total <= simulate_max:
        from termesc.simulate import simulate

        clock = time.perf_counter()
        report = simulate(document, robots=ROBOTS, cache_distance_steps=CACHE, seed=0)
        row.update(sim_steps=report.completion_time_steps, sim_clean=report.is_clean,
                   sim_seconds=time.perf_counter() - clock,
                   ends_at_design=(report.stages or {}).get("ends_at_design", report.is_finished))
        try:
            from termesc.simulate.bounds import structure_bound

            # what the help costs in time: against the bound of the permanent design alone
            bound = structure_bound(structure.heights, robots=ROBOTS,
                                    cache_distance_steps=CACHE).steps
            if bound == 0:
                # no plain structpath to bound (no entry, or sites out of reach): the work
                # alone, a trip to the cache and back per block shared by the robots
                bound = f"{-(-structure.block_count * CACHE // ROBOTS)} (work)"
            row.update(time_bound=bound)
        except Exception as exc:  # a bound that cannot be had is left out
            row.update(time_bound=f"- ({type(exc).__name__})")
    return row


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--quick", action="store_true")
    parser.add_argument("--simulate-max", type=int, default=SIMULATE_MAX)
    parser.add_argument("--out", default=str(ROOT / "docs" / "helped-benchmark.md"))
    args = parser.parse_args()
    rows = []
    for group, name, structure in designs(args.quick):
        if isinstance(structure, str):
            rows.append((group, name, {"status": "unread", "reason": structure}))
            print(f"{group:9} {name:32} not read: {structure}", flush=True)
            continue
        row = run_one(structure, args.simulate_max)
        rows.append((group, name, row))
        print(f"{group:9} {name:32} {row['status']:8} {row.get('kind', '')!s:6} "
              f"temp {row.get('temporary', '-')!s:>6} bound {row.get('bound', '-')!s:>6} "
              f"stages {row.get('stages', '-')!s:>4} sweeps {row.get('sweeps', '-')!s:>4} "
              f"{row.get('handover', '')!s:7} {row['seconds']:7.1f}s "
              f"sim {row.get('sim_steps', '-')} {row.get('ends_at_design', '')} "
              f"{'' if row['status'] == 'found' else row['reason'][:100]}", flush=True)
    if not args.quick:
        Path(args.out).write_text(_table(rows, args.simulate_max), encoding="utf-8")


def _table(rows: list[tuple[str, str, dict[str, Any]]], simulate_max: int) -> str:
    lines = ["# Every design with the help it needs", "",
             "Written by `benchmarks/bench_helped.py` (one run on the shared machine). Each "
             "design compiled with the default options; the plan simulated with "
             f"{ROBOTS} robots, L = {CACHE}, seed 0, where it holds at most {simulate_max:,} "
             "blocks moved. *temporary*: blocks placed and taken away; *bound*: the lower bound of "
             "docs/helped.md; *sweeps*: hand-overs where one robot walks the block's routes "
             "behind the others (docs/handover.md); *kind* fill: the last resort, fill and carve "
             "(docs/helped.md#fill-and-carve).", "",
             "*time bound*: the build-time lower bound of the permanent design alone with the "
             "same robots (docs/throughput.md), so that the last two columns say what the help "
             "costs in time; where the design has no plain structpath to bound (no entry, or "
             "sites out of reach), *(work)* marks the bound of the work alone: every permanent "
             "block needs a trip to the cache and back (L steps), shared by the robots.", "",
             "| group | design | sites | outcome | kind | temporary | bound | stages | sweeps "
             "| hand-over | compile s | simulated steps | time bound | ends at the design |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for group, name, r in rows:
        outcome = r["status"] if r["status"] == "found" else f"{r['status']}: {r['reason']}"
        lines.append(
            f"| {group} | {name} | {r.get('sites', '')} | {outcome} | {r.get('kind', '')} | "
            f"{r.get('temporary', '')} | {r.get('bound', '')} | {r.get('stages', '')} | "
            f"{r.get('sweeps', '')} | {r.get('handover', '')} | "
            f"{r.get('seconds', 0):.1f} | {r.get('sim_steps', '')} | "
            f"{r.get('time_bound', '')} | {r.get('ends_at_design', '')} |")
    found = sum(r["status"] == "found" for _, _, r in rows)
    lines += ["", f"{found} of {len(rows)} designs get a verified plan."]
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    main()
