"""The removal plan of a structpath document (format 1.1), read for the simulator: the
hand-over protocol, the removal paths as site indices, and where robots climb on and step off.
"""

from __future__ import annotations

from collections.abc import Collection, Sequence
from dataclasses import dataclass
from typing import Any

from termesc.simulate.world import Cell, _cell, _fail, door_cell


@dataclass(frozen=True)
class RemovalWorld:
    """The removal plan of a structpath (format 1.1): the hand-over protocol, the removal paths
    as site indices, where each leaves the build path (-1: nowhere), and the ring positions
    robots climb onto each path from and come back to after stepping off its end."""

    handover: str
    routes: tuple[tuple[int, ...], ...]
    leaves: tuple[int, ...]
    entry_pos: tuple[int, ...]
    exit_pos: tuple[int, ...]



def permanent_heights(doc: dict[str, Any], coords: Sequence[Cell]) -> tuple[int, ...]:
    """Permanent heights per site (the document's heights, already checked by the world)."""
    rows = doc["structure"]["heights"]
    return tuple(int(rows[y][x]) for x, y in coords)


def read_removal(doc: dict[str, Any], index: dict[Cell, int], places: dict[Cell, int],
                 kept: Collection[Cell]) -> RemovalWorld | None:
    """The document's removal plan with site indices and doors (``places``: the walk position
    of each ring cell, :func:`termesc.simulate.world.ring_places`; ``kept``: the cells of the
    walk robots make); E403 where it does not fit."""
    plan = doc.get("removal")
    if plan is None:
        return None
    if not isinstance(plan, dict) or not isinstance(plan.get("paths"), list) or not plan["paths"]:
        raise _fail("'removal' must hold a non-empty list of 'paths'", "/removal")
    routes: list[tuple[int, ...]] = []
    leaves: list[int] = []
    entry_pos: list[int] = []
    exit_pos: list[int] = []
    for k, item in enumerate(plan["paths"]):
        where = f"/removal/paths/{k}"
        cells = [_cell(c, f"{where}/path/{i}") for i, c in enumerate(item.get("path") or [])]
        if not cells:
            raise _fail("a removal path needs at least one site", f"{where}/path")
        for i, c in enumerate(cells):
            if c not in index:
                raise _fail(f"removal path site {list(c)} is not a site", f"{where}/path/{i}")
            if i and abs(c[0] - cells[i - 1][0]) + abs(c[1] - cells[i - 1][1]) != 1:
                raise _fail(f"removal path steps {list(cells[i - 1])} -> {list(c)} are not "
                            "4-adjacent", f"{where}/path/{i}")
        routes.append(tuple(index[c] for c in cells))
        leaving = item.get("leaves_from")
        leaves.append(index.get(_cell(leaving, f"{where}/leaves_from"), -1)
                      if leaving is not None else -1)
        for end, towards, out in ((cells[0], cells[1:2], entry_pos),
                                  (cells[-1], cells[-2:-1], exit_pos)):
            door = _route_door(end, towards[0] if towards else None, places, kept)
            if door is None:
                raise _fail(f"removal path end {list(end)} has no ground cell beside it outside "
                            "the structure", where)
            out.append(door)
    return RemovalWorld(str(plan.get("handover", "barrier")), tuple(routes), tuple(leaves),
                        tuple(entry_pos), tuple(exit_pos))


def _route_door(end: Cell, towards: Cell | None, places: dict[Cell, int],
                kept: Collection[Cell]) -> int | None:
    """The walk position robots climb on at (or come back to beside) a removal path's end:
    its door (:func:`termesc.simulate.world.door_cell`: straight on from the path, else a ring
    cell beside it, one on the walk robots make, ``kept``, first); a door the walk leaves out
    (in a dead end, or a bay behind a one-cell neck) is served from its mouth (``places``)."""
    door = door_cell(end, towards, places, kept)
    return None if door is None else places[door]
