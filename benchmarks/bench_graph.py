"""Benchmark the graph compiler and write ``docs/performance-graph.md``.

Run from the project root: ``.venv/bin/python benchmarks/bench_graph.py`` (one run, a few
minutes on 2 cores). For every case it times the steps of ``compile_structure(mode="graph")``
one by one, each once:

* *validate*: ``Structure.validate`` (footprint connectivity);
* *graph*: ``compile_graph`` alone (proofs, orientations, the compiler's own exact rule check,
  the Structpath value);
* *verify*: the independent static verifier on the structpath document;
* *document*: ``structpath.to_json(arrays=True)``, the in-memory document ``verify_result``
  hands to the verifier (the values the writer formats; no text round trip).

*total* is the sum: what ``compile_structure(mode="graph")`` costs. The exponent of the growth of
*graph* and of *graph + verify* with the number of sites is fitted on the generated cases that
compiled.
"""

from __future__ import annotations

import argparse
import math
import os
import platform
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from termesc.fileio import atomic_write_text  # noqa: E402
from termesc.formats import load  # noqa: E402
from termesc.search import CompileOptions  # noqa: E402
from termesc.search.graph import compile_graph  # noqa: E402
from termesc.structure import Structure  # noqa: E402
from termesc.verify import verify  # noqa: E402

PEER = ROOT.parent / "shared" / "benchmarks" / "peer-structures"
OUT = ROOT / "docs" / "performance-graph.md"
#: The growth exponent is fitted on cases at least this large: below 20,000 sites the compiler
#: also spends up to 2 s on the two-serpentine design, which would hide the growth.
FIT_MIN_SITES = 50_000


@dataclass(frozen=True)
class Case:
    group: str
    name: str
    make: Callable[[], Structure]
    time_limit_s: float = 60.0
    target_s: float | None = None
    generated: bool = True


def flat(w: int, d: int) -> Structure:
    return Structure(np.ones((d, w), dtype=np.int64), name=f"flat {w}x{d}")


def hills(w: int, d: int, top: int) -> Structure:
    """A plateau rising from 1 at the rim with smooth bumps on it; steps of at most one."""
    ys, xs = np.mgrid[0:d, 0:w]
    rim = np.minimum(np.minimum(xs, w - 1 - xs), np.minimum(ys, d - 1 - ys)).astype(float)
    base = np.minimum(rim / 8.0, top / 2)
    bumps = (top / 2 - 1) * (1 + np.sin(xs / 17.0) * np.sin(ys / 13.0)) / 2
    field = base + bumps * np.minimum(1.0, rim / 24.0)
    grid = 1 + np.floor(field).astype(np.int64)
    return Structure(np.minimum(grid, top), name=f"hills {w}x{d} up to {top}")


