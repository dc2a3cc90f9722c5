"""Stable-Baselines3 ``VecEnv`` over HalfFold's native batch: no wrapper code to write.

::

    from stable_baselines3 import PPO
    import halffold.sb3

    venv = halffold.sb3.make_vec_env(8, seed=0)          # dict observations
    PPO("MultiInputPolicy", venv, n_steps=64).learn(2_000)

    venv = halffold.sb3.make_vec_env(8, obs_mode="particles_flat")
    PPO("MlpPolicy", venv).learn(2_000)

SB3's conventions: an env that ends is reset at once, its last observation goes in
``info["terminal_observation"]``, and ``info["TimeLimit.truncated"]`` is False (HalfFold's step
limit is a termination: the fold is scored). Seeds follow SB3's ``seed(s)``: env i gets ``s + i``,
as in the Gymnasium vector env, so env i equals a single ``HalfFold-v0`` reset with that seed.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from stable_baselines3.common.vec_env import VecEnv, VecMonitor
from stable_baselines3.common.vec_env.base_vec_env import VecEnvIndices, VecEnvObs, VecEnvStepReturn

from halffold.config import to_json
from halffold.exceptions import ConfigError
from halffold.vector import HalfFoldVectorEnv, batch_seeds

__all__ = ["HalfFoldSB3VecEnv", "make_vec_env"]


class HalfFoldSB3VecEnv(VecEnv):
    """SB3 ``VecEnv`` over :class:`~halffold.HalfFoldVectorEnv`'s native batch. Takes the env's
    kwargs (``cloth``, ``randomize``, ``obs_mode``, ``max_steps``, ``preset``, ``config``,
    ``render_mode``)."""

    def __init__(self, num_envs: int, **kwargs: Any) -> None:
        self.vec = HalfFoldVectorEnv(num_envs=num_envs, **kwargs)
        self.render_mode = self.vec.render_mode
        self._actions: np.ndarray | None = None
        super().__init__(self.vec.num_envs, self.vec.single_observation_space, self.vec.single_action_space)

    # -- VecEnv API ----------------------------------------------------------------------------

    def reset(self) -> VecEnvObs:
        options = [o for o in self._options if o]
        if options and (len(options) != self.num_envs or any(o != options[0] for o in options)):
            raise ConfigError("set_options: HalfFold's batch takes the same options for every env", field="options")
        seeds = batch_seeds(list(self._seeds), self.num_envs)
        options_json = to_json(options[0]) if options else None
        obs, infos = self.vec.core.reset(seeds, options_json, None)
        self.reset_infos = list(infos)
        self._reset_seeds()
        self._reset_options()
        return obs

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = np.asarray(actions, dtype=np.float32).reshape(self.num_envs, 3)

    def step_wait(self) -> VecEnvStepReturn:
        if self._actions is None:
            raise RuntimeError("step_wait() called before step_async()")
        # SB3 resets ended envs at once and reports the last observation in the info.
        obs, reward, terminated, infos, _ = self.vec.step_raw(self._actions, autoreset=False)
        self._actions = None
        infos = list(infos)
        if terminated.any():
            for i in np.flatnonzero(terminated):
                infos[i]["terminal_observation"] = _index(obs, int(i))
            obs, reset_infos = self.vec.core.reset([None] * self.num_envs, None, [bool(t) for t in terminated])
            for i in np.flatnonzero(terminated):
                self.reset_infos[int(i)] = reset_infos[int(i)]
        for info in infos:
            info["TimeLimit.truncated"] = False
        return obs, reward.astype(np.float32), terminated.copy(), infos

    def close(self) -> None:
        self.vec.close()

    def get_images(self) -> Sequence[np.ndarray | None]:
        frames = self.vec.render()
        return list(frames) if frames is not None else [None] * self.num_envs

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        value = getattr(self.vec, attr_name)  # shared by every env of the batch
        return [value for _ in self._get_indices(indices)]

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        raise AttributeError(f"HalfFold's batch shares its attributes; cannot set {attr_name!r} per env")

    def env_method(
        self, method_name: str, *method_args: Any, indices: VecEnvIndices = None, **method_kwargs: Any
    ) -> list[Any]:
        raise AttributeError(f"HalfFold's batch has no per-env method {method_name!r}")

    def env_is_wrapped(self, wrapper_class: type[gym.Wrapper], indices: VecEnvIndices = None) -> list[bool]:
        return [False for _ in self._get_indices(indices)]


def _index(obs: Any, i: int) -> Any:
    if isinstance(obs, dict):
        return {k: v[i].copy() for k, v in obs.items()}
    return obs[i].copy()


def make_vec_env(
    n: int,
    *,
    seed: int | None = None,
    monitor: bool = True,
    **kwargs: Any,
) -> VecEnv:
    """An SB3 ``VecEnv`` of ``n`` HalfFold envs stepped natively in Rust.

    Args:
        n: number of envs.
        seed: if given, env i's first reset uses ``seed + i``.
        monitor: wrap in SB3's ``VecMonitor`` so that episode returns and lengths are logged.
        **kwargs: the env's kwargs (``cloth``, ``randomize``, ``obs_mode``, ``max_steps``, ...).
    """
    venv: VecEnv = HalfFoldSB3VecEnv(n, **kwargs)
    if seed is not None:
        venv.seed(seed)
    if monitor:
        venv = VecMonitor(venv, info_keywords=("final_iou",))
    return venv
