"""``HalfFold-v0``: fold a square cloth in half, corner onto corner (Gymnasium env)."""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any, NamedTuple, SupportsFloat, cast

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from halffold import _core
from halffold.config import EnvConfig, PerceptionConfig, build_config, default_perception, perception_json, reset_options_json
from halffold.exceptions import ActionError, ConfigError, SnapshotError
from halffold.render import View, render_frame

__all__ = [
    "HalfFoldEnv",
    "HalfFoldState",
    "Rollout",
    "OBS_MODES",
    "CAMERA_OBS_MODES",
    "SUCCESS_IOU",
    "make_spaces",
    "flat_slices",
    "point_bounds",
    "depth_bound",
    "camera_mode",
    "flatten_obs",
    "check_seed",
]

#: Observation modes accepted by ``obs_mode``.
OBS_MODES = ("particles", "particles_flat", "camera", "camera_nolabel", "rgbd")
#: The camera modes (observed through the simulator's perception pipeline, ``perception=``).
CAMERA_OBS_MODES = ("camera", "camera_nolabel", "rgbd")
#: ``info["is_success"]``: final IoU at least this.
SUCCESS_IOU = 0.8
_MAX_SEED = 2**64


@dataclass(frozen=True)
class HalfFoldState:
    """A picklable snapshot of a :class:`HalfFoldEnv` (``get_state()`` / ``set_state()``).

    ``snapshot`` is the simulator's whole episode state (bincode bytes, tagged with the simulator
    version); restoring it continues the episode bit-identically.
    """

    snapshot: bytes
    np_random_state: Any
    initial_iou: float
    config_json: str
    #: The perceiver's state in camera modes (its noise stream, tracker labels, last cloud), so
    #: that camera observations continue identically; None for the particle modes.
    perceiver: bytes | None = None


class Rollout(NamedTuple):
    """What :meth:`HalfFoldEnv.rollout` returns, for the k steps it took."""

    rewards: np.ndarray  #: (k,) float32
    iou: np.ndarray  #: (k,) float32, fold IoU after each step
    terminated: bool  #: whether the episode ended
    final_iou: float | None  #: the final fold IoU, when it ended


def check_seed(seed: Any, name: str = "seed") -> int | None:
    """``seed`` as an int in [0, 2**64), or None; a :class:`ConfigError` naming ``name`` otherwise."""
    if seed is None:
        return None
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)):
        raise ConfigError(f"{name} must be None or a non-negative int, got {seed!r}", field=name)
    seed = int(seed)
    if not 0 <= seed < _MAX_SEED:
        raise ConfigError(f"{name} must be in [0, 2**64), got {seed}", field=name)
    return seed


def camera_mode(
    obs_mode: Any, perception: Mapping[str, Any] | None
) -> tuple[str | None, str | None]:
    """Checks ``obs_mode`` and ``perception``: the core's ``(obs_mode, perception_json)``, both
    None for the particle modes. Raises :class:`ConfigError` naming the argument or field."""
    if not isinstance(obs_mode, str) or obs_mode not in OBS_MODES:
        raise ConfigError(f"obs_mode must be one of {list(OBS_MODES)}, got {obs_mode!r}", field="obs_mode")
    if obs_mode not in CAMERA_OBS_MODES:
        if perception is not None:
            raise ConfigError(
                f"perception is only used with a camera obs_mode ({', '.join(CAMERA_OBS_MODES)}), "
                f"not with obs_mode={obs_mode!r}",
                field="perception",
            )
        return None, None
    return obs_mode, perception_json(perception)


class EnvArgs(NamedTuple):
    """The env kwargs, checked: what the native env or batch is made from."""

    config: EnvConfig
    #: The core's camera mode (None for the particle modes).
    camera_mode: str | None
    #: The perception overrides as JSON (None for the particle modes).
    perception_json: str | None


def check_env_args(
    *,
    cloth: Mapping[str, Any] | None,
    randomize: bool,
    obs_mode: Any,
    render_mode: str | None,
    max_steps: int | None,
    preset: str,
    config: Mapping[str, Any] | None,
    perception: Mapping[str, Any] | None,
    render_modes: Sequence[str],
) -> EnvArgs:
    """Checks the kwargs shared by :class:`HalfFoldEnv` and the vector env; a bad one raises
    :class:`ConfigError` naming it."""
    core_mode, core_perception = camera_mode(obs_mode, perception)
    if render_mode is not None and render_mode not in render_modes:
        raise ConfigError(
            f"render_mode must be None or one of {list(render_modes)}, got {render_mode!r}",
            field="render_mode",
        )
    env_config = build_config(preset_name=preset, config=config, cloth=cloth, randomize=randomize, max_steps=max_steps)
    return EnvArgs(env_config, core_mode, core_perception)


