"""A new user's tries of ``termesc compile``: fixed entries, messages that name sites, limits."""

from __future__ import annotations

from pathlib import Path

from click.testing import CliRunner

from termesc.cli import main


def _write(tmp_path: Path, name: str, text: str) -> str:
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return str(path)


def _run(*args: str) -> tuple[int, str, str]:
    result = CliRunner().invoke(main, ["compile", *args])
    return result.exit_code, result.stdout, result.stderr


# 3x3 flat, entry fixed in the middle of the top edge: (1,0) is light, the path needs dark ends
FIXED_LIGHT = "1 1* 1\n1 1 1\n1 1 1\n"


def test_chessboard_proof_names_the_fixed_entry(tmp_path: Path) -> None:
    src = _write(tmp_path, "fixed.hmap", FIXED_LIGHT)
    code, out, err = _run(src, "--mode", "path")
    assert code == 1 and out == ""
    assert "the fixed entry (1,0) is not one" in err
    assert "no possible entry" not in err


def test_chessboard_proof_names_a_fixed_exit(tmp_path: Path) -> None:
    # 11 sites, 6 dark: the corner (3,0) is light and not flanked, so only colour rules it out
    src = _write(tmp_path, "notched.hmap", "1 1 1 1\n1 1 1 1\n1 1 1 0\n")
    code, _, err = _run(src, "--mode", "path", "--exit", "3,0")
    assert code == 1
    assert "the fixed exit (3,0) is not one" in err


def test_entry_option_contradicting_the_file_is_a_usage_error(tmp_path: Path) -> None:
    src = _write(tmp_path, "fixed.hmap", FIXED_LIGHT)
    code, out, err = _run(src, "--mode", "path", "--entry", "0,0")
    assert code == 2 and out == ""
    assert "contradicts the fixed entry (1,0)" in err
    assert "internal error" not in err


def test_entry_option_equal_to_the_file_mark_is_fine(tmp_path: Path) -> None:
    src = _write(tmp_path, "fixed.hmap", FIXED_LIGHT)
    code, _, err = _run(src, "--entry", "1,0", "-o", str(tmp_path / "out.json"))
    assert code == 0, err
    assert "graph over 9 sites" in err
