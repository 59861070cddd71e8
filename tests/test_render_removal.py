"""Drawing temporary staircases: the removal path beside the build path (Fig. 7A), hatching in
every view, and animation frames of the staircase coming down."""

from __future__ import annotations

import io

import numpy as np
from PIL import Image

from termesc.render import picture_bytes
from termesc.render.animate import gif_bytes
from termesc.render.model import picture_input
from termesc.simulate import simulate
from tests.test_verify_removal import FIG1G_ROUTE, fig1g


def test_the_removal_path_is_drawn_in_its_own_colour() -> None:
    pic = picture_input(fig1g())
    assert pic.removal_paths == (tuple(FIG1G_ROUTE),)
    svg = picture_bytes(pic, "svg").decode("utf-8")
    assert svg.count('class="removal"') == len(FIG1G_ROUTE) - 1
    assert "removal path" in svg  # the legend key


def test_temporary_blocks_are_hatched_in_the_block_view() -> None:
    doc = fig1g()
    plain = dict(doc, structure={k: v for k, v in doc["structure"].items()
                                 if k != "temporary"})
    with_lines = np.asarray(Image.open(io.BytesIO(picture_bytes(picture_input(doc), "png",
                                                                view="iso"))))
    # the same heights, all permanent: the temporary faces (blue, hatched) are gone
    without = np.asarray(Image.open(io.BytesIO(picture_bytes(picture_input(plain), "png",
                                                             view="iso"))))
    hatch = np.array([0x2F, 0x4F, 0x7A])
    assert (with_lines[..., :3] == hatch).all(axis=-1).sum() > 50
    assert (without[..., :3] == hatch).all(axis=-1).sum() == 0


def test_animation_frames_show_the_staircase_coming_down() -> None:
    report = simulate(fig1g(), robots=4, seed=1, frame_every=10)
    data, count = gif_bytes(report.frames, picture_input(fig1g()))
    assert count == len(report.frames)
    with Image.open(io.BytesIO(data)) as gif:
        ink = []
        for i in range(gif.n_frames):
            gif.seek(i)
            rgb = np.asarray(gif.convert("RGB"))
            ink.append(int((rgb == (0x20, 0x20, 0x20)).all(axis=-1).sum()))  # hatching, text
    # the hatching of standing temporary blocks grows with the staircase and is gone at the end
    assert max(ink) > ink[-1] and max(ink) > ink[0]
