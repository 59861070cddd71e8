"""The ``termesc`` command line: the only place that prints, reads argv or picks an exit code.

Each group of commands lives in a module of this package that exposes ``COMMANDS``, a list of
click commands; :data:`COMMAND_MODULES` lists them in the order ``--help`` shows them.
"""

from __future__ import annotations

import importlib
import sys
from collections.abc import Callable, Sequence
from typing import Any, TypeVar

import click

from termesc import __version__
from termesc.errors import (
    EXIT_BROKEN_PIPE,
    EXIT_INTERNAL,
    EXIT_INTERRUPTED,
    EXIT_USAGE,
    TermescError,
)

COMMAND_MODULES = ("info", "compile", "verify", "simulate", "render", "check")

F = TypeVar("F", bound=Callable[..., Any])


def report_errors(func: F) -> F:
    """Turn termesc errors into ``path:line:col: error[CODE]: message`` and their exit code.

    Anything else is an internal error (exit 70) with a one-line message, never a traceback
    (set ``TERMESC_DEBUG=1`` to see one).
    """
    import functools
    import os

    @functools.wraps(func)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        try:
            return func(*args, **kwargs)
        except TermescError as err:
            click.echo(err.render(), err=True)
            sys.exit(err.exit_code)
        except (click.exceptions.Exit, click.exceptions.Abort, click.ClickException):
            raise
        except KeyboardInterrupt:
            click.echo("termesc: interrupted", err=True)
            sys.exit(EXIT_INTERRUPTED)
        except BrokenPipeError:
            # the reader of our output went away (e.g. `termesc check | head`): stop quietly,
            # and keep Python from complaining again when it flushes stdout at exit
            devnull = os.open(os.devnull, os.O_WRONLY)
            os.dup2(devnull, sys.stdout.fileno())
            sys.exit(EXIT_BROKEN_PIPE)
        except Exception as exc:  # the last line of defence: no traceback for users
            if os.environ.get("TERMESC_DEBUG"):
                raise
            click.echo(f"termesc: internal error: {type(exc).__name__}: {exc}", err=True)
            sys.exit(EXIT_INTERNAL)

    return wrapper  # type: ignore[return-value]


class LazyChoice(click.Choice[str]):
    """A :class:`click.Choice` whose choices are read when first needed.

    The lists of formats and methods live in modules that import numpy; reading them only when
    an option is parsed or its help shown keeps ``termesc --version`` and ``--help`` fast.
    """

    def __init__(self, load: Callable[[], Sequence[str]], case_sensitive: bool = True) -> None:
        self._load = load
        self._loaded: tuple[str, ...] | None = None
        self.case_sensitive = case_sensitive

    @property
    def choices(self) -> tuple[str, ...]:
        if self._loaded is None:
            self._loaded = tuple(self._load())
        return self._loaded

    @choices.setter
    def choices(self, value: Sequence[str]) -> None:
        self._loaded = tuple(value)


class TermescGroup(click.Group):
    """Click group whose usage errors exit with termesc's usage code."""

    def main(self, *args: Any, **kwargs: Any) -> Any:
        kwargs.setdefault("standalone_mode", True)
        try:
            return super().main(*args, **kwargs)
        except SystemExit as exc:
            if exc.code == 2:
                sys.exit(EXIT_USAGE)
            raise


@click.group(cls=TermescGroup, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, prog_name="termesc")
def main() -> None:
    """termesc: compile, verify and simulate structpaths for TERMES robot construction.

    Exit codes: 0 ok, 1 design rejected, 2 usage, 3 input error, 4 search gave up,
    70 internal error, 130 interrupted, 141 standard output closed early. Error codes:
    docs/errors.md.
    """


for _name in COMMAND_MODULES:
    _module = importlib.import_module(f"termesc.cli.{_name}")
    for _command in _module.COMMANDS:
        main.add_command(_command)
