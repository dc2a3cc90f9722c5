"""One palette for every picture: the particle modes' top/side view (halffold.render) and the
camera modes' compositor draw the same things in the simulator's colours (_core.PALETTE)."""

from __future__ import annotations

import gymnasium as gym
import halffold  # noqa: F401  (registers HalfFold-v0)
import numpy as np
from halffold import _core, render


def test_the_particle_view_takes_its_colours_from_the_simulators_palette() -> None:
    palette = {name: tuple(rgb) for name, rgb in _core.PALETTE}
    assert {"upper", "bottom", "gripper", "target", "table"} <= set(palette)
    assert render.UPPER == palette["upper"] and render.BOTTOM == palette["bottom"]
    assert render.GRIPPER == palette["gripper"] and render.PLACE == palette["target"]
    assert render.TABLE == palette["table"]


def test_both_renderers_draw_the_halves_in_the_same_colours() -> None:
    palette = {name: tuple(rgb) for name, rgb in _core.PALETTE}
    for obs_mode in ("particles", "camera"):
        env = gym.make("HalfFold-v0", obs_mode=obs_mode, render_mode="rgb_array")
        env.reset(seed=0)
        frame = env.render()
        colours = {tuple(int(v) for v in c) for c in np.asarray(frame).reshape(-1, 3)}
        assert palette["upper"] in colours and palette["bottom"] in colours, obs_mode
        env.close()
