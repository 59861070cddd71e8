"""``termesc render``: a picture of a structure file or a structpath file."""

from __future__ import annotations

import importlib
import json
from pathlib import Path
from typing import Any

import click

from termesc.cli import report_errors
from termesc.errors import InputError, TermescError, UsageError
from termesc.structure import Structure

STRUCTPATH_FORMAT = "termesc.structpath"


def _structpath_format(path: Path) -> bool:
    """Whether ``path`` is a JSON file that says it is a structpath."""
    if path.suffix.lower() != ".json":
        return False
    try:
        with path.open("rb") as handle:
            head = handle.read(4096)
    except OSError:
        return False  # the structure reader reports the problem
    if STRUCTPATH_FORMAT.encode() not in head:
        return False
    try:
        doc = json.loads(path.read_bytes())
    except (ValueError, OSError):
        return True  # it names the format: let the structpath reader report the syntax error
    return isinstance(doc, dict) and doc.get("format") == STRUCTPATH_FORMAT


def _read_structpath(path: Path) -> dict[str, Any]:
    """The verifier's reader when present (it checks the schema), else plain JSON."""
    verify = importlib.import_module("termesc.verify")
    load_document = getattr(verify, "load_document", None)
    if load_document is not None:
        doc: dict[str, Any] = load_document(str(path))
        return doc
    try:
        parsed = json.loads(path.read_text(encoding="utf-8"))
    except UnicodeDecodeError as exc:
        raise InputError("E004", "not valid UTF-8 text", path=str(path)) from exc
    except json.JSONDecodeError as exc:
        raise InputError("E401", f"not valid JSON: {exc.msg}", path=str(path), line=exc.lineno,
                         col=exc.colno) from exc
    if not isinstance(parsed, dict):
        raise InputError("E402", "a structpath file holds a JSON object", path=str(path))
    return parsed


def read_picture_source(file: str) -> Structure | dict[str, Any]:
    """A structpath document or a structure, from any readable file."""
    path = Path(file)
    if not path.exists():
        raise InputError("E001", "file not found", path=file)
    if path.is_dir():
        raise InputError("E002", "is a directory, not a file", path=file)
    if _structpath_format(path):
        return _read_structpath(path)
    formats = importlib.import_module("termesc.formats")
    load = getattr(formats, "load", None)
    if load is None:
        raise InputError("E003", "no structure reader is available for this file", path=file)
    structure: Structure = load(file)
    return structure


@click.command("render")
@click.argument("file", type=click.Path(dir_okay=False))
@click.option("-o", "--output", "output", required=True, type=click.Path(dir_okay=False),
              help="Picture to write: .svg or .png.")
@click.option("--view", type=click.Choice(["top", "iso"]), default="top", show_default=True,
              help="top: heights and the structpath (Fig. 5A); iso: blocks in 3D (PNG only).")
@click.option("--cell-px", type=click.IntRange(min=1), default=None,
              help="Cell size in pixels (default: scaled to the grid).")
@click.option("--numbers/--no-numbers", "show_numbers", default=None,
              help="Heights in the cells (default: when cells are big enough).")
@report_errors
def render(file: str, output: str, view: str, cell_px: int | None,
           show_numbers: bool | None) -> None:
    """Draw FILE (a structure in any readable format, or a structpath JSON) to OUTPUT."""
    from termesc.render import output_format
    from termesc.render import render as draw

    output_format(output)  # a wrong extension is a usage error before any reading
    if view == "iso" and Path(output).suffix.lower() != ".png":
        raise UsageError("E503", "the iso view is drawn as PNG only: use an .png output",
                         path=output)
    source = read_picture_source(file)
    try:
        draw(source, output, view=view, cell_px=cell_px, show_numbers=show_numbers)
    except TermescError as err:
        if err.location.path is None and err.exit_code == InputError.exit_code:
            err.with_path(file)
        raise
    click.echo(f"wrote {output}")


COMMANDS: list[click.Command] = [render]
