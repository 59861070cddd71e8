"""How numbers and sites are written in what termesc prints, the same in every command, and
how a count written in a file or an option is recognised (:func:`is_digits`).

The rule (docs/output.md): a site is ``(x,y)``, x the column and y the row, with no space; a
list of sites is separated by spaces; a ratio (a speed-up, a time over its lower bound) has two
decimals and an ``x``; counts of a thousand or more have thousands separators (``169,357
steps``); seconds have three decimals and `` s``. Coordinates in an input file's own axes (a
voxel of a Minecraft or NumPy file) keep their axis names, ``(x=1, y=2, z=3)``, since those
axes are the file's and not the height map's.

>>> site_text((3, 4)), sites_text([(0, 0), (1, 0)]), ratio_text(1.19047), count_text(169357)
('(3,4)', '(0,0) (1,0)', '1.19x', '169,357')
>>> sites_text([(i, 0) for i in range(5)], limit=3)
'(0,0) (1,0) (2,0) ... (+2)'
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence


def site_text(site: Sequence[int]) -> str:
    """``(x,y)``."""
    return f"({int(site[0])},{int(site[1])})"


def sites_text(sites: Iterable[Sequence[int]], limit: int | None = None) -> str:
    """Sites separated by spaces; past ``limit`` of them, how many more."""
    listed = list(sites)
    shown = listed if limit is None else listed[:limit]
    text = " ".join(site_text(s) for s in shown)
    if len(shown) < len(listed):
        text += f" ... (+{len(listed) - len(shown)})"
    return text


def ratio_text(ratio: float) -> str:
    """A ratio with two decimals and an ``x``: ``1.19x``."""
    return f"{ratio:.2f}x"


def count_text(count: int) -> str:
    """A whole number with thousands separators: ``169,357``."""
    return f"{int(count):,}"


def is_digits(text: str) -> bool:
    """Whether ``text`` is a count in ASCII digits: ``str.isdigit`` alone also takes ``²`` and
    other scripts' digits, which ``int`` refuses (latin-1 text decodes byte 0xB2 to ``²``).

    >>> is_digits("12"), is_digits("\xb2"), is_digits("")
    (True, False, False)
    """
    return text.isascii() and text.isdigit()
