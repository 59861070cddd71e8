"""``termesc info`` (what a structure file holds) and ``termesc convert`` (between formats)."""

from __future__ import annotations

import json
import sys
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import replace
from typing import TYPE_CHECKING

import click

from termesc.cli import LazyChoice, report_errors
from termesc.cli.reading import ignored_note, reader_options
from termesc.errors import TermescError
from termesc.formats.options import DEFAULTS, ReadOptions

if TYPE_CHECKING:
    from termesc.formats import Loaded
    from termesc.structure import Structure


def _format_names() -> tuple[str, ...]:
    from termesc.formats import FORMAT_NAMES

    return FORMAT_NAMES


def _writable_formats() -> tuple[str, ...]:
    from termesc.formats import WRITABLE

    return WRITABLE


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
    record["reading"] = reading or {}
    return record


def _text(record: dict[str, object]) -> str:
    box = record["bounding_box"]
    assert isinstance(box, dict)
    candidates = record["entry_candidates"]
    assert isinstance(candidates, list)
    shown = " ".join(f"({x},{y})" for x, y in candidates[:12])
    more = f" ... (+{len(candidates) - 12})" if len(candidates) > 12 else ""
    entry = record["entry"]
    lines = [
        f"name:             {record['name']}",
        f"source:           {record['source']} ({record['format']})",
    ]
    if record["description"]:
        lines.append(f"description:      {record['description']}")
    lines += [
        f"size:             {record['width']} x {record['depth']} (width x depth)",
        f"sites:            {record['sites']}",
        f"blocks:           {record['blocks']} permanent, {record['temporary_blocks']} temporary",
        f"max height:       {record['max_height']}",
        f"bounding box:     x {box['x_min']}..{box['x_max']}, y {box['y_min']}..{box['y_max']}",
        f"outer perimeter:  {record['outer_perimeter_sites']} sites",
        f"entry candidates: {record['entry_candidate_count']} {shown}{more}".rstrip(),
        f"fixed entry:      {'none' if entry is None else tuple(entry)}",  # type: ignore[arg-type]
    ]
    reading = record.get("reading")
    if isinstance(reading, dict) and reading:
        lines.append("read as:")
        lines += [f"  {key.replace('_', ' ')}: {_value(value)}" for key, value in reading.items()]
    return "\n".join(lines)


def _value(value: object) -> str:
    if isinstance(value, list):
        return ", ".join(_value(v) for v in value)
    if isinstance(value, dict):
        return "; ".join(f"{k} {_value(v)}" for k, v in value.items())
    return "none" if value is None else str(value)


#: The file name that means standard input.
STDIN = "-"


def read_structure(file: str, fmt: str | None, reading: ReadOptions = DEFAULTS) -> Loaded:
    """The structure in ``file`` (``-``: standard input), its format and how it was read.

    Reader options the format does not use are noted on stderr.
    """
    from termesc.formats import read_bytes, read_file

    if file == STDIN:
        data = sys.stdin.buffer.read()
        loaded = read_bytes(data, "<stdin>", format=fmt.lower() if fmt else None,
                            options=reading)
        if loaded.structure.name == "<stdin>":  # no name in the content: not "<stdin>"
            loaded = replace(loaded, structure=replace(loaded.structure, name="stdin"))
    else:
        loaded = read_file(file, format=fmt, options=reading)
    note = ignored_note(file, loaded.format, loaded.ignored)
    if note:
        click.echo(note, err=True)
    return loaded


@click.command()
@click.argument("file", type=click.Path(dir_okay=True, allow_dash=True, path_type=str))
@click.option("--format", "fmt", type=FORMAT_CHOICE, default=None,
              help="Force the input format instead of sniffing it.")
@click.option("--json", "as_json", is_flag=True, help="Machine-readable JSON alone on stdout.")
@report_errors
@reader_options
def info(file: str, fmt: str | None, as_json: bool, reading: ReadOptions) -> None:
    """Show what FILE holds: sites, blocks, heights, bounding box, perimeter, entries.

    FILE may be - to read standard input (the format is then sniffed from the content).

    Exit codes: 0 ok, 3 the file cannot be read or makes no sense (with --json, the error
    is also printed on stdout as {"error": {...}}).
    """
    with json_errors(as_json):
        loaded = read_structure(file, fmt, reading)
    record = info_record(loaded.structure, loaded.format, loaded.reading)
    if as_json:
        click.echo(json.dumps(record, indent=2))
    else:
        click.echo(_text(record))


@click.command()
@click.argument("source", type=click.Path(dir_okay=True, allow_dash=True, path_type=str))
@click.argument("target", type=click.Path(dir_okay=False, path_type=str))
@click.option("--from", "from_fmt", type=FORMAT_CHOICE, default=None,
              help="Force the input format instead of sniffing it.")
@click.option("--to", "to_fmt", type=LazyChoice(_writable_formats, case_sensitive=False),
              default=None, help="Output format (default: from TARGET's extension).")
@report_errors
@reader_options
def convert(source: str, target: str, from_fmt: str | None, to_fmt: str | None,
            reading: ReadOptions) -> None:
    """Convert SOURCE (any readable format) to TARGET (hmap, csv, yaml, json, npy, vox, layers,
    schem, binvox).

    TARGET is written to a temporary file and renamed, so a failure never leaves half a file.
    SOURCE may be - to read standard input.

    Exit codes: 0 written, 3 SOURCE cannot be read or TARGET cannot be written (E005, or E006
    for a format with no writer, such as png).
    """
    from termesc.formats import load, save

    structure = read_structure(source, from_fmt, reading).structure
    out_fmt = to_fmt.lower() if to_fmt else None
    save(structure, target, format=out_fmt)
    for note in lost_in_conversion(structure, load(target, format=out_fmt)):
        click.echo(f"{target}: note: {note}", err=True)


def lost_in_conversion(before: Structure, after: Structure) -> list[str]:
    """What the written file does not hold that the source did (some formats cannot)."""
    notes = []
    if before.entry is not None and after.entry != before.entry:
        x, y = before.entry
        notes.append(f"this format cannot mark the fixed entry (x={x}, y={y}); it is dropped")
    if before.description and not after.description:
        notes.append("this format cannot hold the description; it is dropped")
    return notes


COMMANDS: list[click.Command] = [info, convert]
