"""Random pairs of heights for the trench tests: ``low`` and ``high`` at most 3 above it."""

from __future__ import annotations

import random

import numpy as np
import numpy.typing as npt


def low_and_high(rng: random.Random) -> tuple[npt.NDArray[np.int64], npt.NDArray[np.int64]]:
    """Heights of 1 to 5 rows and columns, ``low`` 0 to 5 high, ``high`` 0 to 3 above it."""
    depth, width = rng.randint(1, 5), rng.randint(1, 5)
    low = np.array([[rng.randint(0, 5) for _ in range(width)] for _ in range(depth)],
                   dtype=np.int64)
    high = low + np.array([[rng.randint(0, 3) for _ in range(width)] for _ in range(depth)],
                          dtype=np.int64)
    return low, high
