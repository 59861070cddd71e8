"""``termesc info`` (what a structure file holds) and ``termesc convert`` (between formats)."""

from __future__ import annotations

import json
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import replace
from pathlib import Path
from typing import TYPE_CHECKING

import click

from termesc.cli import LazyChoice, common_options, note, report_errors
from termesc.cli.plans import DROP_STEEP
from termesc.cli.reading import ignored_note, reader_options
from termesc.cli.streams import (
    STDIN_NAME,
    STDOUT_NAME,
    check_output,
    is_stdio,
    read_input,
    shown,
    write_output,
)
from termesc.errors import InputError, TermescError, UsageError
from termesc.formats.options import DEFAULTS, ReadOptions

if TYPE_CHECKING:
    from termesc.formats import Loaded
    from termesc.structure import Structure


def _format_names() -> tuple[str, ...]:
    from termesc.formats import FORMAT_NAMES

    return FORMAT_NAMES


def _writable_formats() -> tuple[str, ...]:
    from termesc.formats import WRITABLE

    return (*WRITABLE, "pkl")  # pkl: a plan graph, from a structpath (termesc.cli.plans)


FORMAT_CHOICE = LazyChoice(_format_names, case_sensitive=False)


@contextmanager
def json_errors(as_json: bool) -> Iterator[None]:
    """With ``--json``, a termesc error also goes to stdout as ``{"error": {...}}``.

    Machines reading stdout then always get JSON; the rendered message still goes to stderr
    (``report_errors`` prints it) and the exit code is the error's.
    """
    try:
        yield
    except TermescError as err:
        if as_json:
            click.echo(json.dumps({"error": err.to_json()}, indent=2))
        raise


def info_record(structure: Structure, fmt: str,
                reading: dict[str, object] | None = None) -> dict[str, object]:
    """The facts ``info --json`` prints: :meth:`Structure.summary` plus format and counts, and
    how the file was read (``reading``: pitch, up axis, bodies... for meshes and voxel files)."""
    record = {"format": fmt, **structure.summary()}
    record["description"] = structure.description
    record["entry_candidate_count"] = len(structure.entry_candidates)
    record["parts"] = list(structure.component_sizes)
    record["reading"] = reading or {}
    return record


def _text(record: dict[str, object]) -> str:
    box = record["bounding_box"]
    assert isinstance(box, dict)
    candidates = record["entry_candidates"]
    assert isinstance(candidates, list)
    from termesc.wording import count_text, site_text, sites_text

    shown = sites_text(candidates, limit=12)
    entry = record["entry"]
    blocks = int(record["blocks"])  # type: ignore[call-overload]
    # the entry's marker block stands from the start: robots place the others (simulate and
    # the animations count those)
    placed = (f" ({count_text(blocks - 1)} placed by robots, 1 the marker block on the entry)"
              if blocks > 1 else "")
    lines = [
        f"name:             {record['name']}",
        f"source:           {record['source']} ({record['format']})",
    ]
    if record["description"]:
        lines.append(f"description:      {record['description']}")
    lines += [
        f"size:             {record['width']} x {record['depth']} (width x depth)",
        f"sites:            {count_text(int(record['sites']))}",  # type: ignore[call-overload]
        f"blocks:           {count_text(blocks)} permanent{placed}, "
        f"{count_text(int(record['temporary_blocks']))} temporary",  # type: ignore[call-overload]
        f"max height:       {record['max_height']}",
        f"bounding box:     x {box['x_min']}..{box['x_max']}, y {box['y_min']}..{box['y_max']}",
        f"outer perimeter:  {record['outer_perimeter_sites']} "
        f"site{'' if record['outer_perimeter_sites'] == 1 else 's'}",
        f"entry candidates: {record['entry_candidate_count']} {shown}".rstrip(),
        f"fixed entry:      {'none' if entry is None else site_text(entry)}",  # type: ignore[arg-type]
    ]
    parts = record.get("parts")
    if isinstance(parts, list) and len(parts) > 1:
        sizes = ", ".join(str(n) for n in parts[:-1]) + f" and {parts[-1]}"
        lines.append(f"parts:            {len(parts)} ({sizes} sites): compile joins them with "
                     "temporary bridges (error E202 with --strict)")
    reading = record.get("reading")
    if isinstance(reading, dict) and reading:
        lines.append("read as:")
        lines += [f"  {key.replace('_', ' ')}: {_value(value)}{_explained(key, record)}"
                  for key, value in reading.items()]
    return "\n".join(lines)


