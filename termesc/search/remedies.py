"""What would help when no structpath is found: a remedy for each kind of proof.

The proofs say why no structpath exists; a remedy says what to change where something would
help (a height-1 site for the entry, a staircase of temporary blocks for parts out of reach,
a branching structpath where a single path cannot do). It names sites of the structure.

>>> from termesc.structure import Structure
>>> entry_sites_text(Structure.from_rows([[1, 1, 1]]))
'(0,0) (1,0) (2,0)'
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from termesc.structure import Structure

if TYPE_CHECKING:
    from termesc.search.options import CompileOptions, CompileResult

#: Entry sites listed in a message before "and N more".
LISTED_SITES = 12


def entry_sites_text(structure: Structure, limit: int = LISTED_SITES) -> str:
    """The height-1 outer-perimeter sites (where an entry or exit can be), row by row."""
    sites = sorted(structure.entry_candidates, key=lambda s: (s[1], s[0]))
    text = " ".join(f"({x},{y})" for x, y in sites[:limit])
    return text + (f" and {len(sites) - limit} more" if len(sites) > limit else "")


def _lowest_perimeter_site(structure: Structure) -> tuple[int, int, int] | None:
    sites = sorted(structure.outer_perimeter, key=lambda s: (structure.height(s), s[1], s[0]))
    if not sites:
        return None
    x, y = sites[0]
    return x, y, structure.height(sites[0])


#: The proofs of a design that help (temporary blocks, stages) may get round.
HELPED = ("no-entry", "no-exit", "unreachable", "no-exit-part", "trench", "dead-end")


def _corners(structure: Structure) -> str:
    """The heights at the corners of the footprint's bounding box (0: no site there)."""
    import numpy as np

    ys, xs = np.nonzero(np.asarray(structure.target) > 0)
    x0, x1, y0, y1 = int(xs.min()), int(xs.max()), int(ys.min()), int(ys.max())
    box = [(x0, y0), (x1, y0), (x0, y1), (x1, y1)]
    return ", ".join(f"({x},{y}) {structure.height((x, y))} high" if structure.is_site((x, y))
                     else f"({x},{y}) empty" for x, y in box)


def remedy(structure: Structure, result: CompileResult, options: CompileOptions) -> str:
    """What would help, for a result that found no structpath ("" when nothing general would);
    under --strict, for the proofs help may get round, that compile without it tries help."""
    text = _remedy(structure, result, options)
    rule = str(result.stats.get("proof", ""))
    if options.strict and (rule in HELPED or "cannot be reached" in result.reason
                           or "no exit can exist" in result.reason):
        without = ("without --strict, compile tries temporary staircases and stages for this "
                   "design itself")
        return f"{text}; or {without}" if text else without
    return text


def _remedy(structure: Structure, result: CompileResult, options: CompileOptions) -> str:
    reason = result.reason
    rule = str(result.stats.get("proof", ""))
    if not structure.entry_candidates and any(structure.height(c) == 1
                                              for c in structure.outer_perimeter):
        return ("open the ground beside a height-1 site on the outer perimeter: lower a cell "
                "3 or more high on one side of the corridor robots would carry their blocks "
                "through to it (E624), or add a 1-high site where the ground round it is "
                "open")
    if not structure.entry_candidates or rule == "no-entry":
        low = _lowest_perimeter_site(structure)
        where = f" (the lowest is ({low[0]},{low[1]}), at {low[2]})" if low else ""
        return ("give the structure a height-1 site on its outer perimeter for the entry and "
                f"another for an exit: lower one to 1{where}, or add a 1-high site beside it")
    if rule == "no-free-exit" or "no site can be an exit" in reason:
        corners = _corners(structure)
        return ("robots leave from an exit: a height-1 site on the outer perimeter without "
                "sites on two opposite sides, such as a corner or a site that sticks out; "
                f"give the design one (its corners are {corners})")
    if rule == "no-exit" or "no exit can exist" in reason:
        return ("add a second height-1 site on the outer perimeter: robots leave the structure "
                f"from an exit; the ones there now: {entry_sites_text(structure)}")
    if rule in ("unreachable", "no-exit-part") or "cannot be reached" in reason:
        return ("parts out of reach of one-block steps need a staircase of temporary blocks: "
                "try --staircase auto, or lower the cliffs around them to steps of one block")
    if rule == "trench" or reason.startswith("trench"):
        return ("a site between two sites more than 2 higher cannot be reached safely: raise "
                "it, lower a neighbour, or fill it with temporary blocks (--staircase auto)")
    if rule == "dead-end":
        return ("give the dead end a second neighbour within one block of its height, or make "
                "it a height-1 site on the outer perimeter (an exit)")
    if options.mode == "path" and options.exit is None:
        return "a branching structpath may exist where a single path does not: try --mode graph"
    if options.entry is not None:
        return (f"the fixed entry limits the search: try without --entry, or another of "
                f"{entry_sites_text(structure)}")
    return ""
