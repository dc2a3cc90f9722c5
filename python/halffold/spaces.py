"""The Gymnasium spaces of ``HalfFold-v0``, sized from the bounds the simulator reports (every
observation it emits lies within them), and the layout of the ``particles_flat`` vector (the
simulator's, ``_core.flat_layout``)."""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium import spaces

from halffold import _core

__all__ = ["make_spaces", "flat_slices", "action_space"]


def action_space() -> spaces.Box:
    """``Box(-1, 1, (3,), float32)``: the gripper moves by ``action * v`` metres."""
    return spaces.Box(-1.0, 1.0, shape=(3,), dtype=np.float32)


def make_spaces(bounds: dict[str, Any], obs_mode: str) -> tuple[spaces.Space[Any], spaces.Box]:
    """The (observation, action) spaces of one env, from its core's ``bounds``."""
    p, max_steps = int(bounds["particles"]), int(bounds["max_steps"])
    g_low, g_high = (np.asarray(b, dtype=np.float32) for b in bounds["gripper"])
    p_low, p_high = (np.asarray(b, dtype=np.float32) for b in bounds["points"])
    common: dict[str, spaces.Space[Any]] = {
        "gripper": spaces.Box(g_low, g_high, dtype=np.float32),
        "place": spaces.Box(p_low, p_high, dtype=np.float32),
        "step": spaces.Discrete(max_steps + 1),
    }
    if obs_mode == "rgbd":
        c, h, w = bounds["images"]
        images: dict[str, spaces.Space[Any]] = {
            "depth": spaces.Box(0.0, float(bounds["depth_max"]), shape=(c, h, w), dtype=np.float32),
            "rgb": spaces.Box(0, 255, shape=(c, h, w, 3), dtype=np.uint8),
        }
        return spaces.Dict({**images, **common}), action_space()
    if obs_mode in ("camera", "camera_nolabel"):
        m = int(bounds["max_points"])
        low, high = np.minimum(p_low, 0.0), np.maximum(p_high, 0.0)  # padding is (0, 0, 0)
        cloud: dict[str, spaces.Space[Any]] = {
            "points": spaces.Box(np.tile(low, (m, 1)), np.tile(high, (m, 1)), dtype=np.float32),
            "labels": spaces.Box(-1, 1, shape=(m,), dtype=np.int8),
            "valid": spaces.MultiBinary(m),
        }
        return spaces.Dict({**cloud, **common}), action_space()
    if obs_mode == "particles":
        particles: dict[str, spaces.Space[Any]] = {
            "points": spaces.Box(np.tile(p_low, (p, 1)), np.tile(p_high, (p, 1)), dtype=np.float32),
            "labels": spaces.Box(0, 1, shape=(p,), dtype=np.int8),
        }
        return spaces.Dict({**particles, **common}), action_space()
    parts = {
        "points": (np.tile(p_low, p), np.tile(p_high, p)),
        "labels": (np.zeros(p), np.ones(p)),
        "gripper": (g_low, g_high),
        "place": (p_low, p_high),
        "step": (np.zeros(1), np.full(1, float(max_steps))),
    }
    order = [name for name, _ in _core.flat_layout(p)]
    low = np.concatenate([parts[name][0] for name in order]).astype(np.float32)
    high = np.concatenate([parts[name][1] for name in order]).astype(np.float32)
    return spaces.Box(low, high, dtype=np.float32), action_space()


def flat_slices(num_particles: int) -> dict[str, slice]:
    """Where each part of the ``particles_flat`` vector lies (the simulator's layout)."""
    slices, start = {}, 0
    for name, length in _core.flat_layout(num_particles):
        slices[name] = slice(start, start + length)
        start += length
    return slices