def _explained(key: str, record: dict[str, object]) -> str:
    """What a reading fact means, where its name alone does not say."""
    if key == "estimated_blocks":
        return (f" (the mesh's volume in blocks at this pitch; the height map read from it "
                f"holds {record['blocks']:,})")
    return ""


def _value(value: object) -> str:
    if isinstance(value, list):
        return ", ".join(_value(v) for v in value)
    if isinstance(value, dict):
        return "; ".join(f"{k} {_value(v)}" for k, v in value.items())
    return "none" if value is None else str(value)


def read_structure(file: str, fmt: str | None, reading: ReadOptions = DEFAULTS,
                   what: str = "FILE", *, parts: bool = False) -> Loaded:
    """The structure in ``file`` (``-``: standard input), its format and how it was read;
    ``parts``: a footprint in several parts is read (its E202 kept in ``parts_error``).

    Reader options the format does not use are noted on stderr.
    """
    return loaded_from_bytes(read_input(file, what), file, fmt, reading, parts=parts)


def loaded_from_bytes(data: bytes, file: str, fmt: str | None,
                      reading: ReadOptions = DEFAULTS, *, parts: bool = False) -> Loaded:
    """:func:`read_structure` on the bytes already read from ``file``."""
    from termesc.formats import read_bytes

    loaded = read_bytes(data, shown(file), format=fmt.lower() if fmt else None,
                        options=reading, parts=parts)
    if is_stdio(file) and loaded.structure.name == STDIN_NAME:
        # no name in the content: not the file stem "<stdin>"
        loaded = replace(loaded, structure=replace(loaded.structure, name="stdin"))
    ignored = ignored_note(shown(file), loaded.format, loaded.ignored)
    if ignored:
        note(ignored)
    return loaded


@click.command()
@click.argument("file", type=click.Path(dir_okay=True, allow_dash=True, path_type=str))
@click.option("--format", "fmt", type=FORMAT_CHOICE, default=None,
              help="Force the input format instead of sniffing it.")
@click.option("--json", "as_json", is_flag=True, help="Machine-readable JSON alone on stdout.")
@common_options
@report_errors
@reader_options
def info(file: str, fmt: str | None, as_json: bool, reading: ReadOptions) -> None:
    """Show what FILE holds: sites, blocks, heights, bounding box, perimeter, entries.

    FILE may be - to read standard input (the format is then sniffed from the content).

    A footprint in several parts is described with its parts (``parts`` in --json: how
    many sites each has); compile joins them with temporary bridges, and refuses them with E202
    under --strict.

    Exit codes: 0 ok, 3 the file cannot be read or makes no sense (with --json, the error
    is also printed on stdout as {"error": {...}}).

    \b
    Examples:
      termesc info samples/fig1c.hmap
      termesc info wall.csv --json | jq .sites
      cat wall.csv | termesc info - --format csv
    """
    with json_errors(as_json):
        # a footprint in several parts is described (compile joins the parts with bridges)
        loaded = read_structure(file, fmt, reading, parts=True)
    record = info_record(loaded.structure, loaded.format, loaded.reading)
    if as_json:
        click.echo(json.dumps(record, indent=2))
    else:
        click.echo(_text(record))


@click.command()
@click.argument("source", type=click.Path(dir_okay=True, allow_dash=True, path_type=str))
@click.argument("target", type=click.Path(allow_dash=True, path_type=str))
@click.option("--from", "--format", "from_fmt", type=FORMAT_CHOICE, default=None,
              help="Force the input format instead of sniffing it.")