def core_perception(core: Any) -> PerceptionConfig | None:
    """The full perception config a native env or batch runs with (None for particles)."""
    return json.loads(core.perception_json) if core.perception_json is not None else None


def make_spaces(
    num_particles: int, config: EnvConfig, obs_mode: str, perception: PerceptionConfig | None = None
) -> tuple[spaces.Space[Any], spaces.Box]:
    """The (observation, action) spaces of one env with ``num_particles`` particles;
    ``perception`` (the full config, default: the defaults) sizes the camera modes' arrays."""
    p = num_particles
    max_steps = int(config["task"]["max_steps"])
    ws = np.asarray(config["task"]["workspace"], dtype=np.float32)  # [[lo, hi]] x 3
    zmin = max(float(ws[2, 0]), float(config["task"]["min_gripper_z"]))
    g_low = np.array([ws[0, 0], ws[1, 0], zmin], dtype=np.float32)
    g_high = ws[:, 1].astype(np.float32)
    action = spaces.Box(-1.0, 1.0, shape=(3,), dtype=np.float32)
    p_low, p_high = point_bounds(config)
    if obs_mode in CAMERA_OBS_MODES:
        perception = perception if perception is not None else default_perception()
        common = {
            "gripper": spaces.Box(g_low, g_high, dtype=np.float32),
            "place": spaces.Box(p_low, p_high, dtype=np.float32),
            "step": spaces.Discrete(max_steps + 1),
        }
        if obs_mode == "rgbd":
            cams = perception["cameras"]
            c, h, w = len(cams), int(cams[0]["intrinsics"]["height"]), int(cams[0]["intrinsics"]["width"])
            images: dict[str, spaces.Space[Any]] = {
                "depth": spaces.Box(0.0, depth_bound(config, perception), shape=(c, h, w), dtype=np.float32),
                "rgb": spaces.Box(0, 255, shape=(c, h, w, 3), dtype=np.uint8),
            }
            return spaces.Dict({**images, **common}), action
        m = int(perception["max_points"])
        low, high = np.minimum(p_low, 0.0), np.maximum(p_high, 0.0)  # padding is (0, 0, 0)
        cloud: dict[str, spaces.Space[Any]] = {
            "points": spaces.Box(np.tile(low, (m, 1)), np.tile(high, (m, 1)), dtype=np.float32),
            "labels": spaces.Box(-1, 1, shape=(m,), dtype=np.int8),
            "valid": spaces.MultiBinary(m),
        }
        return spaces.Dict({**cloud, **common}), action
    if obs_mode == "particles":
        obs: spaces.Space[Any] = spaces.Dict(
            {
                "points": spaces.Box(np.tile(p_low, (p, 1)), np.tile(p_high, (p, 1)), dtype=np.float32),
                "labels": spaces.Box(0, 1, shape=(p,), dtype=np.int8),
                "gripper": spaces.Box(g_low, g_high, dtype=np.float32),
                "place": spaces.Box(p_low, p_high, dtype=np.float32),
                "step": spaces.Discrete(max_steps + 1),
            }
        )
    else:
        low = np.concatenate([np.tile(p_low, p), np.zeros(p), g_low, p_low, [0.0]]).astype(np.float32)
        high = np.concatenate([np.tile(p_high, p), np.ones(p), g_high, p_high, [float(max_steps)]]).astype(np.float32)
        obs = spaces.Box(low, high, dtype=np.float32)
    return obs, action


def point_bounds(config: EnvConfig) -> tuple[np.ndarray, np.ndarray]:
    """Generous finite bounds (low, high) of any particle or place position, in metres: the
    workspace and every pose the config allows (translation within [-1, 1] m), grown by twice the
    cloth's diagonal."""
    cloth = config["cloth"]
    if cloth.get("polygon"):
        poly = np.asarray(cloth["polygon"], dtype=np.float64)
        w, h = (poly.max(axis=0) - poly.min(axis=0)).tolist()
    else:
        w, h = float(cloth["width"]), float(cloth["height"])
    margin = 2.0 * float(np.hypot(w, h))
    ws = np.asarray(config["task"]["workspace"], dtype=np.float64)
    low = np.array([min(ws[0, 0], -1.0), min(ws[1, 0], -1.0), min(ws[2, 0], 0.0)]) - margin
    high = np.array([max(ws[0, 1], 1.0), max(ws[1, 1], 1.0), ws[2, 1]]) + margin
    return low.astype(np.float32), high.astype(np.float32)


