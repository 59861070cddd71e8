"""The level planners' walkways on large structures: the run planner's first levels, timed.

Every stage the level-by-level planners write asks its walkway for a way up from the marker
and a way down to an exit (:mod:`termesc.search.stages.walkway`); on the peer structures of
thousands of sites those searches are most of the compile. This runs the run planner
(flow east, parity 0, no time limit) over the first levels of a structure and prints the time
of each level, the stages, and a fingerprint of the stages planned: a change that only makes
the walkways faster must leave the fingerprint as it was.

    python benchmarks/bench_walkways.py                    # samurai 6 levels, Vittoria 2
    python benchmarks/bench_walkways.py FILE LEVELS        # another structure
"""

from __future__ import annotations

import hashlib
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from termesc.formats import load  # noqa: E402
from termesc.search.stages import marker_candidates  # noqa: E402
from termesc.search.stages.runs import RunPlanner  # noqa: E402

PEERS = ROOT.parent / "shared" / "benchmarks" / "peer-structures"
DEFAULT = [(PEERS / "samurai_small_structure.csv", 6), (PEERS / "Vittoria_complete.csv", 2)]


def run(path: Path, levels: int) -> None:
    structure = load(str(path))
    target = np.asarray(structure.target, dtype=np.int64)
    marker = marker_candidates(structure)[0]
    planner = RunPlanner(target, marker, structure.outer_perimeter, "east", lambda: False)
    stages = []
    begun = time.perf_counter()
    for level in range(1, levels + 1):
        t = time.perf_counter()
        got = planner._level(level)
        stages += got
        print(f"  {path.name} level {level}: {len(got)} stages, "
              f"{time.perf_counter() - t:.1f} s", flush=True)
    print_ = hashlib.sha1(repr([(s.level, s.sites, s.edges) for s in stages]).encode())
    print(f"{path.name}: levels 1-{levels}, {len(stages)} stages, "
          f"{time.perf_counter() - begun:.1f} s, fingerprint {print_.hexdigest()[:12]}")


def main() -> None:
    if len(sys.argv) == 3:
        run(Path(sys.argv[1]), int(sys.argv[2]))
        return
    for path, levels in DEFAULT:
        if not path.exists():
            print(f"{path}: not here (the shared benchmarks are absent)")
            continue
        run(path, levels)


if __name__ == "__main__":
    main()
