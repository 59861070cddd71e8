"""The time-claims benchmark runs end to end (small sizes) and writes its table and plot."""

from __future__ import annotations

import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def test_quick_benchmark_writes_table_and_plot(tmp_path: Path) -> None:
    script = ROOT / "benchmarks" / "bench_time_claims.py"
    done = subprocess.run([sys.executable, str(script), "--quick", "--out", str(tmp_path)],
                          capture_output=True, text=True, timeout=120, check=False)
    assert done.returncode == 0, done.stderr
    text = (tmp_path / "time-claims.md").read_text(encoding="utf-8")
    for heading in ("## ramp (short path)", "## Fitted exponents", "## The simulator's speed",
                    "## Discussion", "## A graph: where the seed matters"):
        assert heading in text
    assert "{" not in text.split("## Discussion")[1], "an unfilled placeholder"
    svg = ET.parse(tmp_path / "time-claims.svg").getroot()
    assert svg.tag.endswith("svg")
    assert len(svg.findall("{http://www.w3.org/2000/svg}polyline")) >= 6
