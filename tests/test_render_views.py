"""Pictures for talks: a staircase film that ends in success, the promised frame count, the
overview of big top views, the iso view (title, legend, height colours, no empty margin, SVG),
and staged structpaths drawn, on a contact sheet and animated."""

from __future__ import annotations

import io
import json
import re
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from click.testing import CliRunner
from PIL import Image

from termesc.cli import main
from termesc.render import colours, picture_bytes
from termesc.render.film import progress_of
from termesc.render.items import Polygon, Rect, Text
from termesc.render.model import picture_input
from termesc.structure import Structure

ROOT = Path(__file__).resolve().parent.parent
SAMPLES = ROOT / "samples"


def _run(*args: str) -> tuple[int, str, str]:
    result = CliRunner().invoke(main, list(args))
    assert "Traceback" not in result.stderr
    return result.exit_code, result.stdout, result.stderr


def _compile(tmp_path: Path, source: Path, *options: str) -> Path:
    out = tmp_path / f"{source.stem}.structpath.json"
    code, _, stderr = _run("compile", str(source), "-o", str(out), "-q", *options)
    assert code == 0, stderr
    return out


def _frames(path: Path) -> list[Image.Image]:
    out = []
    with Image.open(path) as image:
        for k in range(getattr(image, "n_frames", 1)):
            image.seek(k)
            out.append(image.copy())
    return out


def _field(tmp_path: Path, n: int) -> Path:
    source = tmp_path / f"field{n}.hmap"
    source.write_text("\n".join(" ".join(["1"] * n) for _ in range(n)) + "\n")
    return source


# -- 13. the end of a staircase film reads as success -----------------------------------------
def test_a_staircase_film_ends_with_both_counters_full(tmp_path: Path) -> None:
    structpath = _compile(tmp_path, SAMPLES / "fig1g.hmap")
    movie = tmp_path / "stairs.gif"
    code, _, stderr = _run("simulate", str(structpath), "--animate", str(movie))
    assert code == 0, stderr
    assert _bar_is_full(_frames(movie)[-1])


def _bar_is_full(frame: Image.Image) -> bool:
    """The progress bar's colour reaches the right end of the frame's bar."""
    row = np.asarray(frame.convert("RGB"))[25]
    bar = colours.hex_to_rgb(colours.SPLIT)
    return tuple(row[5]) == bar and tuple(row[frame.size[0] - 6]) == bar


def test_the_counters_follow_build_then_removal() -> None:
    from termesc.simulate import simulate
    from termesc.verify import load_document

    doc = load_document(str(SAMPLES / "structpaths" / "tower_with_stairs.structpath.json"))
    report = simulate(doc, robots=2, cache_distance_steps=4, seed=1, frame_every=1)
    assert report.is_finished
    pic = picture_input(doc)
    counts = progress_of([np.asarray(f.heights) for f in report.frames], pic)
    temporary = int(pic.temporary.sum())
    assert temporary > 0
    built = [p.temporary_built for p in counts]
    removed = [p.temporary_removed for p in counts]
    assert built == sorted(built) and removed == sorted(removed)  # counters never go down
    shares = [p.share for p in counts]
    assert shares == sorted(shares) and shares[0] < 0.1
    end = counts[-1]
    assert (end.permanent, end.temporary_built, end.temporary_removed) == (
        end.permanent_total, temporary, temporary)
    assert end.is_done and end.share == 1.0
    # the removal starts only once every temporary block stood
    first_removal = next(i for i, r in enumerate(removed) if r)
    assert built[first_removal - 1] == temporary


# -- 14. an animation has about the frames the help promises ---------------------------------
def test_a_field_animation_has_about_300_frames(tmp_path: Path) -> None:
    """A 30 x 30 field, the single path for 5 robots: 169,357 steps (the estimate from a slower
    baseline gave 34 frames)."""
    structpath = _compile(tmp_path, _field(tmp_path, 30))
    movie = tmp_path / "field.gif"
    code, _, stderr = _run("simulate", str(structpath), "-k", "5", "--animate", str(movie))
    assert code == 0, stderr
    count = len(_frames(movie))
    assert 240 <= count <= 360, count
    assert f"({count} frames)" in stderr


