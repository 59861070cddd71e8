"""termesc: a structpath compiler, verifier and simulator for TERMES collective construction.

The public API, one function per stage (each imports its stage only when called):

- :func:`load` reads a structure file into a :class:`~termesc.structure.Structure`;
- :func:`compile` finds a structpath for a structure, or raises why none exists;
- :func:`verify` judges a structpath document against a structure;
- :func:`simulate` runs many robots on a structpath;
- :func:`render` draws a structure or a structpath.

``verify``, ``simulate`` and ``render`` are also the names of packages; once one is imported,
Python puts the package where the function was, and the package is callable the same way
(:mod:`termesc.callable_module`), so ``termesc.verify(...)`` works however often it is called.
"""

from __future__ import annotations

from typing import Any

__version__ = "0.1.0"

__all__ = ["__version__", "compile", "load", "render", "simulate", "verify"]


def load(path: str, format: str | None = None) -> Any:
    """Read a structure from ``path`` (format sniffed from content, then extension)."""
    from termesc.formats import load as _load

    return _load(path, format=format)


def compile(structure: Any, **options: Any) -> Any:
    """Compile ``structure`` into a verified structpath (see :mod:`termesc.search`)."""
    from termesc.search import compile_structure

    return compile_structure(structure, **options)


def verify(structure: Any, document: Any, **options: Any) -> Any:
    """Verify a structpath document (parsed JSON) against ``structure``."""
    from termesc.verify import verify as _verify

    return _verify(structure, document, **options)


def simulate(document: Any, **options: Any) -> Any:
    """Simulate robots building from a structpath document."""
    from termesc.simulate import simulate as _simulate

    return _simulate(document, **options)


def render(obj: Any, path: str, **options: Any) -> Any:
    """Draw a structure or structpath to ``path`` (.svg or .png)."""
    from termesc.render import render as _render

    return _render(obj, path, **options)