def terraces(w: int, d: int, top: int, band: int) -> Structure:
    """Terraces rising by one every ``band`` rows to ``top`` and falling again."""
    rows = [1 + min(top - 1, min(y, d - 1 - y) // band) for y in range(d)]
    return Structure(np.array([[h] * w for h in rows], dtype=np.int64),
                     name=f"terraces {w}x{d} up to {top}")


def courtyard(w: int, band: int) -> Structure:
    grid = np.ones((w, w), dtype=np.int64)
    grid[band:w - band, band:w - band] = 0
    return Structure(grid, name=f"courtyard {w}x{w} band {band}")


def courtyard_entry_top(w: int, band: int) -> Structure:
    s = courtyard(w, band)
    return Structure(s.heights, entry=(w // 2, 0), name=f"{s.name}, entry mid-top")


def plus(arm: int, width: int) -> Structure:
    n = 2 * arm + width
    grid = np.zeros((n, n), dtype=np.int64)
    grid[arm:arm + width, :] = 1
    grid[:, arm:arm + width] = 1
    return Structure(grid, name=f"plus {n}x{n} width {width}")


def cases() -> list[Case]:
    out: list[Case] = []
    for n in (100, 316, 1000):
        out.append(Case("flat", f"{n}x{n}", lambda n=n: flat(n, n),
                        target_s=60.0 if n == 1000 else None))
    for n in (125, 250, 500):
        out.append(Case("hills", f"{n}x{n} up to 8", lambda n=n: hills(n, n, 8),
                        target_s=60.0 if n == 500 else None))
    out.append(Case("terraces", "400x400 up to 8", lambda: terraces(400, 400, 8, 20),
                    target_s=60.0))
    out.append(Case("courtyard", "1000x1000 band 300", lambda: courtyard(1000, 300),
                    target_s=60.0))
    out.append(Case("courtyard", "200x200 band 50, entry mid-top",
                    lambda: courtyard_entry_top(200, 50), time_limit_s=60.0))
    out.append(Case("plus", "arms 300, width 200", lambda: plus(300, 200)))
    if PEER.is_dir():
        for path in sorted(PEER.glob("*.csv")):
            target = {"Castle_small": 1.0, "Vittoria_complete": 10.0}.get(path.stem)
            out.append(Case("peer", path.stem, lambda path=path: load(str(path)),
                            time_limit_s=60.0, target_s=target, generated=False))
    return out


def run_case(case: Case) -> dict[str, Any]:
    structure = case.make()
    start = time.perf_counter()
    structure.validate()
    validate_s = time.perf_counter() - start
    options = CompileOptions(mode="graph", time_limit_s=case.time_limit_s, workers=2)
    start = time.perf_counter()
    result = compile_graph(structure, options)
    graph_s = time.perf_counter() - start
    row: dict[str, Any] = {"case": case, "sites": structure.site_count,
                           "blocks": structure.block_count, "status": result.status,
                           "engine": result.engine, "method": result.stats.get("method", ""),
                           "validate_s": validate_s, "graph_s": graph_s, "verify_s": 0.0,
                           "json_s": 0.0, "verdict": "",
                           "reason": result.reason, "edges": result.stats.get("edges", 0)}
    if result.structpath is None:
        return row
    start = time.perf_counter()
    document = result.structpath.to_json(include_time=False, arrays=True)
    row["json_s"] = time.perf_counter() - start
    exhaustive = structure.block_count <= 40
    start = time.perf_counter()
    report = verify(structure, document, exhaustive=exhaustive)
    row["verify_s"] = time.perf_counter() - start
    row["verdict"] = report.verdict
    return row


def fit_exponent(rows: list[dict[str, Any]], key: Callable[[dict[str, Any]], float]
                 ) -> float | None:
    pts = [(math.log(r["sites"]), math.log(key(r))) for r in rows
           if r["case"].generated and r["status"] == "found" and key(r) > 0
           and r["sites"] >= FIT_MIN_SITES]
    if len(pts) < 3:
        return None
    xs, ys = np.array([p[0] for p in pts]), np.array([p[1] for p in pts])
    slope = float(np.polyfit(xs, ys, 1)[0])
    return slope


def render(rows: list[dict[str, Any]], wall_s: float,
           load: tuple[float, float] | None = None) -> str:
    lines = [
        "# Graph compiler performance",
        "",
        "Written by `benchmarks/bench_graph.py` (do not edit by hand; rerun it). "
        f"Machine: {platform.machine()}, {platform.python_implementation()} "
        f"{platform.python_version()}, 2 shared cores, each step run once. "
        f"Whole run: {wall_s:.0f} s"
        + (f"; load average {load[0]:.2f} at the start, {load[1]:.2f} at the end (other work "
           "shares the machine)." if load is not None else "."),
        "",
        "Columns (seconds): *graph* is `compile_graph` alone; *verify* the independent static "
        "verifier on the document (exhaustive only for <= 40 blocks); *document* the "
        "in-memory document (`to_json(arrays=True)`) that `compile_structure` hands to the "
        "verifier; *total* = validate + graph + document + verify, what "
        "`compile_structure(mode=\"graph\")` costs.",
        "",
        "| group | case | sites | blocks | outcome | how | edges | graph s | verify s | document s "
        "| total s | graph+verify s | target | reason |",
        "|---|---|---:|---:|---|---|---:|---:|---:|---:|---:|---:|---|---|",
    ]
    for r in rows:
        case: Case = r["case"]
        total = r["validate_s"] + r["graph_s"] + r["json_s"] + r["verify_s"]
        core = r["graph_s"] + r["verify_s"]
        target = ""
        if case.target_s is not None:
            met_total = total < case.target_s and r["status"] != "gave_up"
            met_core = core < case.target_s and r["status"] != "gave_up"
            target = (f"< {case.target_s:g} s: total {'met' if met_total else 'missed'}, "
                      f"graph+verify {'met' if met_core else 'missed'}")
        reason = str(r["reason"]).replace("|", "\\|")
        if len(reason) > 300:
            reason = reason[:297] + "..."
        how = f"{r['engine']} {r['method']}".strip()
        verdict = f" ({r['verdict']})" if r["verdict"] else ""
        json_s = f"{r['json_s']:.2f}"
        lines.append(
            f"| {case.group} | {case.name} | {r['sites']:,} | {r['blocks']:,} | "
            f"{r['status']}{verdict} | {how} | {r['edges']:,} | {r['graph_s']:.2f} | "
            f"{r['verify_s']:.2f} | {json_s} | {total:.2f} | {core:.2f} | {target} | "
            f"{reason} |")
    graph_exp = fit_exponent(rows, lambda r: r["graph_s"])
    core_exp = fit_exponent(rows, lambda r: r["graph_s"] + r["verify_s"])
    lines += ["", "## Growth", ""]
    if graph_exp is not None and core_exp is not None:
        lines.append(f"Least-squares fit of log(time) against log(sites) over the generated "
                     f"cases of at least {FIT_MIN_SITES:,} sites that compiled (all by the "
                     f"wavefront): `compile_graph` grows as sites^{graph_exp:.2f}, "
                     f"`compile_graph` plus static verification as sites^{core_exp:.2f}. "
                     "Smaller structures (up to 20,000 sites) also get the two-serpentine "
                     "design; times vary with the load of the shared machine.")
    lines.append("")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--only", default="", help="run only cases whose name contains this")
    parser.add_argument("--out", default=str(OUT))
    args = parser.parse_args(argv)
    load_start = os.getloadavg()[0]
    start = time.perf_counter()
    rows: list[dict[str, Any]] = []
    for case in cases():
        if args.only and args.only not in f"{case.group} {case.name}":
            continue
        row = run_case(case)
        rows.append(row)
        print(f"{case.group:10} {case.name:36} {row['sites']:>9,} {row['status']:10} "
              f"graph {row['graph_s']:7.2f}s verify {row['verify_s']:6.2f}s "
              f"document {row['json_s']:7.2f}s", flush=True)
    text = render(rows, time.perf_counter() - start, (load_start, os.getloadavg()[0]))
    if not args.only:
        atomic_write_text(Path(args.out), text)
    else:
        print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