def test_a_short_run_gets_about_300_frames_too(tmp_path: Path) -> None:
    structpath = _compile(tmp_path, SAMPLES / "fig1c.hmap")
    movie = tmp_path / "short.gif"
    code, _, stderr = _run("simulate", str(structpath), "--animate", str(movie))
    assert code == 0, stderr
    count = len(_frames(movie))
    assert 240 <= count <= 360, count


def test_frames_for_spreads_the_frames() -> None:
    from termesc.simulate.recording import TARGET_FRAMES, frame_every_for

    for steps in (40, 299, 300, 456, 1_000, 169_357):
        recorded = steps // frame_every_for(steps) + 1
        assert recorded >= min(steps + 1, TARGET_FRAMES)
        assert recorded <= 2 * TARGET_FRAMES + 1


# -- 15. overview of big top views; the iso view ---------------------------------------------
def test_big_top_views_are_drawn_as_an_overview(tmp_path: Path) -> None:
    from termesc.render.scene import top_scene

    n = 100  # every edge east and south: a split and a merge at nearly every site
    edges = [[[x, y], [x + dx, y + dy]] for y in range(n) for x in range(n)
             for dx, dy in ((1, 0), (0, 1)) if x + dx < n and y + dy < n]
    doc = {"structure": {"name": "field", "heights": [[1 + (x + y) % 3 for x in range(n)]
                                                      for y in range(n)]},
           "kind": "graph", "entry": [0, 0], "exits": [[n - 1, n - 1]], "edges": edges}
    pic = picture_input(doc)
    assert pic.split_sites()
    scene = top_scene(pic)  # the default: overview above about 90 x 90
    classes = {getattr(i, "cls", "") for i in scene.items}
    assert not classes & {"split", "merge", "num", "edge", "temporary"}
    assert "flow" in classes and "entry-marker" in classes
    assert any(isinstance(i, Rect) and i.cls == "legend-swatch" for i in scene.items)
    texts = [i.text for i in scene.items if isinstance(i, Text)]
    assert any(t.endswith("; overview") for t in texts)
    detail = top_scene(pic, style="detail")
    assert {"split", "merge"} & {getattr(i, "cls", "") for i in detail.items}
    # small grids keep every mark, and so does an asked-for cell size
    assert "split" in {getattr(i, "cls", "") for i in top_scene(pic, cell_px=4).items}
    wide = SAMPLES / "structpaths" / "wide_branches.structpath.json"
    small = picture_input(json.loads(wide.read_text()))
    assert "split" in {getattr(i, "cls", "") for i in top_scene(small).items}
    code, _, _ = _run("render", str(wide), "-o", str(tmp_path / "o.svg"), "--style",
                      "overview")
    assert code == 0 and 'class="split"' not in (tmp_path / "o.svg").read_text()


def test_the_iso_view_has_a_title_a_legend_and_height_colours(tmp_path: Path) -> None:
    from termesc.render.iso import iso_scene, iso_size, size_of

    structpath = _compile(tmp_path, SAMPLES / "tower6.hmap", "--staircase", "auto")
    pic = picture_input(json.loads(structpath.read_text()))
    scene = iso_scene(pic)
    texts = [i.text for i in scene.items if isinstance(i, Text)]
    assert texts[0].startswith("tower6: path") and "height" in texts
    assert any(t.startswith("temporary (") for t in texts)
    tops = {i.fill for i in scene.items if isinstance(i, Polygon) and i.cls == "top"}
    assert colours.height_colour(6, pic.colour_max) in tops
    steps = [i for i in scene.items if isinstance(i, Polygon) and i.cls == "temporary-top"]
    assert len(steps) == int((pic.temporary > 0).sum())
    # a tower at the front corner: the picture starts just above the back of the ground, with
    # no empty band for a tower at the back it does not have
    heights = np.ones((12, 12), dtype=np.int64)
    heights[11, 11] = 6
    front = picture_input(Structure(heights=heights))
    width, height = size_of(front, 40)
    assert height == iso_size(12, 12, 6, 40)[1] - 6 * 20 + 20 and width >= 400
    top_of_blocks = min(min(i.points[1::2]) for i in iso_scene(front, 40).items
                        if isinstance(i, Polygon))
    assert top_of_blocks == 20  # a margin of half a tile


