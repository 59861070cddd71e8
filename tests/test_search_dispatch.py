"""compile_structure: mode dispatch, fixed exits, and the verifier run on every result."""

from __future__ import annotations

import pytest

from termesc.errors import EXIT_USAGE, TermescError, UsageError
from termesc.search import compile_structure
from termesc.structure import Structure

LINE = Structure.from_rows([[1, 1, 1, 1]], name="line")
PLUS = Structure.from_rows([[0, 1, 0], [1, 1, 1], [0, 1, 0]], name="plus")


def test_auto_prefers_a_single_path_when_one_exists() -> None:
    result = compile_structure(LINE)
    assert result.status == "found"
    assert result.structpath is not None and result.structpath.kind == "path"
    assert result.verification is not None and result.verification["verdict"] == "safe"


def test_auto_falls_back_to_a_graph_when_no_path_exists() -> None:
    result = compile_structure(PLUS)
    assert result.status == "found"
    assert result.structpath is not None and result.structpath.kind == "graph"
    # both compilers were tried, the path engines first
    assert len(result.tried) >= 2
    assert result.verification is not None and result.verification["verdict"] == "safe"


def test_path_mode_proves_the_plus_has_no_single_path() -> None:
    result = compile_structure(PLUS, mode="path")
    assert result.status == "infeasible"
    assert "chessboard" in result.reason or "dead end" in result.reason


def test_fixed_exit_is_honoured_in_auto_mode() -> None:
    result = compile_structure(LINE, exit=(0, 0))
    assert result.structpath is not None
    assert result.structpath.exits == ((0, 0),)


def test_fixed_exit_in_graph_mode_is_a_usage_error() -> None:
    with pytest.raises(UsageError) as info:
        compile_structure(LINE, mode="graph", exit=(3, 0))
    assert info.value.code == "E503" and info.value.exit_code == EXIT_USAGE


@pytest.mark.parametrize("options", [{"mode": "tree"}, {"time_limit_s": 0},
                                     {"entry": (1, 1), "mode": "path"}])
def test_bad_options_are_usage_errors(options: dict[str, object]) -> None:
    with pytest.raises(TermescError) as info:
        compile_structure(PLUS if "entry" in options else LINE, **options)
    assert info.value.exit_code == EXIT_USAGE
