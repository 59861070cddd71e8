"""Animated GIFs of hand-made simulation frames: frame counts, size bound, robot marks."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest
from PIL import Image

from termesc.errors import UsageError
from termesc.render import colours
from termesc.render.animate import (
    MIN_FRAMES_BEFORE_SHRINKING,
    cell_centre,
    default_gif_cell_px,
    gif_size,
    write_gif,
)
from termesc.render.model import picture_input
from termesc.simulate.frames import Frame, RobotMark

ROW: dict[str, Any] = {
    "format": "termesc.structpath",
    "format_version": "1.0",
    "structure": {"name": "row", "width": 4, "depth": 1, "heights": [[1, 2, 2, 1]]},
    "kind": "path",
    "entry": [0, 0],
    "exits": [[3, 0]],
    "edges": [[[0, 0], [1, 0]], [[1, 0], [2, 0]], [[2, 0], [3, 0]]],
    "path": [[0, 0], [1, 0], [2, 0], [3, 0]],
}


def row_run() -> list[Frame]:
    """A robot bringing the six blocks of ROW one by one, walking around from the ground."""
    order = [(0, 0), (1, 0), (2, 0), (3, 0), (1, 0), (2, 0)]  # marker first, Alg. 1 order
    heights = np.zeros((1, 4), dtype=np.int64)
    frames = [Frame(0, heights.copy(), (RobotMark(0, -1, 0, True, False),))]
    step = 0
    for x, y in order:
        step += 3
        frames.append(Frame(step, heights.copy(), (RobotMark(0, x, y, True, True),)))
        heights[y, x] += 1
        step += 1
        frames.append(Frame(step, heights.copy(), (RobotMark(0, 4, 0, False, False),)))
    return frames


def test_frame_count_and_size(tmp_path: Path) -> None:
    frames = row_run()
    out = tmp_path / "row.gif"
    written = write_gif(frames, ROW, str(out), cell_px=20)
    with Image.open(out) as image:
        assert image.format == "GIF"
        assert getattr(image, "n_frames", 1) == written == len(frames) == 13
        assert image.size == gif_size(4, 1, 20)
        image.seek(written - 1)
        last = np.asarray(image.convert("RGB"))
    # the last frame shows the finished row: the taller middle cells in the height-2 shade
    # (a quarter cell off the centre, clear of the structpath's arrow)
    cx, cy = cell_centre(picture_input(ROW), 20, 1, 0)
    assert tuple(last[int(cy) - 5, int(cx)]) == colours.hex_to_rgb(colours.height_colour(2, 2))


def test_robot_marks_show_whether_they_carry(tmp_path: Path) -> None:
    heights = np.zeros((1, 4), dtype=np.int64)
    frame = Frame(7, heights, (RobotMark(0, -1, 0, True, False), RobotMark(1, 4, 0, False, False)))
    out = tmp_path / "marks.gif"
    assert write_gif([frame], ROW, str(out), cell_px=24) == 1
    rgb = np.asarray(Image.open(out).convert("RGB"))
    pic = picture_input(ROW)

    def at(x: int, y: int, dx: float = 0.0, dy: float = 0.0) -> tuple[int, ...]:
        cx, cy = cell_centre(pic, 24, x, y)
        return tuple(int(v) for v in rgb[int(cy + dy), int(cx + dx)])

    # a robot carrying a block is red, with the block on its back; an empty one is white
    assert at(-1, 0, dx=6) == colours.hex_to_rgb(colours.ROBOT_CARRYING)
    assert at(-1, 0) != at(-1, 0, dx=6)  # the block
    assert at(4, 0) == colours.hex_to_rgb(colours.ROBOT_EMPTY)
    assert at(3, 0, dy=-6) == colours.hex_to_rgb(colours.UNBUILT)


def test_size_bound_drops_frames_evenly_and_deterministically(tmp_path: Path) -> None:
    rng = np.random.default_rng(3)
    side = 12
    target = rng.integers(1, 9, size=(side, side))
    doc = {**ROW, "structure": {"name": "noise", "width": side, "depth": side,
                                "heights": target.tolist()}, "edges": [], "exits": [],
           "path": None}
    frames = []
    for step in range(60):
        heights = np.minimum(target, rng.integers(0, 9, size=(side, side)))
        robots = tuple(RobotMark(i, int(rng.integers(-1, side + 1)),
                                 int(rng.integers(-1, side + 1)), bool(rng.integers(2)), True)
                       for i in range(6))
        frames.append(Frame(step, heights, robots))
    full = tmp_path / "full.gif"
    assert write_gif(frames, doc, str(full), max_bytes=10**9) == 60
    limit = full.stat().st_size // 2
    a, b = tmp_path / "a.gif", tmp_path / "b.gif"
    written = write_gif(frames, doc, str(a), max_bytes=limit)
    assert a.stat().st_size <= limit
    assert MIN_FRAMES_BEFORE_SHRINKING <= written < len(frames)
    assert write_gif(frames, doc, str(b), max_bytes=limit) == written
    assert a.read_bytes() == b.read_bytes()
    with Image.open(a) as image:
        assert getattr(image, "n_frames", 1) == written
        assert image.size == gif_size(side, side, default_gif_cell_px(side, side))
    # a tighter bound shrinks the cells once frames are down to the minimum
    c = tmp_path / "c.gif"
    tight = full.stat().st_size // 8
    n = write_gif(frames, doc, str(c), max_bytes=tight)
    assert c.stat().st_size <= tight
    assert n <= MIN_FRAMES_BEFORE_SHRINKING
    with Image.open(c) as image:
        assert image.size[1] < gif_size(side, side, default_gif_cell_px(side, side))[1]


def test_impossible_bound_and_bad_frames_are_refused(tmp_path: Path) -> None:
    frames = row_run()
    with pytest.raises(UsageError):
        write_gif(frames, ROW, str(tmp_path / "x.gif"), max_bytes=50)
    with pytest.raises(ValueError):
        write_gif([], ROW, str(tmp_path / "y.gif"))
    wrong = [Frame(0, np.zeros((2, 2), dtype=np.int64), ())]
    with pytest.raises(ValueError):
        write_gif(wrong, ROW, str(tmp_path / "z.gif"))
    assert list(tmp_path.iterdir()) == []


def test_robots_far_off_the_grid_are_left_out_not_an_error(tmp_path: Path) -> None:
    heights = np.zeros((1, 4), dtype=np.int64)
    frame = Frame(1, heights, (RobotMark(0, -9, 40, True, False), RobotMark(1, 0, 0, True, True)))
    out = tmp_path / "far.gif"
    assert write_gif([frame, Frame(2, heights, ())], ROW, str(out), cell_px=10) == 2
    with Image.open(out) as image:
        assert image.size == gif_size(4, 1, 10)