def test_the_iso_view_is_written_as_svg_too(tmp_path: Path) -> None:
    structpath = _compile(tmp_path, SAMPLES / "fig1g.hmap")
    svg = tmp_path / "iso.svg"
    code, _, stderr = _run("render", str(structpath), "-o", str(svg), "--view", "iso")
    assert code == 0, stderr
    text = svg.read_text()
    temporary_sites = int((np.asarray(json.loads(structpath.read_text())["structure"]
                                      ["temporary"]) > 0).sum())
    assert text.startswith("<?xml") and text.count('class="temporary-top"') == temporary_sites
    assert 'class="top"' in text and "<title>fig1g</title>" in text
    png = picture_bytes(picture_input(json.loads(structpath.read_text())), "png", view="iso")
    assert Image.open(io.BytesIO(png)).size == tuple(
        int(v) for v in re.search(r'width="(\d+)" height="(\d+)"', text).groups())  # type: ignore[union-attr]


def test_options_the_iso_view_does_not_use_get_a_note(tmp_path: Path) -> None:
    code, _, stderr = _run("render", str(SAMPLES / "fig1c.hmap"), "-o",
                           str(tmp_path / "a.png"), "--view", "iso", "--no-numbers")
    assert code == 0 and "--numbers does nothing with --view iso; ignored" in stderr


# -- 16. staged structpaths -------------------------------------------------------------------
@pytest.fixture(scope="module")
def spire(tmp_path_factory: pytest.TempPathFactory) -> Path:
    from termesc.search.stages.examples import generated

    folder = tmp_path_factory.mktemp("spire")
    source = folder / "spire.csv"
    source.write_text("\n".join(",".join(map(str, row))
                                for row in generated("spire", (1, 1)).tolist()) + "\n")
    out = folder / "spire.structpath.json"
    code, _, stderr = _run("compile", str(source), "--stages", "auto", "-o", str(out), "-q")
    assert code == 0, stderr
    return out


def test_render_stage_n_draws_that_stage(spire: Path, tmp_path: Path) -> None:
    doc = json.loads(spire.read_text())
    count = len(doc["stages"])
    svg = tmp_path / "s2.svg"
    code, _, stderr = _run("render", str(spire), "-o", str(svg), "--stage", "2")
    assert code == 0, stderr
    text = svg.read_text()
    assert f"stage 2 of {count}" in text
    assert text.count('class="edge"') == len(doc["stages"][1]["edges"])
    code, _, stderr = _run("render", str(spire), "-o", str(tmp_path / "x.svg"), "--stage",
                           str(count + 1))
    assert code == 2 and f"{spire}: error[E503]: --stage {count + 1}: this staged " \
                         f"structpath has stages 1 to {count}" in stderr
    code, _, _ = _run("render", str(spire), "-o", str(tmp_path / "iso.png"), "--view", "iso",
                      "--stage", str(count))
    assert code == 0


def test_a_staged_structpath_is_drawn_as_a_contact_sheet(spire: Path, tmp_path: Path) -> None:
    doc = json.loads(spire.read_text())
    count = len(doc["stages"])
    sheet = tmp_path / "sheet.svg"
    code, stdout, stderr = _run("render", str(spire), "-o", str(sheet))
    assert code == 0, stderr
    assert "every stage; --stage N draws one" in stdout
    text = sheet.read_text()
    captions = re.findall(r'class="caption"[^>]*>stage (\d+) of (\d+)', text)
    assert [int(k) for k, _ in captions] == list(range(1, count + 1))
    assert text.count('class="edge"') == sum(len(s["edges"]) for s in doc["stages"])
    png = tmp_path / "sheet.png"
    assert _run("render", str(spire), "-o", str(png))[0] == 0
    assert Image.open(png).format == "PNG"


