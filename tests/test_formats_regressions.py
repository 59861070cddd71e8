"""Reader cases found in review: blanks inside CSV cells, fixed entries in layer designs."""

from __future__ import annotations

from pathlib import Path

import pytest

from termesc.errors import InputError
from termesc.formats import load


@pytest.mark.parametrize("text", ["1,2 3\n1,1\n", "1\t2 3\n1\t1\n", "1;2 3\n1;1\n"])
def test_a_blank_inside_a_csv_cell_is_not_two_cells(tmp_path: Path, text: str) -> None:
    path = tmp_path / "map.csv"
    path.write_text(text, encoding="utf-8")
    with pytest.raises(InputError) as info:
        load(path)
    assert info.value.code == "E101"
    assert (info.value.location.line, info.value.location.col) == (1, 3)


def test_blanks_around_csv_cells_are_still_allowed(tmp_path: Path) -> None:
    path = tmp_path / "map.csv"
    path.write_text("1, 2 ,1\n1,1,1\n", encoding="utf-8")
    assert load(path).heights.tolist() == [[1, 2, 1], [1, 1, 1]]


@pytest.mark.parametrize("suffix", [".json", ".yaml"])
def test_a_layer_design_keeps_its_fixed_entry(tmp_path: Path, suffix: str) -> None:
    path = tmp_path / f"design{suffix}"
    path.write_text('{"layers": [["##", "##"], ["#.", ".."]], "entry": [1, 1]}\n',
                    encoding="utf-8")
    structure = load(path)
    assert structure.entry == (1, 1)
    assert structure.heights.tolist() == [[2, 1], [1, 1]]


def test_a_layer_design_entry_is_checked(tmp_path: Path) -> None:
    path = tmp_path / "design.json"
    path.write_text('{"layers": [["##", "##"], ["#.", ".."]], "entry": [0, 0]}\n',
                    encoding="utf-8")
    with pytest.raises(InputError) as info:
        load(path)
    assert info.value.code == "E204"