def depth_bound(config: EnvConfig, perception: PerceptionConfig) -> float:
    """A finite upper bound of any depth a camera reports, in metres: the farthest corner, from
    any camera, of the box holding the table and every point :func:`point_bounds` allows (depth
    is the camera-frame z, at most the distance)."""
    p_low, p_high = point_bounds(config)
    t = float(perception["render"]["table_half_extent"])
    lo = np.minimum(p_low.astype(np.float64), [-t, -t, 0.0])
    hi = np.maximum(p_high.astype(np.float64), [t, t, 0.0])
    corners = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])])
    eyes = np.asarray([c["eye"] for c in perception["cameras"]], dtype=np.float64)
    return float(np.ceil(np.linalg.norm(corners[None] - eyes[:, None], axis=-1).max() * 100.0) / 100.0)


def flat_slices(num_particles: int) -> dict[str, slice]:
    """Where each part of the ``particles_flat`` vector lies."""
    p = num_particles
    return {
        "points": slice(0, 3 * p),
        "labels": slice(3 * p, 4 * p),
        "gripper": slice(4 * p, 4 * p + 3),
        "place": slice(4 * p + 3, 4 * p + 6),
        "step": slice(4 * p + 6, 4 * p + 7),
    }


def flatten_obs(points: np.ndarray, labels: np.ndarray, gripper: np.ndarray, place: np.ndarray, step: Any) -> np.ndarray:
    """The ``particles_flat`` vector (float32) of one observation, or of a batch (leading N)."""
    lead = points.shape[:-2]
    parts = [
        points.reshape(*lead, -1),
        labels.astype(np.float32).reshape(*lead, -1),
        gripper.reshape(*lead, 3),
        place.reshape(*lead, 3),
        np.asarray(step, dtype=np.float32).reshape(*lead, 1),
    ]
    return np.concatenate(parts, axis=-1).astype(np.float32, copy=False)


def default_view(config: EnvConfig) -> View:
    """A render view that frames the cloth of ``config`` with room for the gripper."""
    cloth = config["cloth"]
    if cloth.get("polygon"):
        poly = np.asarray(cloth["polygon"], dtype=np.float64)
        span = float(np.max(poly.max(axis=0) - poly.min(axis=0)))
    else:
        span = max(float(cloth["width"]), float(cloth["height"]))
    tx, ty = config["pose"]["translation"]
    return View(center=(float(tx), float(ty)), half_extent=0.75 * span + 0.03, panel=320, dot=0.45 * span / max(2, cloth["resolution"] - 1))