def test_long_stage_captions_are_wrapped_within_their_tiles(spire: Path) -> None:
    """Each caption of a contact sheet stays within its tile's width (stage titles like "the
    removal of the bridges between the parts" ran into the next tile's), broken over lines,
    and reads in full where it fits in three."""
    from termesc.render.items import text_width_px
    from termesc.render.stages import CAPTION_FONT_PX, contact_sheet

    doc: dict[str, Any] = json.loads(spire.read_text())
    long = "removal of the bridges between the parts of the design"
    doc["stages"][0]["label"] = long
    doc["stages"][1]["label"] = "x" * 400
    sheet = contact_sheet(doc)
    captions = [t for t in sheet.items if isinstance(t, Text) and t.cls == "caption"]
    starts = sorted({t.x for t in captions})
    assert len(starts) > 1
    pitch = starts[1] - starts[0]
    for t in captions:
        assert text_width_px(t.text, CAPTION_FONT_PX) <= pitch - 12
    lines: dict[float, list[Text]] = {}
    for t in captions:
        lines.setdefault(t.x, []).append(t)
    first = sorted(lines[starts[0]], key=lambda t: t.y)
    count = len(doc["stages"])
    kind = doc["stages"][0]["kind"]
    assert " ".join(t.text for t in first[:2]).startswith(f"stage 1 of {count} (removal")
    joined = " ".join(t.text for t in first if t.y < first[0].y + 60)
    assert joined == f"stage 1 of {count} ({long}): {kind}"
    second = sorted(lines[starts[1]], key=lambda t: t.y)[:3]
    assert second[-1].text.endswith("~")


def test_the_stage_reader_passes_over_fields_it_does_not_know(spire: Path) -> None:
    from termesc.render.stages import contact_sheet, stage_pictures

    doc: dict[str, Any] = json.loads(spire.read_text())
    doc["handover"] = {"kind": "sensed", "signal": "marker"}
    for stage in doc["stages"]:
        stage["sensed"] = {"trigger": [0, 0], "future": True}
    doc["something_new"] = [1, 2, 3]
    pictures = stage_pictures(doc)
    assert len(pictures) == len(doc["stages"])
    assert contact_sheet(doc).items


def test_a_removal_stage_is_drawn_with_what_it_takes_away() -> None:
    from termesc.render.stages import stage_pictures

    doc = {"structure": {"name": "bump", "heights": [[1, 1, 1]]}, "kind": "stages",
           "stages": [{"kind": "path", "heights": [[1, 0, 2], [2, 0, 1]], "entry": [0, 0],
                       "exits": [[2, 0]], "edges": [[[0, 0], [1, 0]], [[1, 0], [2, 0]]]},
                      {"kind": "removal", "heights": [[1, 0, 1]],
                       "paths": [{"entry": [0, 0], "exit": [2, 0],
                                  "path": [[0, 0], [1, 0], [2, 0]]}]}]}
    build, removal = stage_pictures(doc)
    assert build.temporary.tolist() == [[0, 1, 0]]  # the scaffold above the design
    assert removal.temporary.tolist() == [[0, 1, 0]] and removal.removal_paths
    svg = picture_bytes(removal, "svg").decode()
    assert svg.count('class="removal"') == 2


def test_a_removal_stage_draws_what_later_removals_take_as_temporary_too() -> None:
    """The first of two removal stages takes the top block of a scaffold two high; the block
    below it, which the second takes, is temporary in both pictures (it was drawn as part of
    the design before)."""
    from termesc.render.stages import stage_pictures

    path = {"entry": [0, 0], "exit": [2, 0], "path": [[0, 0], [1, 0], [2, 0]]}
    doc = {"structure": {"name": "bump", "heights": [[1, 1, 1]]}, "kind": "stages",
           "stages": [{"kind": "path", "heights": [[1, 0, 3], [2, 0, 1]], "entry": [0, 0],
                       "exits": [[2, 0]], "edges": [[[0, 0], [1, 0]], [[1, 0], [2, 0]]]},
                      {"kind": "removal", "heights": [[1, 0, 2]], "paths": [path]},
                      {"kind": "removal", "heights": [[1, 0, 1]], "paths": [path]}]}
    build, first, second = stage_pictures(doc)
    assert build.temporary.tolist() == first.temporary.tolist() == [[0, 2, 0]]
    assert first.heights.tolist() == second.heights.tolist() == [[1, 1, 1]]
    assert second.temporary.tolist() == [[0, 1, 0]]


def test_an_animation_runs_across_the_stages(spire: Path, tmp_path: Path) -> None:
    movie = tmp_path / "stages.gif"
    code, _, stderr = _run("simulate", str(spire), "--animate", str(movie))
    assert code == 0, stderr
    frames = _frames(movie)
    assert 240 <= len(frames) <= 360
    # the last frame shows the last stage, done; its bar is full
    assert _bar_is_full(frames[-1])
