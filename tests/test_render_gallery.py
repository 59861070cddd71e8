"""The gallery: every sample drawn, bad files listed, the same files every time."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

from termesc.gallery import page, regenerate, sample_files, slug

STRUCTPATH = {
    "format": "termesc.structpath",
    "format_version": "1.0",
    "structure": {"name": "line", "width": 3, "depth": 1, "heights": [[1, 2, 1]]},
    "kind": "path",
    "entry": [0, 0],
    "exits": [[2, 0]],
    "edges": [[[0, 0], [1, 0]], [[1, 0], [2, 0]]],
    "path": [[0, 0], [1, 0], [2, 0]],
}


def make_project(root: Path) -> None:
    samples = root / "samples"
    (samples / "structpaths").mkdir(parents=True)
    (samples / "bump.csv").write_text("1,2,1\n0,1,0\n", encoding="utf-8")
    (samples / "broken.csv").write_text("1,x\n", encoding="utf-8")
    (samples / "README.md").write_text("# not a structure\n", encoding="utf-8")
    (samples / "structpaths" / "line.structpath.json").write_text(json.dumps(STRUCTPATH),
                                                                   encoding="utf-8")


def test_gallery_draws_every_sample_and_lists_bad_files(tmp_path: Path) -> None:
    make_project(tmp_path)
    gallery = regenerate(tmp_path, time_limit_s=5.0)
    names = sorted(p.name for p in (tmp_path / "docs" / "gallery").iterdir())
    assert names == sorted(gallery.written)
    assert "bump-csv.svg" in names and "bump-csv.iso.png" in names
    assert "bump-csv.structpath.svg" in names  # the compiler finds a path for the bump
    assert "structpaths-line-structpath-json.svg" in names
    assert [rel for rel, _ in gallery.skipped] == ["broken.csv"]
    text = (tmp_path / "docs" / "gallery.md").read_text(encoding="utf-8")
    for name in names:
        assert f"(gallery/{name})" in text
    assert "samples/broken.csv" in text and "README.md" not in text
    assert "the verifier finds it safe" in text
    svg = (tmp_path / "docs" / "gallery" / "bump-csv.structpath.svg").read_text(encoding="utf-8")
    assert svg.count('class="edge"') == 3


def test_gallery_is_deterministic_and_removes_stale_pictures(tmp_path: Path) -> None:
    make_project(tmp_path)
    regenerate(tmp_path, time_limit_s=5.0)
    out = tmp_path / "docs" / "gallery"
    first = {p.name: p.read_bytes() for p in out.iterdir()}
    first_page = (tmp_path / "docs" / "gallery.md").read_bytes()
    (out / "gone-csv.svg").write_text("<svg/>", encoding="utf-8")
    regenerate(tmp_path, time_limit_s=5.0)
    second = {p.name: p.read_bytes() for p in out.iterdir()}
    assert second == first  # the stale picture is gone, the others are the same bytes
    assert (tmp_path / "docs" / "gallery.md").read_bytes() == first_page


def test_sample_order_and_slugs_are_stable(tmp_path: Path) -> None:
    make_project(tmp_path)
    rels = [p.relative_to(tmp_path / "samples").as_posix()
            for p in sample_files(tmp_path / "samples")]
    assert rels == ["broken.csv", "bump.csv", "structpaths/line.structpath.json"]
    assert len({slug(r) for r in rels}) == len(rels)


def test_page_of_an_empty_gallery_says_so_without_sections() -> None:
    from termesc.gallery import Gallery

    text = page(Gallery())
    assert text.startswith("# Gallery")
    assert "## " not in text


@pytest.mark.slow
def test_gallery_of_the_real_samples_has_a_picture_for_each(tmp_path: Path) -> None:
    root = Path(__file__).resolve().parent.parent
    shutil.copytree(root / "samples", tmp_path / "samples")
    gallery = regenerate(tmp_path)
    drawn = {entry.rel_path for entry in gallery.entries}
    skipped = {rel for rel, _ in gallery.skipped}
    every = {p.relative_to(tmp_path / "samples").as_posix()
             for p in sample_files(tmp_path / "samples")}
    assert drawn | skipped == every
    assert drawn, "no sample could be drawn"
    for entry in gallery.entries:
        assert entry.pictures
        for _, name in entry.pictures:
            assert (tmp_path / "docs" / "gallery" / name).stat().st_size > 0
