"""One palette for every picture: the particle modes' top/side view (halffold.render) and the
camera modes' compositor draw the same things in the same colours, the documented ones
(``env/src/palette.rs``), written out here rather than read from ``_core.PALETTE``."""

from __future__ import annotations

import gymnasium as gym
import halffold  # noqa: F401  (registers HalfFold-v0)
import numpy as np
from halffold import _core, render

#: The documented colours (RGB), independent of the code that defines them.
EXPECTED = {
    "upper": (220, 90, 60),  # orange, the half being folded
    "bottom": (60, 125, 210),  # blue
    "gripper": (45, 45, 45),
    "target": (80, 200, 80),  # green, where the fold goes
    "table": (140, 140, 135),
}


def test_the_palette_is_the_documented_one() -> None:
    palette = {name: tuple(int(v) for v in rgb) for name, rgb in _core.PALETTE}
    assert {name: palette[name] for name in EXPECTED} == EXPECTED
    assert (render.UPPER, render.BOTTOM, render.GRIPPER, render.PLACE, render.TABLE) == tuple(
        EXPECTED[k] for k in ("upper", "bottom", "gripper", "target", "table")
    )


def test_both_renderers_draw_the_halves_in_the_documented_colours() -> None:
    for obs_mode in ("particles", "camera"):
        env = gym.make("HalfFold-v0", obs_mode=obs_mode, render_mode="rgb_array")
        env.reset(seed=0)
        frame = np.asarray(env.render()).reshape(-1, 3)
        env.close()
        for name in ("upper", "bottom"):
            count = int(np.all(frame == np.array(EXPECTED[name], np.uint8), axis=1).sum())
            assert count > 100, (obs_mode, name, count)  # a half, not a stray pixel