class HalfFoldEnv(gym.Env[Any, np.ndarray]):
    """Fold a cloth in half by moving the gripper that holds one corner.

    ## Description

    A square cloth (0.20 m, 25 x 25 particles by default) lies flat on a table. A gripper holds the
    corner at (-0.1, +0.1), lifted 1 cm; the goal is to lay it onto the corner at (-0.1, -0.1),
    folding the +y half onto the -y half, as in AdaFold (Longhini et al., RA-L 2024). The simulator
    is written in Rust (``halffold._core``); each step is one call, with the GIL released.

    ## Action Space

    ``Box(-1, 1, (3,), float32)``: the gripper moves by ``action * v`` metres (v = ``task.action_norm``,
    0.03 m), the displacement's norm capped at v; the target is clipped to the workspace and to
    ``z >= 0.01``. NaN or infinite actions raise :class:`~halffold.ActionError`.

    ## Observation Space

    ``obs_mode="particles"``: a ``Dict`` (P = number of particles, fixed once made):

    ========  ==================================  ======================================
    key       space                               meaning
    ========  ==================================  ======================================
    points    ``Box(bounds, (P, 3), float32)``     particle positions, metres
    labels    ``Box(0, 1, (P,), int8)``            1 upper (folded) half, 0 bottom half
    gripper   ``Box(workspace, (3,), float32)``    gripper position, metres
    place     ``Box(bounds, (3,), float32)``       place target, metres
    step      ``Discrete(max_steps + 1)``          actions taken this episode
    ========  ==================================  ======================================

    ``bounds`` (:func:`point_bounds`) are generous and finite: the workspace and every allowed pose,
    grown by twice the cloth's diagonal.

    Camera modes (the simulator's perception pipeline: calibrated RGB-D cameras, the cloth mask
    back-projected into a point cloud, outlier-filtered and voxel-downsampled; the t = 0 polygon
    fit and fold segment label it, then an ideal tracker, or ``label_noise``, follows the
    particles; see ``perception=``). Only what a camera sees enters the cloud: the bottom layer
    under the fold is missing. M = ``perception["max_points"]`` (1024), C cameras (2) of H x W
    pixels (240 x 320); ``gripper``, ``place`` and ``step`` as above.

    ``obs_mode="camera"`` (AdaFold) and ``"camera_nolabel"`` (AdaFold-NL), a ``Dict``:

    ========  ==================================  ==================================================
    key       space                               meaning
    ========  ==================================  ==================================================
    points    ``Box(bounds, (M, 3), float32)``     cloud points, metres; padding (0, 0, 0)
    labels    ``Box(-1, 1, (M,), int8)``           1 upper, 0 bottom; -1 padding (all -1 in nolabel)
    valid     ``MultiBinary(M)`` (int8)            1 for real points, 0 for padding
    ========  ==================================  ==================================================

    A larger cloud keeps an evenly strided subset of M points (``info["points_dropped"]``).

    ``obs_mode="rgbd"``, a ``Dict``:

    ========  ====================================  ============================================
    key       space                                 meaning
    ========  ====================================  ============================================
    depth     ``Box(0, far, (C, H, W), float32)``    camera-frame depth, metres; 0 = nothing seen
    rgb       ``Box(0, 255, (C, H, W, 3), uint8)``   colour images (upper orange, bottom blue)
    ========  ====================================  ============================================

    Camera noise (depth noise, label noise) is seeded from the reset: the same ``reset(seed=s)``
    gives the same camera observations.

    ``obs_mode="particles_flat"``: one ``Box`` float32 vector of length ``4 P + 7``: points
    (flattened), labels, gripper, place, step (see :func:`flat_slices`). Every array returned is
    fresh: keep it, the next step does not overwrite it.

    ## Rewards

    The change of fold IoU since the previous step, so the return is final IoU - initial IoU.
    Fold IoU: the upper half's particles and the bottom half's (frozen at t = 0) projected on the
    table, 1 cm occupancy grid, intersection over union.

    ## Starting State

    The flat cloth in its pose (``pose``, per-episode ``options["pose"]``), the corner grasped and
    lifted. ``randomize=True`` draws ``elastic`` and ``bending`` in [20, 100] N/m from the reset
    seed. ``reset(seed=s)`` seeds the simulator with ``s``; ``reset()`` continues its seed stream.

    ## Episode End

    ``terminated`` when the gripper comes within ``task.place_tolerance`` (3 cm) of the place or after
    ``max_steps`` actions (25): the gripper then releases, the cloth settles and the fold is scored
    (``info["final_iou"]``). ``truncated`` is always False. Stepping an ended episode raises
    :class:`~halffold.EpisodeOverError`.

    ## Info

    ``iou``, ``is_success`` (final IoU >= 0.8; False before the end), ``gripper``, ``place``,
    ``hull_exit`` (gripper outside the flat cloth's convex hull, the paper's c2), ``performance``
    (= IoU, SoftGym's name), ``normalized_performance`` ((IoU - IoU_0) / (1 - IoU_0)), ``step``,
    ``max_stretch``; on the last step ``final_iou``; at reset ``cloth`` (this episode's parameters).
    Camera modes add ``estimated_iou`` (the perceiver's estimate from the observed cloud: upper
    points against the t = 0 cloud's bottom part, or, without labels, split by the fold line) and
    ``points_dropped`` (points beyond ``max_points``).

    ## Arguments

    - ``cloth``: dict of cloth fields (``elastic``, ``bending``, ``width``, ``height``, ``resolution``,
      ``mass``, ``damping``, ``friction``, ``table_friction``, ``polygon``, ...).
    - ``randomize``: draw ``elastic``, ``bending`` per reset (default False).
    - ``obs_mode``: ``"particles"`` (default), ``"particles_flat"``, ``"camera"``,
      ``"camera_nolabel"`` or ``"rgbd"``.
    - ``perception``: camera modes only, dict of perception fields (``cameras``, ``voxel_size``,
      ``depth_noise_std``, ``outlier_radius``, ``outlier_min_neighbours``, ``max_points``,
      ``label_noise``, ``polygon_vertices``, ``polygon_fit``, ``render``, ``iou_cell``; see
      :class:`~halffold.config.PerceptionConfig`); None: the defaults.
    - ``render_mode``: None or ``"rgb_array"`` (top and side views, drawn without OpenGL; in camera
      modes the camera views and a top-down panel of the labelled cloud).
    - ``max_steps``: the step limit (default: the task's, 25).
    - ``preset``: ``"default"`` or ``"reference"`` (the AdaFold reference code's physical values).
    - ``config``: dict of any other config section (``sim``, ``task``, ``pose``, ``jitter``, ``randomize``).

    ## Version History

    - v0: first release.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 10}

    def __init__(
        self,
        cloth: Mapping[str, Any] | None = None,
        randomize: bool = False,
        obs_mode: str = "particles",
        render_mode: str | None = None,
        max_steps: int | None = None,
        preset: str = "default",
        config: Mapping[str, Any] | None = None,
        perception: Mapping[str, Any] | None = None,
    ) -> None:
        args = check_env_args(
            cloth=cloth, randomize=randomize, obs_mode=obs_mode, render_mode=render_mode, max_steps=max_steps,
            preset=preset, config=config, perception=perception, render_modes=self.metadata["render_modes"],
        )
        self._config: EnvConfig = args.config
        self._core = _core.Env(json.dumps(self._config), args.camera_mode, args.perception_json)
        self.obs_mode = obs_mode
        self._camera = args.camera_mode is not None
        #: The full perception config in camera modes (None for particles).
        self.perception: PerceptionConfig | None = core_perception(self._core)
        self.render_mode = render_mode
        self.num_particles: int = self._core.num_particles
        self.max_steps: int = self._core.max_steps
        self.action_norm: float = self._core.action_norm
        self.observation_space, self.action_space = make_spaces(
            self.num_particles, self._config, obs_mode, self.perception
        )
        self.flat_slices = flat_slices(self.num_particles)
        self._view = default_view(self._config)
        self._initial_iou = float(self._core.iou)

    # -- Gymnasium API -------------------------------------------------------------------------

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[Any, dict[str, Any]]:
        """Starts an episode. ``options``: ``{"cloth": {elastic, bending, mass, damping, friction,
        table_friction}, "pose": {rotation, translation}}`` for this episode only."""
        seed = check_seed(seed)
        options_json = reset_options_json(options)
        super().reset(seed=seed)
        raw = self._core.reset(seed, options_json)
        self._initial_iou = iou = float(self._core.iou)
        info = self._info(iou, hull_exit=self._core.hull_exit)
        info["cloth"] = json.loads(self._core.episode_cloth_json)
        if self._camera:
            info["estimated_iou"] = float(cast(float, self._core.estimated_iou))
            info["points_dropped"] = int(cast(int, self._core.points_dropped))
            return self._camera_obs(cast(dict[str, Any], raw)), info
        return self._obs(cast("_core._Obs", raw)), info

    def step(self, action: Any) -> tuple[Any, SupportsFloat, bool, bool, dict[str, Any]]:
        """Moves the gripper by ``action * v`` (norm capped at v); one native call, GIL released."""
        a = np.asarray(action, dtype=np.float32)
        if a.shape != (3,):
            raise ActionError(f"action must have shape (3,), got {a.shape}")
        out = self._core.step(np.ascontiguousarray(a))
        if self._camera:
            obs, reward, terminated, iou, final_iou, hull_exit, estimated, dropped = cast("_core._CameraStep", out)
            info = self._info(iou, hull_exit=hull_exit, final_iou=final_iou)
            info["estimated_iou"] = float(estimated)
            info["points_dropped"] = int(dropped)
            return self._camera_obs(obs), float(reward), bool(terminated), False, info
        points, labels, gripper, place, step, reward, terminated, iou, final_iou, hull_exit = cast("_core._Step", out)
        raw = (points, labels, gripper, place, step)
        info = self._info(iou, hull_exit=hull_exit, final_iou=final_iou)
        return self._obs(raw), float(reward), bool(terminated), False, info

    def rollout(self, actions: Any) -> Rollout:
        """Runs a whole action sequence ((K, 3), [-1, 1] units) in one native call, stopping when
        the episode ends (open-loop evaluation without per-step Python work). Call
        :meth:`step` or :meth:`reset` afterwards as usual. Camera modes: the steps are not
        observed (no camera noise is drawn), so the next observation differs from a stepped one."""
        a = np.ascontiguousarray(actions, dtype=np.float32)
        if a.ndim != 2 or a.shape[1] != 3:
            raise ActionError(f"actions must have shape (K, 3), got {a.shape}")
        rewards, iou, terminated, final_iou = self._core.rollout(a)
        return Rollout(rewards, iou, bool(terminated), final_iou)

    def render(self) -> np.ndarray | None:  # type: ignore[override]
        """The current state as an RGB array (top view left, side view right; in camera modes
        :meth:`render_camera`), or None when ``render_mode`` is None."""
        if self.render_mode is None:
            gym.logger.warn("render() called with render_mode=None: pass render_mode='rgb_array' to gymnasium.make")
            return None
        if self._camera:
            return self.render_camera()
        return self.render_rgb()

    def render_camera(self) -> np.ndarray:
        """Camera modes: every camera's view side by side, then a top-down panel of the last
        observed cloud (upper orange, bottom blue, unlabelled grey, the fitted t = 0 polygon
        white, the fold line green), (H, W, 3) uint8. Does not change the observations."""
        if not self._camera:
            raise ConfigError(
                f"render_camera() needs a camera obs_mode ({', '.join(CAMERA_OBS_MODES)}), got {self.obs_mode!r}",
                field="obs_mode",
            )
        return self._core.render_camera()

    def render_rgb(self, caption: str | None = None) -> np.ndarray:
        """Draws the current state, whatever the ``render_mode``."""
        return render_frame(
            self._core.positions(), self._core.labels(), self._core.gripper, self._core.place, self._view, caption
        )

    # -- state -----------------------------------------------------------------------------------

    def get_state(self) -> HalfFoldState:
        """A picklable snapshot of the episode and of ``np_random``."""
        return HalfFoldState(
            snapshot=bytes(self._core.snapshot()),
            np_random_state=self.np_random.bit_generator.state,
            initial_iou=self._initial_iou,
            config_json=self._core.config_json,
            perceiver=None if (p := self._core.perceiver_snapshot()) is None else bytes(p),
        )

    def set_state(self, state: HalfFoldState) -> None:
        """Restores :meth:`get_state`'s snapshot; the episode continues bit-identically."""
        if not isinstance(state, HalfFoldState):
            raise ConfigError(f"state must be a HalfFoldState, got {type(state).__name__}", field="state")
        if state.config_json != self._core.config_json:
            raise SnapshotError("state was made by an env with another config; make this env with the same kwargs")
        if (state.perceiver is None) != (not self._camera):
            made = "a camera obs_mode" if state.perceiver is not None else "a particle obs_mode"
            raise SnapshotError(f"state was made by an env with {made}; this one has obs_mode={self.obs_mode!r}")
        if state.perceiver is not None:  # first: it checks the perception config
            self._core.restore_perceiver(state.perceiver)
        self._core.restore(state.snapshot)
        self.np_random.bit_generator.state = state.np_random_state
        self._initial_iou = state.initial_iou

    @property
    def config(self) -> EnvConfig:
        """The full, validated config of this env (a copy)."""
        config: EnvConfig = json.loads(self._core.config_json)
        return config

    @property
    def core(self) -> _core.Env:
        """The native environment (``halffold._core.Env``)."""
        return self._core

    # -- helpers ----------------------------------------------------------------------------------

    def _obs(self, raw: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, int]) -> Any:
        points, labels, gripper, place, step = raw
        if self.obs_mode == "particles_flat":
            return flatten_obs(points, labels, gripper, place, step)
        return {"points": points, "labels": labels, "gripper": gripper, "place": place, "step": np.int64(step)}

    @staticmethod
    def _camera_obs(obs: dict[str, Any]) -> dict[str, Any]:
        obs["step"] = np.int64(obs["step"])
        return obs

    def _info(self, iou: float, *, hull_exit: bool, final_iou: float | None = None) -> dict[str, Any]:
        iou = float(iou)
        iou0 = self._initial_iou
        info: dict[str, Any] = {
            "iou": iou,
            "is_success": final_iou is not None and final_iou >= SUCCESS_IOU,
            "gripper": np.asarray(self._core.gripper, dtype=np.float32),
            "place": np.asarray(self._core.place, dtype=np.float32),
            "hull_exit": bool(hull_exit),
            "performance": iou,
            "normalized_performance": (iou - iou0) / (1.0 - iou0) if iou0 < 1.0 else 0.0,
            "step": int(self._core.step_index),
            "max_stretch": float(self._core.max_stretch),
        }
        if final_iou is not None:
            info["final_iou"] = float(final_iou)
        return info

