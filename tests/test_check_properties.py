"""Property tests: places in generated height-map files, and report escaping of any text."""

from __future__ import annotations

import re
import urllib.parse

import pytest
from hypothesis import given
from hypothesis import strategies as st

from termesc.check import DesignOutcome, locate_site, sites_named_in
from termesc.formats import load
from termesc.reports import github_annotation, sarif_uri
from termesc.structure import Structure

grids = st.integers(1, 5).flatmap(lambda w: st.lists(
    st.lists(st.integers(0, 12), min_size=w, max_size=w), min_size=1, max_size=5))
# blanks only: a tab makes the reader take the file for tab-separated CSV
gaps = st.text(alphabet=" ", min_size=1, max_size=3)


@st.composite
def hmap_files(draw: st.DrawFn) -> tuple[list[list[int]], str]:
    """A grid and an hmap text for it, with random blanks, comments and blank lines."""
    rows = draw(grids)
    lines: list[str] = []
    if draw(st.booleans()):
        lines.append("# name: generated")
    for row in rows:
        if draw(st.booleans()):
            lines.append(draw(st.sampled_from(["", "   ", "# a comment", "  # indented"])))
        cells = ["." if h == 0 else str(h) for h in row]
        text = draw(st.text(alphabet=" ", max_size=2))
        for i, cell in enumerate(cells):
            text += cell + (draw(gaps) if i < len(cells) - 1 else "")
        if draw(st.booleans()):
            text += "  # row note"
        lines.append(text)
    return rows, "\n".join(lines) + "\n"


@given(hmap_files())
def test_every_site_maps_to_where_its_cell_is_written(
        tmp_path_factory: pytest.TempPathFactory, case: tuple[list[list[int]], str]) -> None:
    rows, text = case
    folder = tmp_path_factory.mktemp("grid")
    path = folder / "g.hmap"
    path.write_text(text, encoding="utf-8")
    structure = Structure.from_rows(rows)
    lines = text.splitlines()
    for y, row in enumerate(rows):
        for x, h in enumerate(row):
            place = locate_site(path, structure, (x, y))
            assert place is not None
            line, col = place
            token = re.match(r"\S+", lines[line - 1][col - 1:])
            assert token is not None
            assert token.group(0) == ("." if h == 0 else str(h))
            # and the row is the y-th data row
            data_rows = [n for n, raw in enumerate(lines, start=1)
                         if raw.split("#", 1)[0].strip()]
            assert data_rows[y] == line
    if any(h > 0 for row in rows for h in row):
        try:
            loaded = load(str(path))
        except Exception:  # disconnected and the like: the reader's business, not this test's
            return
        assert loaded.heights.tolist() == rows


@given(st.text(max_size=40), st.text(max_size=40))
def test_github_annotations_are_one_line_and_decode_back(path: str, message: str) -> None:
    o = DesignOutcome(path or "x", "fail", 1, "E501", message, line=1)
    line = github_annotation(o)
    assert "\n" not in line and "\r" not in line
    head, _, data = line.partition("::")[2].partition("::")
    props = dict(p.split("=", 1) for p in head.split(" ", 1)[1].split(","))

    def unescape(text: str) -> str:
        return urllib.parse.unquote(text)

    assert unescape(data) == message
    assert unescape(props["file"]) == (path or "x")


@given(st.lists(st.text(alphabet=st.characters(blacklist_characters="/\x00"), min_size=1,
                        max_size=12), min_size=1, max_size=4))
def test_sarif_uris_decode_back_to_the_path(parts: list[str]) -> None:
    path = "/".join(parts)
    uri = sarif_uri(path)
    assert uri.isascii() and not re.search(r"[\s#?]", uri)
    try:
        path.encode("utf-8")
    except UnicodeEncodeError:  # a name that is not UTF-8: its bytes are kept where they can be
        return
    assert urllib.parse.unquote(uri) == path


def test_a_file_name_that_is_not_utf8_keeps_its_bytes() -> None:
    name = b"d\xe9sign.hmap".decode("utf-8", "surrogateescape")  # as os.listdir gives it
    assert sarif_uri(name) == "d%E9sign.hmap"


@given(st.text(max_size=30), st.text(max_size=60))
def test_junit_holds_any_path_and_message(path: str, message: str) -> None:
    import xml.etree.ElementTree as ET

    from termesc.reports import junit_xml

    o = DesignOutcome(path or "x", "fail", 1, "E501", message, line=1)
    root = ET.fromstring(junit_xml([o]))
    failure = root.find("testsuite/testcase/failure")
    assert failure is not None
    if all(c in "\t\n" or " " <= c <= "~" for c in message):
        assert failure.attrib["message"].endswith(message)


@given(st.lists(st.tuples(st.integers(0, 999), st.integers(0, 999)), max_size=5))
def test_sites_named_in_finds_every_form(sites: list[tuple[int, int]]) -> None:
    forms = ["(x={}, y={})", "cell({},{})", "({}, {})", "[{},{}]"]
    text = " and ".join(forms[i % 4].format(x, y) for i, (x, y) in enumerate(sites))
    expected: list[tuple[int, int]] = []
    for s in sites:
        if s not in expected:
            expected.append(s)
    assert list(sites_named_in(text)) == expected


@st.composite
def csv_files(draw: st.DrawFn) -> tuple[list[list[int]], str]:
    rows = draw(grids)
    sep = draw(st.sampled_from([",", ";", "\t"]))
    lines = ["# name: generated"] if draw(st.booleans()) else []
    for row in rows:
        cells = [(draw(st.sampled_from(["", "0"])) if h == 0 else
                  draw(st.sampled_from(["", " "])) + str(h)) for h in row]
        if not sep.join(cells).strip():
            cells[0] = "0"  # a blank line is no row at all
        lines.append(sep.join(cells))
    return rows, "\n".join(lines) + "\n"


@given(csv_files())
def test_every_csv_site_maps_to_its_cell(tmp_path_factory: pytest.TempPathFactory,
                                         case: tuple[list[list[int]], str]) -> None:
    rows, text = case
    path = tmp_path_factory.mktemp("csv") / "g.csv"
    path.write_text(text, encoding="utf-8")
    structure = Structure.from_rows(rows)
    lines = text.splitlines()
    offset = 1 if lines[0].startswith("#") else 0
    for y, row in enumerate(rows):
        for x, h in enumerate(row):
            place = locate_site(path, structure, (x, y))
            assert place is not None and place[0] == y + 1 + offset
            if h > 0:
                assert lines[place[0] - 1][place[1] - 1:].startswith(str(h))