@click.option("--to", "to_fmt", type=LazyChoice(_writable_formats, case_sensitive=False),
              default=None, help="Output format (default: from TARGET's extension; needed for -).")
@click.option("--force", is_flag=True,
              help="Replace TARGET even when it holds something else than what is written.")
@DROP_STEEP
@common_options
@report_errors
@reader_options
def convert(source: str, target: str, from_fmt: str | None, to_fmt: str | None,
            force: bool, drop_steep: bool, reading: ReadOptions) -> None:
    """Convert SOURCE (any readable format) to TARGET (hmap, csv, yaml, json, npy, vox, layers,
    schem, litematic, binvox); or a plan: a structpath (.json) to the TERMES group's plan graph
    (.pkl, a pickled networkx.DiGraph) and back.

    TARGET is written to a temporary file and renamed, so a failure never leaves half a file.
    An existing TARGET that holds something else is replaced only with --force (E007). SOURCE
    may be - to read standard input, TARGET - to write standard output (with --to).

    Exit codes: 0 written, 3 SOURCE cannot be read or TARGET cannot be written (E005 for a
    folder or a folder that does not exist, E007, or E006 for a format with no writer, such as
    png or stl: both said before SOURCE is read; E420-E424 for plan graphs). A plan graph is
    read without unpickling it (nothing in the file runs); its edges of chance 0 are dropped
    and chances that do not sum to 1 are scaled, with a note.

    \b
    Examples:
      termesc convert samples/fig1c.hmap fig1c.yaml
      termesc convert scan.png - --to csv > scan.csv
      termesc convert fig1c.structpath.json fig1c.pkl
      termesc convert plan.pkl plan.structpath.json
    """
    from termesc.cli.plans import convert_plan, is_plan_conversion
    from termesc.formats import encode, load_bytes, writer
    from termesc.formats import format_of_name as by_name

    # where and what is written is settled before SOURCE is read
    check_output(target, "converted structure")
    if is_plan_conversion(source, target, to_fmt):
        convert_plan(source, target, to_fmt, force, drop_steep, reading)
        return

    out_fmt = to_fmt.lower() if to_fmt else None if is_stdio(target) else by_name(target)
    if is_stdio(target) and out_fmt is None:
        raise UsageError("E503", "writing to standard output (-) needs --to FORMAT")
    writer(out_fmt, shown_output(target))
    structure = read_structure(source, from_fmt, reading, "SOURCE").structure
    data = encode(structure, out_fmt, shown_output(target))
    if not is_stdio(target) and not force:
        refuse_to_replace(target, data)
    write_output(target, data)
    for lost in lost_in_conversion(structure, load_bytes(data, shown_output(target), out_fmt)):
        note(f"{shown_output(target)}: note: {lost}")
    if not is_stdio(target):
        note(f"wrote {target} ({out_fmt}, {structure.width} x {structure.depth}, "
             f"{plural(structure.site_count, 'site')})", err=False)


def shown_output(name: str) -> str:
    return STDOUT_NAME if is_stdio(name) else name


def refuse_to_replace(target: str, data: bytes) -> None:
    """E007 when ``target`` is a regular file holding something else than ``data``."""
    path = Path(target)
    try:
        if not path.is_file() or path.read_bytes() == data:
            return
    except OSError:
        return  # the write reports it
    raise InputError("E007", "exists and holds something else: use --force to replace it",
                     path=target)


def plural(count: int, noun: str) -> str:
    """``1 site``, ``3 sites``.

    >>> plural(1, "site"), plural(3, "site")
    ('1 site', '3 sites')
    """
    return f"{count:,} {noun}{'' if count == 1 else 's'}"


def lost_in_conversion(before: Structure, after: Structure) -> list[str]:
    """What the written file does not hold that the source did (some formats cannot)."""
    notes = []
    if before.entry is not None and after.entry != before.entry:
        x, y = before.entry
        notes.append(f"this format cannot mark the fixed entry ({x},{y}); it is dropped")
    if before.description and not after.description:
        notes.append("this format cannot hold the description; it is dropped")
    return notes


COMMANDS: list[click.Command] = [info, convert]
