"""HalfFold: a fast, reproducible cloth-folding benchmark (Rust simulator, Gymnasium API).

``import halffold`` registers ``HalfFold-v0``::

    import gymnasium as gym
    import halffold  # noqa: F401

    env = gym.make("HalfFold-v0")
    obs, info = env.reset(seed=0)
    obs, reward, terminated, truncated, info = env.step(env.action_space.sample())

    envs = gym.make_vec("HalfFold-v0", num_envs=8, vectorization_mode="vector_entry_point")
"""

from __future__ import annotations

from halffold import _core, exceptions
from halffold.config import PRESETS, EnvConfig, ResetOptions, build_config, preset
from halffold.env import HalfFoldEnv, HalfFoldState
from halffold.exceptions import *  # noqa: F403  (the exception classes, listed in exceptions.__all__)
from halffold.vector import HalfFoldVectorEnv

__version__: str = _core.__version__
#: The simulator's version string, carried by snapshots.
SIMULATOR_VERSION: str = _core.simulator_version()
#: The registered environment ids.
ENV_IDS: tuple[str, ...] = ("HalfFold-v0",)

__all__ = [
    "__version__",
    "SIMULATOR_VERSION",
    "ENV_IDS",
    "HalfFoldEnv",
    "HalfFoldState",
    "HalfFoldVectorEnv",
    *exceptions.__all__,
    "EnvConfig",
    "ResetOptions",
    "PRESETS",
    "preset",
    "build_config",
    "register_envs",
]


def register_envs() -> None:
    """Registers ``HalfFold-v0`` with Gymnasium (done on import; safe to call again)."""
    import gymnasium as gym

    if "HalfFold-v0" in gym.registry:
        return
    gym.register(
        id="HalfFold-v0",
        entry_point="halffold.env:HalfFoldEnv",
        vector_entry_point="halffold.vector:HalfFoldVectorEnv",
        # The step limit is part of the task (the gripper releases and the fold is scored), so it
        # ends episodes as a termination; no TimeLimit wrapper is added.
        max_episode_steps=None,
        reward_threshold=None,
        nondeterministic=False,
    )


register_envs()
