"""The native batched ``HalfFold-v0``: N envs stepped in Rust across threads (rayon).

``gymnasium.make_vec("HalfFold-v0", num_envs=n, vectorization_mode="vector_entry_point")``
returns a :class:`HalfFoldVectorEnv`. Autoreset is Gymnasium's ``NEXT_STEP``: an env that ended
on the previous ``step`` is reset on this one and returns its reset observation, reward 0,
terminated False. ``reset(seed=s)`` seeds env i with ``s + i``; a list of seeds is taken as given; without a seed,
each env draws its own from entropy at its first reset (so the envs differ).
Env i then equals a single ``HalfFold-v0`` reset with its seed, step for step, across episodes,
in the camera modes too (one perceiver per env, seeded like the single env's).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from halffold import _core
from halffold.config import EnvConfig, PerceptionConfig, to_json
from halffold.env import check_render_mode, check_seed, describe_core, env_args
from halffold.exceptions import ConfigError
from halffold.render import annotate
from halffold.spaces import flat_slices, make_spaces

__all__ = ["HalfFoldVectorEnv", "batch_seeds"]


def _check_num_envs(num_envs: Any) -> int:
    if isinstance(num_envs, bool) or not isinstance(num_envs, (int, np.integer)) or num_envs < 1:
        raise ConfigError(f"num_envs must be an int >= 1, got {num_envs!r}", field="num_envs")
    return int(num_envs)


def batch_seeds(seed: int | Sequence[int | None] | None, num_envs: int) -> list[int | None]:
    """Gymnasium's convention: None -> no seeds, an int s -> s + i, a sequence -> as given."""
    if seed is None:
        return [None] * num_envs
    if isinstance(seed, (int, np.integer)) and not isinstance(seed, bool):
        base = check_seed(seed)
        assert base is not None
        return [check_seed(base + i) for i in range(num_envs)]
    if isinstance(seed, (list, tuple, np.ndarray)):
        seeds = list(seed)
        if len(seeds) != num_envs:
            raise ConfigError(f"seed: expected {num_envs} seeds, got {len(seeds)}", field="seed")
        return [check_seed(s, f"seed[{i}]") for i, s in enumerate(seeds)]
    raise ConfigError(f"seed must be None, an int or a list of {num_envs} ints, got {seed!r}", field="seed")


class HalfFoldVectorEnv(VectorEnv[Any, np.ndarray, np.ndarray]):
    """N ``HalfFold-v0`` envs in one native batch. Same kwargs as :class:`~halffold.HalfFoldEnv`
    plus ``num_envs``; observations and actions are the single env's, batched (leading N).

    ``reset(options=...)`` takes the single env's ``{"cloth": ..., "pose": ...}`` (applied to
    every env reset) and Gymnasium's ``"reset_mask"`` (bool (N,): reset only those envs).

    ``infos`` follow Gymnasium's vector convention: each key of the single env's info holds an
    (N, ...) array and ``"_key"`` a bool mask of the envs that report it (``final_iou`` only
    where an episode ended; at reset ``cloth``, a dict of arrays). The simulator builds each env's
    info exactly as the single env's, so both have one schema.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 10, "autoreset_mode": AutoresetMode.NEXT_STEP}
    #: The observation mode, the full perception config (camera modes; None for particles), the
    #: particles P, the step limit and v (metres per action), read off the native core.
    obs_mode: str
    perception: PerceptionConfig | None
    num_particles: int
    max_steps: int
    action_norm: float
    _camera: bool
    _config: EnvConfig

    def __init__(
        self,
        num_envs: int = 1,
        cloth: Mapping[str, Any] | None = None,
        randomize: bool = False,
        obs_mode: str = "particles",
        render_mode: str | None = None,
        max_steps: int | None = None,
        preset: str = "default",
        config: Mapping[str, Any] | None = None,
        perception: Mapping[str, Any] | None = None,
    ) -> None:
        self.num_envs = _check_num_envs(num_envs)
        check_render_mode(render_mode, self.metadata["render_modes"])
        args = env_args(
            cloth=cloth,
            randomize=randomize,
            obs_mode=obs_mode,
            max_steps=max_steps,
            preset=preset,
            config=config,
            perception=perception,
        )
        self._core = _core.Batch(args, self.num_envs)
        describe_core(self, self._core, render_mode)
        self.single_observation_space, self.single_action_space = make_spaces(self._core.bounds, obs_mode)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.flat_slices = flat_slices(self.num_particles)
        self._reset_once = False

    # -- Gymnasium API -------------------------------------------------------------------------

    def reset(
        self, *, seed: int | Sequence[int | None] | None = None, options: dict[str, Any] | None = None
    ) -> tuple[Any, dict[str, Any]]:
        seeds = batch_seeds(seed, self.num_envs)
        options = dict(options or {})
        mask = options.pop("reset_mask", None)
        if mask is not None:
            mask = np.asarray(mask)
            if mask.shape != (self.num_envs,) or mask.dtype != np.bool_:
                raise ConfigError(
                    f"options['reset_mask'] must be a bool array of shape ({self.num_envs},), got {mask!r}",
                    field="options.reset_mask",
                )
            mask = [bool(m) for m in mask]
        options_json = to_json(options) if options else None
        super().reset(seed=seed if isinstance(seed, (int, np.integer)) else None)
        obs, infos = self._core.reset(seeds, options_json, mask)
        self._reset_once = True
        return obs, self.merge_infos(infos)

    def step(self, actions: Any) -> tuple[Any, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        obs, reward, terminated, infos, _ = self.step_raw(actions, autoreset=True)
        truncated = np.zeros(self.num_envs, dtype=bool)
        return obs, reward, terminated, truncated, self.merge_infos(infos)

    def render(self) -> tuple[np.ndarray, ...] | None:
        """One RGB frame per env (top and side view; in camera modes the camera views and the
        labelled cloud), or None when ``render_mode`` is None."""
        if self.render_mode is None or not self._reset_once:
            return None
        if self._camera:
            return tuple(self._core.render_camera(i) for i in range(self.num_envs))
        return tuple(annotate(self._core.render_particles(i)) for i in range(self.num_envs))

    def close_extras(self, **kwargs: Any) -> None:
        self._reset_once = False

    # -- building blocks (also used by the SB3 adapter) -----------------------------------------

    @property
    def core(self) -> _core.Batch:
        """The native batch (``halffold._core.Batch``)."""
        return self._core

    def step_raw(
        self, actions: Any, autoreset: bool
    ) -> tuple[Any, np.ndarray, np.ndarray, list[dict[str, Any]], np.ndarray]:
        """One native step: ``(obs, reward, terminated, per-env infos, was_reset)``. The batch
        checks the actions (shape (N, 3), finite) once, before stepping any env."""
        a = np.asarray(actions, dtype=np.float32)
        self._reset_once = True
        return self._core.step(a, autoreset)  # type: ignore[no-any-return]

    def merge_infos(self, infos: Sequence[dict[str, Any]]) -> dict[str, Any]:
        """The per-env info dicts in Gymnasium's vector form (Gymnasium's own merge)."""
        merged: dict[str, Any] = {}
        for i, info in enumerate(infos):
            merged = self._add_info(merged, info, i)
        return merged
