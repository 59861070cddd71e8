"""The robot model's rule written out again, for tests to replay witnesses independently."""

from __future__ import annotations

from typing import Any

from termesc.structure import Site


def targets(doc: dict[str, Any]) -> dict[Site, int]:
    structure = doc["structure"]
    temp = structure.get("temporary")
    return {(x, y): h + (temp[y][x] if temp else 0)
            for y, row in enumerate(structure["heights"]) for x, h in enumerate(row)
            if h + (temp[y][x] if temp else 0) > 0}


def rule_holds(doc: dict[str, Any], h: dict[Site, int], x: Site) -> bool:
    """Whether the robot rule lets a block go on site ``x`` in heights ``h``."""
    t = targets(doc)
    succ = [tuple(b) for a, b in doc["edges"] if tuple(a) == x]
    pred = [tuple(a) for a, b in doc["edges"] if tuple(b) == x]
    if h[x] >= t[x]:
        return False
    if not succ and h[x] != 0:  # the ground beyond an exit
        return False
    return (all(h[y] == h[x] for y in succ)  # type: ignore[index]
            and all(h[p] == h[x] + 1 or h[p] == h[x] == t[p] for p in pred))  # type: ignore[index]


def replay(doc: dict[str, Any], witness: list[Site]) -> dict[Site, int]:
    """Heights after attaching ``witness`` in order; asserts each attachment is allowed."""
    h = dict.fromkeys(targets(doc), 0)
    h[(doc["entry"][0], doc["entry"][1])] = 1
    for x in witness:
        assert rule_holds(doc, h, x), f"witness attaches at {x} where the rule forbids it"
        h[x] += 1
    return h


def opposite_pairs(x: Site) -> list[tuple[Site, Site]]:
    return [((x[0], x[1] - 1), (x[0], x[1] + 1)), ((x[0] - 1, x[1]), (x[0] + 1, x[1]))]


def ends_in_sandwich(doc: dict[str, Any], witness: list[Site]) -> bool:
    """Whether the last block of ``witness`` goes in between two blocks at its level."""
    *before, last = witness
    h = replay(doc, before)
    assert rule_holds(doc, h, last)
    level = h[last] + 1
    return any(h.get(a, 0) >= level and h.get(b, 0) >= level for a, b in opposite_pairs(last))
