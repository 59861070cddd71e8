"""``termesc render``: a picture of a structure file or a structpath file."""

from __future__ import annotations

from pathlib import Path

import click

from termesc.cli import report_errors
from termesc.errors import InputError, TermescError, UsageError


@click.command("render")
@click.argument("file", type=click.Path())
@click.option("-o", "--output", "output", required=True, type=click.Path(),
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
    """Draw FILE (a structure in any readable format, or a structpath JSON) to OUTPUT.

    Exit codes: 0 written, 2 bad options (the iso view to .svg), 3 FILE cannot be read or
    OUTPUT cannot be written.
    """
    from termesc.render import output_format
    from termesc.render import render as draw
    from termesc.render.source import read_picture_source

    if Path(output).resolve() == Path(file).resolve():
        raise UsageError("E503", "the picture would overwrite the file it is drawn from",
                         path=output)
    if Path(output).is_dir():
        raise InputError("E005", "is a folder: give the picture a file name", path=output)
    output_format(output)  # a wrong extension is refused before any reading
    if view == "iso" and Path(output).suffix.lower() != ".png":
        raise UsageError("E503", "the iso view is drawn as PNG only: use a .png output",
                         path=output)
    source = read_picture_source(file)
    try:
        draw(source, output, view=view, cell_px=cell_px, show_numbers=show_numbers)
    except TermescError as err:
        if err.exit_code == InputError.exit_code:
            err.with_path(file)  # a bad document: point at the file it came from
        raise
    click.echo(f"wrote {output}")


COMMANDS: list[click.Command] = [render]
