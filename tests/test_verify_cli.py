"""``termesc verify``: exit codes 0 safe, 1 unsafe, 3 bad input, 4 budget; text and JSON."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from click.testing import CliRunner

from termesc.cli import main


def sample(samples_dir: Path, name: str) -> list[str]:
    folder = samples_dir / "structpaths"
    return [str(folder / f"{name}.hmap"), str(folder / f"{name}.structpath.json")]


def run(*args: str) -> tuple[int, str, str]:
    result = CliRunner().invoke(main, ["verify", *args])
    return result.exit_code, result.stdout, result.stderr


@pytest.mark.parametrize("name, code", [
    ("line", 0), ("ramp", 0), ("u_shape", 0), ("serpentine", 0), ("folded_safe", 0),
    ("plus", 0), ("tower_with_stairs", 0), ("diamond_merge", 0), ("wide_branches", 0),
    ("folded_dip_unsafe", 1),
    ("merge_opposite_unsafe", 1), ("fig6c_parallel_unsafe", 1),
])
def test_samples_have_their_documented_verdict(samples_dir: Path, name: str, code: int) -> None:
    status, out, _ = run(*sample(samples_dir, name), "--exhaustive")
    assert status == code
    assert ("safe (" in out) == (code == 0)
    readme = (samples_dir / "structpaths" / "README.md").read_text(encoding="utf-8")
    assert f"`{name}`" in readme and f"(exit {code})" in readme.split(f"`{name}`")[1]


def test_unsafe_output_names_rule_sites_and_witness(samples_dir: Path) -> None:
    status, out, _ = run(*sample(samples_dir, "folded_dip_unsafe"), "--exhaustive")
    assert status == 1
    assert "error[E609] no-sandwich" in out and "sites: (1,1) (0,1) (2,1)" in out
    assert "witness (9 attachments from the start): (0,1) (1,1)" in out


def test_json_report(samples_dir: Path) -> None:
    status, out, _ = run(*sample(samples_dir, "plus"), "--exhaustive", "--json")
    record = json.loads(out)
    assert status == 0 and record["verdict"] == "safe" and record["states_explored"] == 10
    status, out, _ = run(*sample(samples_dir, "merge_opposite_unsafe"), "--json")
    record = json.loads(out)
    assert status == 1 and record["verdict"] == "unsafe" and not record["exhaustive"]
    assert record["violations"][0]["sites"] == [[1, 1], [0, 1], [2, 1]]


def test_budget_exhausted_exits_4(samples_dir: Path) -> None:
    status, out, err = run(*sample(samples_dir, "wide_branches"), "--exhaustive",
                           "--max-states", "10")
    assert status == 4 and "not proven" in out and "error[E613]" in err
    status, out, _ = run(*sample(samples_dir, "wide_branches"), "--exhaustive",
                         "--max-states", "10", "--json")
    assert status == 4 and json.loads(out)["verdict"] == "budget_exhausted"


def test_mismatched_structure_exits_3(samples_dir: Path) -> None:
    structure = sample(samples_dir, "ramp")[0]
    structpath = sample(samples_dir, "line")[1]
    status, _, err = run(structure, structpath)
    assert status == 3 and "error[E403]" in err and "/structure/heights/0/1" in err


def test_bad_json_and_missing_files_exit_3(tmp_path: Path, samples_dir: Path) -> None:
    structure = sample(samples_dir, "line")[0]
    broken = tmp_path / "broken.json"
    broken.write_text('{"format": "termesc.structpath",\n  "kind": }\n', encoding="utf-8")
    status, _, err = run(structure, str(broken))
    assert status == 3 and f"{broken}:2:11: error[E401]" in err
    status, _, err = run(structure, str(tmp_path / "none.json"))
    assert status == 3 and "error[E001]" in err
    status, _, err = run(str(tmp_path / "none.hmap"), str(broken))
    assert status == 3 and "error[E001]" in err


def test_schema_break_exits_3_with_line(tmp_path: Path, samples_dir: Path) -> None:
    structure, structpath = sample(samples_dir, "line")
    doc = json.loads(Path(structpath).read_text(encoding="utf-8"))
    doc["kind"] = "tree"
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps(doc, indent=2), encoding="utf-8")
    status, _, err = run(structure, str(bad))
    line = next(i for i, text in enumerate(json.dumps(doc, indent=2).splitlines(), 1)
                if '"kind"' in text)
    assert status == 3 and f"{bad}:{line}:11: error[E402]" in err and "/kind" in err


def test_bad_budget_is_a_usage_error(samples_dir: Path) -> None:
    status, _, _ = run(*sample(samples_dir, "line"), "--max-states", "0")
    assert status == 2


def test_confluence_method(samples_dir: Path) -> None:
    status, out, _ = run(*sample(samples_dir, "wide_branches"), "--exhaustive",
                         "--method", "confluence")
    assert status == 0 and "by confluence" in out
    status, out, _ = run(*sample(samples_dir, "folded_dip_unsafe"), "--exhaustive",
                         "--method", "confluence", "--json")
    record = json.loads(out)
    assert status == 1 and record["method"] == "confluence"
    assert any(v["witness"] for v in record["violations"])
