"""``HalfFold-v0``: fold a square cloth in half, corner onto corner (Gymnasium env).

The env is a thin face of the simulator's observed environment (``halffold._core.Env``): the
arguments cross once, as JSON, and each ``reset`` or ``step`` is one native call that returns
Gymnasium's tuple, observation and info built in Rust."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, NamedTuple, SupportsFloat, cast

import gymnasium as gym
import numpy as np

from halffold import _core
from halffold.config import EnvConfig, PerceptionConfig, to_json
from halffold.exceptions import ConfigError, SnapshotError
from halffold.render import CAPTION_ROWS, annotate
from halffold.spaces import flat_slices, make_spaces

__all__ = [
    "HalfFoldEnv",
    "HalfFoldState",
    "ActionsRollout",
    "OBS_MODES",
    "CAMERA_OBS_MODES",
    "SUCCESS_IOU",
    "check_seed",
    "env_args",
]

#: Observation modes accepted by ``obs_mode``.
OBS_MODES: tuple[str, ...] = tuple(_core.OBS_MODES)
#: The camera modes (observed through the simulator's perception pipeline, ``perception=``).
CAMERA_OBS_MODES = ("camera", "camera_nolabel", "rgbd")
#: ``info["is_success"]``: final IoU at least this.
SUCCESS_IOU: float = float(_core.SUCCESS_IOU)
_MAX_SEED = 2**64


@dataclass(frozen=True)
class HalfFoldState:
    """A picklable snapshot of a :class:`HalfFoldEnv` (``get_state()`` / ``set_state()``).

    ``snapshot`` is the simulator's whole state (the episode, its initial IoU and, in camera
    modes, the perceiver's noise stream and tracker; bincode bytes tagged with the simulator
    version); restoring it continues the episode bit-identically.
    """

    snapshot: bytes
    np_random_state: Any
    config_json: str


class ActionsRollout(NamedTuple):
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


def env_args(**kwargs: Any) -> str:
    """The env's arguments (``cloth``, ``randomize``, ``obs_mode``, ``max_steps``, ``preset``,
    ``config``, ``perception``) as the simulator's JSON; it merges, parses and validates them."""
    return to_json({k: v for k, v in kwargs.items() if v is not None})


def describe_core(face: Any, core: Any, render_mode: str | None) -> None:
    """Sets what the single and the vector env read off their native core: ``obs_mode``, the full
    ``perception`` config (camera modes), ``render_mode``, ``num_particles``, ``max_steps``,
    ``action_norm``."""
    face.obs_mode = core.obs_mode
    face._camera = face.obs_mode in CAMERA_OBS_MODES
    face._config = cast(EnvConfig, core.config)
    face.perception = cast("PerceptionConfig | None", core.perception)
    face.render_mode = render_mode
    face.num_particles = int(core.num_particles)
    face.max_steps = int(face._config["task"]["max_steps"])
    face.action_norm = float(face._config["task"]["action_norm"])


def check_render_mode(render_mode: str | None, render_modes: list[str]) -> None:
    """A :class:`ConfigError` unless ``render_mode`` is None or one of ``render_modes``."""
    if render_mode is not None and render_mode not in render_modes:
        raise ConfigError(
            f"render_mode must be None or one of {list(render_modes)}, got {render_mode!r}", field="render_mode"
        )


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

    ``bounds`` (``env.core.bounds``, from the simulator) are generous and finite: the workspace and
    every allowed pose, grown by twice the cloth's diagonal. A config whose grasped corner or place
    lies outside the workspace is rejected (:class:`~halffold.ConfigError`), so every observation
    lies in the space.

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
    seed.

    Seeding, as in Gymnasium: ``reset(seed=s)`` is reproducible bit for bit (the same seed and
    actions give the same episode, in this env and in env i of a vector env seeded ``s - i``), and
    each later ``reset()`` continues that seed's stream, so a seeded sequence of episodes is
    reproducible too. A first ``reset()`` without any seed draws one from entropy: fresh envs
    (and the envs of a vector env reset without a seed) then differ, and are not reproducible.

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
        cloth: Mapping[str, Any] | None = None,
        randomize: bool = False,
        obs_mode: str = "particles",
        render_mode: str | None = None,
        max_steps: int | None = None,
        preset: str = "default",
        config: Mapping[str, Any] | None = None,
        perception: Mapping[str, Any] | None = None,
    ) -> None:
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
        self._core = _core.Env(args)
        describe_core(self, self._core, render_mode)
        self.observation_space, self.action_space = make_spaces(self._core.bounds, obs_mode)
        self.flat_slices = flat_slices(self.num_particles)

    # -- Gymnasium API -------------------------------------------------------------------------

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[Any, dict[str, Any]]:
        """Starts an episode. ``options``: ``{"cloth": {elastic, bending, mass, damping, friction,
        table_friction}, "pose": {rotation, translation}}`` for this episode only."""
        seed = check_seed(seed)
        options_json = None if options is None else to_json(options)
        super().reset(seed=seed)
        obs, info = self._core.reset(seed, options_json)
        return obs, info

    def step(self, action: Any) -> tuple[Any, SupportsFloat, bool, bool, dict[str, Any]]:
        """Moves the gripper by ``action * v`` (norm capped at v); one native call, GIL released,
        which checks the action (shape (3,), finite) and that the episode is running."""
        return self._core.step(np.asarray(action, dtype=np.float32))  # type: ignore[no-any-return]

    def rollout(self, actions: Any) -> ActionsRollout:
        """Runs a whole action sequence ((K, 3), [-1, 1] units) in one native call, stopping when
        the episode ends (open-loop evaluation without per-step Python work). Call
        :meth:`step` or :meth:`reset` afterwards as usual. Camera modes: the steps are not
        observed (no camera noise is drawn), so the next observation differs from a stepped one."""
        rewards, iou, terminated, final_iou = self._core.rollout(np.asarray(actions, dtype=np.float32))
        return ActionsRollout(rewards, iou, bool(terminated), final_iou)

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
        return self._core.render_camera()  # type: ignore[no-any-return]

    def render_rgb(self, caption: str | None = None) -> np.ndarray:
        """Draws the current state (top view beside side view), whatever the ``render_mode``."""
        return annotate(self._core.render_particles(CAPTION_ROWS if caption else 0), caption)

    # -- state -----------------------------------------------------------------------------------

    def get_state(self) -> HalfFoldState:
        """A picklable snapshot of the episode and of ``np_random``."""
        return HalfFoldState(
            snapshot=bytes(self._core.snapshot()),
            np_random_state=self.np_random.bit_generator.state,
            config_json=self._core.config_json,
        )

    def set_state(self, state: HalfFoldState) -> None:
        """Restores :meth:`get_state`'s snapshot; the episode continues bit-identically."""
        if not isinstance(state, HalfFoldState):
            raise ConfigError(f"state must be a HalfFoldState, got {type(state).__name__}", field="state")
        if state.config_json != self._core.config_json:
            raise SnapshotError("state was made by an env with another config; make this env with the same kwargs")
        self._core.restore(state.snapshot)
        self.np_random.bit_generator.state = state.np_random_state

    @property
    def config(self) -> EnvConfig:
        """The full, validated config of this env (a copy)."""
        config = cast(EnvConfig, self._core.config)
        return config

    @property
    def core(self) -> _core.Env:
        """The native environment (``halffold._core.Env``)."""
        return self._core
