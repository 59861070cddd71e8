"""Graph compilation (not written yet)."""

from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from termesc.search import CompileOptions, CompileResult
    from termesc.structure import Structure


def compile_graph(structure: Structure, options: CompileOptions) -> CompileResult:
    raise NotImplementedError("graph compiler not written yet")
