"""Colours shared by every picture: a sequential height palette and the marks of Fig. 5 and 6.

Heights run from light (low) to dark (high) along ColorBrewer's YlOrBr ramp, so that the paper's
green (split) and blue (merge) marks stand out from every shade.

>>> height_colour(1, 1), height_colour(2, 2) == height_colour(2, 4)
('#fff7bc', True)
>>> height_colour(1, 9), height_colour(9, 9)
('#fff7bc', '#662506')
>>> text_colour(height_colour(9, 9))
'#ffffff'
"""

from __future__ import annotations

from functools import lru_cache

#: ColorBrewer YlOrBr (9 classes) without its near-white first class.
RAMP: tuple[str, ...] = (
    "#fff7bc", "#fee391", "#fec44f", "#fe9929", "#ec7014", "#cc4c02", "#993404", "#662506",
)

#: Structures up to this many levels above 1 share their shades (see height_colour).
SHORT_SPAN = 3

BACKGROUND = "#ffffff"
GRID_EMPTY = "#f3f3f3"  # an in-grid cell with no block
GRID_LINE = "#7a7a7a"
INK = "#202020"  # arrows, text on light cells
SPLIT = "#1a9850"  # Fig. 6: split sites in green
MERGE = "#2166ac"  # Fig. 6: merge sites in blue
ENTRY = "#b2182b"  # the entry arrow and marker
EXIT = "#b2182b"
HATCH = "#505050"  # temporary blocks (top view)
REMOVAL = "#3b4cc0"  # Fig. 7A: the staircase-only (removal) path, beside the build path
UNBUILT = "#cdcdcd"  # animation: a site with no block yet
ROBOT_EMPTY = "#ffffff"
ROBOT_CARRYING = "#d62728"

#: Isometric faces: (top, left/front, right/side) for permanent and temporary blocks.
ISO_PERMANENT: tuple[str, str, str] = ("#e6c89a", "#c49a63", "#9c7443")
ISO_TEMPORARY: tuple[str, str, str] = ("#a9cdf0", "#6f9fd3", "#4a77ad")
ISO_EDGE = "#4d3a22"
ISO_HATCH = "#2f4f7a"  # lines across temporary faces
ISO_GROUND = "#ececec"


@lru_cache(maxsize=4096)
def hex_to_rgb(colour: str) -> tuple[int, int, int]:
    """``"#rrggbb"`` to an RGB triple.

    >>> hex_to_rgb("#1a9850")
    (26, 152, 80)
    """
    value = colour.lstrip("#")
    return (int(value[0:2], 16), int(value[2:4], 16), int(value[4:6], 16))


def rgb_to_hex(rgb: tuple[int, int, int]) -> str:
    return "#{:02x}{:02x}{:02x}".format(*rgb)


def _mix(a: str, b: str, t: float) -> str:
    ra, rb = hex_to_rgb(a), hex_to_rgb(b)
    mixed = tuple(round(x + (y - x) * t) for x, y in zip(ra, rb, strict=True))
    return rgb_to_hex((mixed[0], mixed[1], mixed[2]))


@lru_cache(maxsize=65536)
def height_colour(height: int, max_height: int) -> str:
    """The shade of a cell of ``height`` blocks in a structure at most ``max_height`` tall."""
    if height <= 0:
        return GRID_EMPTY
    # low structures use only the light part of the ramp, so one height keeps one shade
    # whatever the tallest site, and black arrows and numbers stay readable
    t = (min(height, max_height) - 1) / max(max_height - 1, SHORT_SPAN)
    pos = t * (len(RAMP) - 1)
    i = min(int(pos), len(RAMP) - 2)
    return _mix(RAMP[i], RAMP[i + 1], pos - i)


def luminance(colour: str) -> float:
    """Relative brightness in [0, 1] (Rec. 601 weights: enough to pick a text colour)."""
    r, g, b = hex_to_rgb(colour)
    return (0.299 * r + 0.587 * g + 0.114 * b) / 255.0


def text_colour(background: str) -> str:
    """Black or white, whichever reads better on ``background``."""
    return INK if luminance(background) > 0.5 else "#ffffff"


def shade(colour: str, factor: float) -> str:
    """Darken (factor < 1) or lighten (factor > 1, towards white) a colour."""
    if factor >= 1.0:
        return _mix(colour, "#ffffff", min(factor - 1.0, 1.0))
    return _mix(colour, "#000000", 1.0 - factor)
