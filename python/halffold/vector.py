"""The native batched ``HalfFold-v0``: N envs stepped in Rust across threads (rayon).

``gymnasium.make_vec("HalfFold-v0", num_envs=n, vectorization_mode="vector_entry_point")``
returns a :class:`HalfFoldVectorEnv`. Autoreset is Gymnasium's ``NEXT_STEP``: an env that ended
on the previous ``step`` is reset on this one and returns its reset observation, reward 0,
terminated False. ``reset(seed=s)`` seeds env i with ``s + i``; a list of seeds is taken as given.
Env i then equals a single ``HalfFold-v0`` reset with its seed, step for step, across episodes,
in the camera modes too (one perceiver per env, seeded like the single env's).
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from typing import Any, NamedTuple, Union, cast

import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from halffold import _core
from halffold.config import EnvConfig, PerceptionConfig, reset_options_json
from halffold.env import (
    SUCCESS_IOU,
    check_env_args,
    check_seed,
    core_perception,
    default_view,
    flat_slices,
    flatten_obs,
    make_spaces,
)
from halffold.exceptions import ActionError, ConfigError
from halffold.render import render_frame

__all__ = ["HalfFoldVectorEnv", "BatchRaw", "CameraRaw"]


class CameraRaw(NamedTuple):
    """A batched camera observation as the core returns it."""

    obs: dict[str, np.ndarray]  #: the observation dict, every entry (N, ...)
    estimated_iou: np.ndarray  #: (N,) float32, each perceiver's IoU estimate
    points_dropped: np.ndarray  #: (N,) int64, points beyond ``max_points``


#: A batched observation as the core returns it: points (N, P, 3), labels (N, P), gripper (N, 3),
#: place (N, 3), step (N,); in camera modes a :class:`CameraRaw`.
BatchRaw = Union[tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray], CameraRaw]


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

    ``infos`` follow Gymnasium's vector convention: each key holds an (N, ...) array and
    ``"_key"`` a bool mask of the envs that report it (``final_iou`` only where an episode ended).
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 10, "autoreset_mode": AutoresetMode.NEXT_STEP}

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
        args = check_env_args(
            cloth=cloth, randomize=randomize, obs_mode=obs_mode, render_mode=render_mode, max_steps=max_steps,
            preset=preset, config=config, perception=perception, render_modes=self.metadata["render_modes"],
        )
        self._config: EnvConfig = args.config
        self._core = _core.Batch(json.dumps(self._config), self.num_envs, args.camera_mode, args.perception_json)
        self.obs_mode = obs_mode
        self._camera = args.camera_mode is not None
        #: The full perception config in camera modes (None for particles).
        self.perception: PerceptionConfig | None = core_perception(self._core)
        self.render_mode = render_mode
        self.num_particles: int = self._core.num_particles
        self.max_steps: int = int(self._config["task"]["max_steps"])
        self.action_norm: float = float(self._config["task"]["action_norm"])
        self.single_observation_space, self.single_action_space = make_spaces(
            self.num_particles, self._config, obs_mode, self.perception
        )
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.flat_slices = flat_slices(self.num_particles)
        self._view = default_view(self._config)
        self._initial_iou = np.zeros(self.num_envs, dtype=np.float32)
        self._last: BatchRaw | None = None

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
        options_json = reset_options_json(options or None)
        super().reset(seed=seed if isinstance(seed, (int, np.integer)) else None)
        raw, iou, hull_exit = self._core.reset(seeds, options_json, mask)
        raw = self._raw(raw)
        done = np.ones(self.num_envs, dtype=bool) if mask is None else np.asarray(mask, dtype=bool)
        self._initial_iou = np.where(done, iou, self._initial_iou).astype(np.float32)
        self._last = raw
        info = self.infos(raw, iou, hull_exit)
        cloths = [json.loads(self._core.episode_cloth_json(i)) for i in range(self.num_envs)]
        info["elastic"] = np.array([c["elastic"] for c in cloths], dtype=np.float32)
        info["bending"] = np.array([c["bending"] for c in cloths], dtype=np.float32)
        info["_elastic"] = info["_bending"] = np.ones(self.num_envs, dtype=bool)
        return self.observations(raw), info

    def step(self, actions: Any) -> tuple[Any, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        raw, (reward, terminated, iou, final_iou, hull_exit, _) = self.step_raw(actions, autoreset=True)
        truncated = np.zeros(self.num_envs, dtype=bool)
        info = self.infos(raw, iou, hull_exit, terminated=terminated, final_iou=final_iou)
        return self.observations(raw), reward, terminated, truncated, info

    def render(self) -> tuple[np.ndarray, ...] | None:
        """One RGB frame per env (top and side view; in camera modes the camera views and the
        labelled cloud), or None when ``render_mode`` is None."""
        if self.render_mode is None or self._last is None:
            return None
        if isinstance(self._last, CameraRaw):
            return tuple(self._core.render_camera(i) for i in range(self.num_envs))
        points, labels, gripper, place, _ = self._last
        return tuple(render_frame(points[i], labels[i], gripper[i], place[i], self._view) for i in range(self.num_envs))

    def close_extras(self, **kwargs: Any) -> None:
        self._last = None

    # -- building blocks (also used by the SB3 adapter) -----------------------------------------

    @property
    def core(self) -> _core.Batch:
        """The native batch (``halffold._core.Batch``)."""
        return self._core

    def step_raw(self, actions: Any, autoreset: bool) -> tuple[BatchRaw, tuple[np.ndarray, ...]]:
        """One native step: the raw batch observation and (reward, terminated, iou, final_iou,
        hull_exit, was_reset)."""
        a = np.ascontiguousarray(actions, dtype=np.float32)
        if a.shape != (self.num_envs, 3):
            raise ActionError(f"actions must have shape ({self.num_envs}, 3), got {a.shape}")
        raw_core, scalars = self._core.step(a, autoreset)
        raw = self._raw(raw_core)
        was_reset = scalars[5]
        if was_reset.any():
            self._initial_iou = np.where(was_reset, scalars[2], self._initial_iou).astype(np.float32)
        self._last = raw
        return raw, scalars

    def reset_raw(self, mask: np.ndarray) -> tuple[BatchRaw, np.ndarray, np.ndarray]:
        """Resets the envs where ``mask`` is set (their seed streams continue, no options)."""
        raw_core, iou, hull_exit = self._core.reset([None] * self.num_envs, None, [bool(m) for m in mask])
        raw = self._raw(raw_core)
        self._initial_iou = np.where(mask, iou, self._initial_iou).astype(np.float32)
        self._last = raw
        return raw, iou, hull_exit

    def _raw(self, raw: Any) -> BatchRaw:
        if self._camera:
            obs, estimated_iou, points_dropped = raw
            return CameraRaw(obs, estimated_iou, points_dropped)
        return cast(BatchRaw, raw)

    def observations(self, raw: BatchRaw) -> Any:
        if isinstance(raw, CameraRaw):
            return raw.obs
        points, labels, gripper, place, step = raw
        if self.obs_mode == "particles_flat":
            return flatten_obs(points, labels, gripper, place, step)
        return {"points": points, "labels": labels, "gripper": gripper, "place": place, "step": step}

    def infos(
        self,
        raw: BatchRaw,
        iou: np.ndarray,
        hull_exit: np.ndarray,
        terminated: np.ndarray | None = None,
        final_iou: np.ndarray | None = None,
    ) -> dict[str, Any]:
        n = self.num_envs
        all_envs = np.ones(n, dtype=bool)
        iou = np.asarray(iou, dtype=np.float32)
        iou0 = self._initial_iou
        with np.errstate(divide="ignore", invalid="ignore"):
            normalized = np.where(iou0 < 1.0, (iou - iou0) / (1.0 - iou0), 0.0).astype(np.float32)
        ended = np.zeros(n, dtype=bool) if terminated is None else np.asarray(terminated, dtype=bool)
        final = np.zeros(n, dtype=np.float32) if final_iou is None else np.where(ended, final_iou, 0.0).astype(np.float32)
        if isinstance(raw, CameraRaw):
            gripper, place, step = raw.obs["gripper"], raw.obs["place"], raw.obs["step"]
        else:
            gripper, place, step = raw[2], raw[3], raw[4]
        info: dict[str, Any] = {
            "iou": iou,
            "is_success": ended & (final >= SUCCESS_IOU),
            "gripper": gripper.copy(),
            "place": place.copy(),
            "hull_exit": np.asarray(hull_exit, dtype=bool),
            "performance": iou.copy(),
            "normalized_performance": normalized,
            "step": step.copy(),
        }
        if isinstance(raw, CameraRaw):
            info["estimated_iou"] = np.asarray(raw.estimated_iou, dtype=np.float32).copy()
            info["points_dropped"] = np.asarray(raw.points_dropped, dtype=np.int64).copy()
        for key in list(info):
            info[f"_{key}"] = all_envs.copy()
        if ended.any():
            info["final_iou"] = final
            info["_final_iou"] = ended
        return info
