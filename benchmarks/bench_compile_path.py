"""Benchmark the single-path compiler and write ``docs/performance.md``.

Run from the project root: ``.venv/bin/python benchmarks/bench_compile_path.py``. Each case is
compiled with ``compile_path`` (the engine time), then its structpath is checked with the
verifier the way ``compile_structure`` does (the verification time); medians of a few repeats.
Hard cases are time-limited so that the whole run stays within a few minutes on 2 cores.
"""

from __future__ import annotations

import argparse
import math
import platform
import statistics
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from termesc.fileio import atomic_write_text  # noqa: E402
from termesc.formats import load  # noqa: E402
from termesc.search import CompileOptions, verify_result  # noqa: E402
from termesc.search.path import compile_path  # noqa: E402
from termesc.structure import Structure  # noqa: E402

PEER = ROOT.parent / "shared" / "benchmarks" / "peer-structures"


@dataclass(frozen=True)
class Case:
    group: str
    name: str
    make: Callable[[], Structure]
    time_limit_s: float = 20.0
    target: str = ""


def flat(w: int, d: int) -> Structure:
    return Structure(np.ones((d, w), dtype=np.int64), name=f"flat {w}x{d}")


def terraced(w: int, d: int, step_rows: int = 3) -> Structure:
    """Heights change only from row to row: up by one every few rows, then down again."""
    rows = [1 + min(y, d - 1 - y) // step_rows for y in range(d)]
    return Structure(np.array([[h] * w for h in rows], dtype=np.int64),
                     name=f"terraced {w}x{d}")


def pyramid(n: int) -> Structure:
    grid = [[1 + min(x, y, n - 1 - x, n - 1 - y) for x in range(n)] for y in range(n)]
    return Structure(np.array(grid, dtype=np.int64), name=f"pyramid {n}x{n}")


def smooth(w: int, d: int, seed: int) -> Structure:
    """Smooth random heights: a sum of low-frequency waves, steps of at most 1, rim at 1."""
    rng = np.random.default_rng(seed)
    ys, xs = np.mgrid[0:d, 0:w]
    field = np.zeros((d, w))
    for _ in range(4):
        fx, fy = rng.uniform(0.02, 0.08, 2)
        phase = rng.uniform(0, 2 * math.pi)
        field += np.sin(2 * math.pi * (fx * xs + fy * ys) + phase)
    field = (field - field.min()) / max(1e-9, float(np.ptp(field))) * min(w, d) / 8
    grid = 1 + np.floor(field).astype(np.int64)
    rim = np.minimum(np.minimum(xs, w - 1 - xs), np.minimum(ys, d - 1 - ys))
    grid = np.minimum(grid, 1 + rim)
    while True:  # lower cells until every step is at most 1 (no cliffs)
        padded = np.pad(grid, 1, constant_values=1 << 30)
        lowest = np.minimum.reduce([padded[:-2, 1:-1], padded[2:, 1:-1],
                                    padded[1:-1, :-2], padded[1:-1, 2:]])
        lowered = np.minimum(grid, lowest + 1)
        if np.array_equal(lowered, grid):
            break
        grid = lowered
    return Structure(grid, name=f"smooth {w}x{d} seed {seed}")


def ell(n: int, arm: int) -> Structure:
    grid = np.ones((n, n), dtype=np.int64)
    grid[:n - arm, arm:] = 0
    return Structure(grid, name=f"L {n}x{n} arm {arm}")


def ring(w: int, d: int, k: int) -> Structure:
    grid = np.ones((d, w), dtype=np.int64)
    grid[k:d - k, k:w - k] = 0
    return Structure(grid, name=f"courtyard {w}x{d} band {k}")


def cliff(w: int, d: int) -> Structure:
    """Two plateaus (1 and 3) with a cliff between them and a ramp (2) on part of the edge."""
    grid = np.ones((d, w), dtype=np.int64)
    grid[:, w // 2:] = 3
    grid[: d // 2, w // 2] = 2
    return Structure(grid, name=f"cliff {w}x{d}")


def tower(w: int) -> Structure:
    grid = np.ones((w, w), dtype=np.int64)
    grid[w // 2, w // 2] = 3
    return Structure(grid, name=f"tower in {w}x{w}")


def blob(n: int, seed: int, hole_share: float = 0.1) -> Structure:
    """A flat shape of 2x2 blocks with random holes (balanced colours, no serpentine)."""
    rng = np.random.default_rng(seed)
    blocks = (rng.random((n // 2, n // 2)) > hole_share).astype(np.int64)
    grid = np.kron(blocks, np.ones((2, 2), dtype=np.int64))
    keep = set(Structure(grid).components[0])
    for y in range(grid.shape[0]):
        for x in range(grid.shape[1]):
            if (x, y) not in keep:
                grid[y, x] = 0
    return Structure(grid, name=f"blob {n}x{n} seed {seed}")


def stepped(n: int, step: int) -> Structure:
    """A pyramid whose levels are ``step`` cells wide."""
    grid = [[1 + min(x, y, n - 1 - x, n - 1 - y) // step for x in range(n)] for y in range(n)]
    return Structure(np.array(grid, dtype=np.int64), name=f"stepped pyramid {n}x{n} step {step}")


def rows(r: list[list[int]], name: str) -> Callable[[], Structure]:
    return lambda: Structure(np.array(r, dtype=np.int64), name=name)


def cases() -> list[Case]:
    out: list[Case] = []
    for n in (10, 30, 50, 100):
        out.append(Case("flat rectangle", f"{n}x{n}", lambda n=n: flat(n, n),
                        target="< 1 s" if n == 100 else ""))
        out.append(Case("terraced rectangle", f"{n}x{n}", lambda n=n: terraced(n, n),
                        target="< 1 s" if n == 100 else ""))
    for n in (6, 10, 14, 30, 100):
        out.append(Case("pyramid", f"{n}x{n}", lambda n=n: pyramid(n),
                        time_limit_s=10.0 if n <= 14 else 15.0,
                        target="proof < 5 s" if n * n <= 200 else ""))
    for n, seed in ((10, 1), (10, 2), (14, 3), (30, 4), (100, 5)):
        out.append(Case("smooth random", f"{n}x{n} seed {seed}",
                        lambda n=n, seed=seed: smooth(n, n, seed), time_limit_s=15.0,
                        target="proof < 5 s" if n * n <= 200 else ""))
    for n, step in ((12, 2), (12, 3), (30, 3), (60, 5)):
        out.append(Case("stepped pyramid", f"{n}x{n} step {step}",
                        lambda n=n, step=step: stepped(n, step), time_limit_s=15.0,
                        target="proof < 5 s" if n * n <= 200 else ""))
    for n, seed in ((20, 1), (20, 2), (20, 4), (40, 1), (40, 2), (60, 3)):
        out.append(Case("flat blob", f"{n}x{n} seed {seed}",
                        lambda n=n, seed=seed: blob(n, seed), time_limit_s=15.0,
                        target="proof < 5 s" if n * n <= 400 else ""))
    for n, arm in ((10, 4), (20, 7), (100, 40)):
        out.append(Case("L shape", f"{n}x{n} arm {arm}", lambda n=n, arm=arm: ell(n, arm)))
    for w, k in ((12, 3), (31, 4), (104, 5), (120, 3)):
        out.append(Case("courtyard", f"{w}x{w} band {k}", lambda w=w, k=k: ring(w, w, k),
                        target="< 10 s" if 1500 <= 4 * k * (w - k) <= 2500 else ""))
    out.append(Case("cliff", "20x10 ramp", lambda: cliff(20, 10)))
    out.append(Case("cliff", "tower 3 in 9x9", lambda: tower(9), target="proof < 5 s"))
    out.append(Case("infeasible", "plus", rows([[0, 1, 0], [1, 1, 1], [0, 1, 0]], "plus"),
                    target="proof < 5 s"))
    out.append(Case("infeasible", "three rooms at one cut site",
                    rows([[1, 1, 0, 1, 1], [1, 1, 1, 1, 1], [0, 0, 1, 0, 0], [0, 1, 1, 1, 0],
                          [0, 1, 1, 1, 0]], "rooms"), target="proof < 5 s"))
    out.append(Case("infeasible", "trench", rows([[4, 1, 4], [3, 1, 3], [1, 1, 1]], "trench"),
                    target="proof < 5 s"))
    out.append(Case("infeasible", "no site can be last",
                    rows([[2, 1, 1, 2], [1, 1, 1, 1], [1, 1, 1, 1], [2, 1, 1, 2]], "corners"),
                    target="proof < 5 s"))
    if PEER.is_dir():
        for path in sorted(PEER.glob("*.csv")):
            out.append(Case("peer", path.stem, lambda path=path: load(str(path)),
                            time_limit_s=20.0))
    return out


def run_case(case: Case, repeats: int) -> dict[str, object]:
    structure = case.make()
    options = CompileOptions(mode="path", time_limit_s=case.time_limit_s, workers=1)
    engine_times: list[float] = []
    verify_times: list[float] = []
    result = None
    for i in range(repeats):
        start = time.perf_counter()
        result = compile_path(structure, options)
        engine_times.append(time.perf_counter() - start)
        if result.structpath is not None:
            start = time.perf_counter()
            verify_result(structure, result.structpath, options)
            verify_times.append(time.perf_counter() - start)
        if i == 0 and engine_times[0] > 2.0:
            break  # slow cases once only
    assert result is not None
    engine_s = statistics.median(engine_times)
    verify_s = statistics.median(verify_times) if verify_times else 0.0
    outcome = {"found": "found", "infeasible": "proven impossible",
               "gave_up": "gave up"}[result.status]
    return {"case": case, "sites": structure.site_count, "blocks": structure.block_count,
            "outcome": outcome, "engine": result.engine, "engine_s": engine_s,
            "verify_s": verify_s, "total_s": engine_s + verify_s, "reason": result.reason,
            "runs": len(engine_times)}


def render(results: list[dict[str, object]], wall_s: float) -> str:
    lines = [
        "## Measured",
        "",
        "Written by `benchmarks/bench_compile_path.py` (do not edit by hand; rerun it).",
        f"Machine: {platform.machine()}, {platform.python_implementation()} "
        f"{platform.python_version()}, 2 shared cores; CP-SAT with 1 worker. "
        f"Whole run: {wall_s:.0f} s.",
        "",
        "*engine* is `compile_path` (static proofs, constructive orders, DFS, CP-SAT, and the "
        "rule check of the answer); *verify* is the independent verifier that "
        "`compile_structure` runs on every answer (exhaustive for <= 40 blocks). Times are "
        "medians of up to 3 runs (cases over 2 s run once).",
        "",
        "| group | case | sites | blocks | outcome | by | engine s | verify s | total s "
        "| target | reason or note |",
        "|---|---|---:|---:|---|---|---:|---:|---:|---|---|",
    ]
    for r in results:
        case = r["case"]
        assert isinstance(case, Case)
        reason = str(r["reason"]).replace("|", "\\|")
        if len(reason) > 160:
            reason = reason[:157] + "..."
        target = case.target
        if target:
            total = float(r["total_s"])  # type: ignore[arg-type]
            limit = float(target.split("<")[1].split()[0])
            wants_proof = target.startswith("proof")
            met = total < limit and (not wants_proof or r["outcome"] != "gave up")
            if wants_proof and r["outcome"] == "found":
                target = "(a path exists)"
            else:
                target = f"{target}: {'met' if met else 'missed'}"
        lines.append(
            f"| {case.group} | {case.name} | {r['sites']} | {r['blocks']} | {r['outcome']} "
            f"| {r['engine']} | {float(r['engine_s']):.3f} | {float(r['verify_s']):.3f} "  # type: ignore[arg-type]
            f"| {float(r['total_s']):.3f} | {target} | {reason} |")  # type: ignore[arg-type]
    return "\n".join(lines) + "\n"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--only", default=None, help="run only cases whose group contains this")
    parser.add_argument("--output", default=str(ROOT / "docs" / "performance.md"))
    args = parser.parse_args()
    start = time.perf_counter()
    results = []
    for case in cases():
        if args.only and args.only not in case.group:
            continue
        r = run_case(case, args.repeats)
        print(f"{case.group:20s} {case.name:28s} {r['sites']:>6} {r['outcome']:18s} "
              f"{r['engine']:12s} {float(r['engine_s']):8.3f} {float(r['verify_s']):8.3f}",  # type: ignore[arg-type]
              flush=True)
        results.append(r)
    table = render(results, time.perf_counter() - start)
    if args.only:
        print(table)
        return
    atomic_write_text(args.output, merge(Path(args.output), table))


BEGIN, END = "<!-- bench_compile_path: begin -->", "<!-- bench_compile_path: end -->"


def merge(path: Path, table: str) -> str:
    """The document with the measured part replaced, the written analysis around it kept."""
    block = f"{BEGIN}\n{table}{END}\n"
    if not path.exists():
        return block
    text = path.read_text(encoding="utf-8")
    if BEGIN in text and END in text:
        head, rest = text.split(BEGIN, 1)
        tail = rest.split(END, 1)[1].lstrip("\n")
        return head + block + ("\n" + tail if tail else "")
    return text.rstrip("\n") + "\n\n" + block


if __name__ == "__main__":
    main()
