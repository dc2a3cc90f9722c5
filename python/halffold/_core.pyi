"""The HalfFold simulator (Rust): ``Env``, ``Batch``, the config presets and the planners.

Private to the ``halffold`` package: use ``gymnasium.make("HalfFold-v0")`` instead. Configs cross
as JSON once, when an env is made; every array returned is fresh (the caller's to keep). Errors
are raised as :mod:`halffold.exceptions` classes.

The planners (``Mppi``, ``Agent``, ``mppi_batch_cost``, ...) work in metres throughout; the
Python wrappers in :mod:`halffold.agents` and :mod:`halffold.baselines` convert to the env's
[-1, 1] action units.
"""

from collections.abc import Sequence
from typing import Any, final

import numpy as np
import numpy.typing as npt

__all__ = [
    "Env",
    "Batch",
    "preset_json",
    "validate_config",
    "perception_default_json",
    "simulator_version",
    "_panic_for_tests",
    "ENV_VERSION",
    "PRESETS",
    "PALETTE",
    "__version__",
    "Mppi",
    "Agent",
    "mppi_batch_cost",
    "mppi_weights",
    "fixed_path",
    "reference_grid_json",
    "MPPI_DEFAULT_CONFIG",
]

__version__: str
ENV_VERSION: str
PRESETS: list[str]
#: The one palette of every picture (the cameras, the camera modes' compositor and
#: :mod:`halffold.render`): ``(name, rgb)`` pairs, ``rgb`` as 3 bytes.
PALETTE: list[tuple[str, bytes]]
#: The MPPI planner's default config (the paper's settings), as JSON.
MPPI_DEFAULT_CONFIG: str

def preset_json(name: str) -> str:
    """The full config of a preset (``"default"`` or ``"reference"``), as JSON."""

def validate_config(config_json: str) -> str:
    """Parses and validates a JSON config; returns it with every field filled in."""

def _panic_for_tests(message: str) -> None:
    """Panics inside the call wrapper (for the test suite): raises ``halffold.InternalError``."""

def simulator_version() -> str:
    """The simulator's version string (``HalfFold-v0/halffold-env x.y.z``)."""

def perception_default_json() -> str:
    """The default perception config of the camera observation modes, as JSON (every field)."""

_Obs = tuple[
    npt.NDArray[np.float32],  # points (P, 3)
    npt.NDArray[np.int8],  # labels (P,)
    npt.NDArray[np.float32],  # gripper (3,)
    npt.NDArray[np.float32],  # place (3,)
    int,  # step
]

_Step = tuple[
    npt.NDArray[np.float32],  # points (P, 3)
    npt.NDArray[np.int8],  # labels (P,)
    npt.NDArray[np.float32],  # gripper (3,)
    npt.NDArray[np.float32],  # place (3,)
    int,  # step
    float,  # reward
    bool,  # terminated
    float,  # iou
    float | None,  # final_iou
    bool,  # hull_exit
]

#: A camera observation dict: ``points`` (M, 3) f32, ``labels`` (M,) i8, ``valid`` (M,) i8 in the
#: cloud modes, ``depth`` (C, H, W) f32 and ``rgb`` (C, H, W, 3) u8 in rgbd; then ``gripper`` (3,)
#: f32, ``place`` (3,) f32 and ``step`` (an int; (N,) arrays for a ``Batch``).
_CameraObs = dict[str, Any]

_CameraStep = tuple[
    _CameraObs,
    float,  # reward
    bool,  # terminated
    float,  # iou
    float | None,  # final_iou
    bool,  # hull_exit
    float,  # estimated_iou
    int,  # points_dropped
]

_BatchObs = tuple[
    npt.NDArray[np.float32],  # points (N, P, 3)
    npt.NDArray[np.int8],  # labels (N, P)
    npt.NDArray[np.float32],  # gripper (N, 3)
    npt.NDArray[np.float32],  # place (N, 3)
    npt.NDArray[np.int64],  # step (N,)
]

_CameraBatchObs = tuple[
    _CameraObs,  # every entry (N, ...)
    npt.NDArray[np.float32],  # estimated_iou (N,)
    npt.NDArray[np.int64],  # points_dropped (N,)
]

@final
class Env:
    """One HalfFold environment, made from a JSON config (reset with seed 0). With a camera
    ``obs_mode`` (``"camera"``, ``"camera_nolabel"``, ``"rgbd"``) it also holds the episode's
    perceiver (``perception_json``: a perception config, missing fields default), remade at each
    reset with a seed derived from the reset, and ``reset``/``step`` return camera observations."""

    def __new__(cls, config_json: str, obs_mode: str | None = None, perception_json: str | None = None) -> Env: ...
    @property
    def obs_mode(self) -> str | None:
        """The camera observation mode, None for particles."""
    @property
    def perception_json(self) -> str | None:
        """The validated perception config, as JSON (every field); None for particles."""
    @property
    def estimated_iou(self) -> float | None:
        """The perceiver's IoU estimate from the last observed cloud; None for particles."""
    @property
    def points_dropped(self) -> int | None:
        """Points of the last camera observation beyond ``max_points``; None for particles."""
    @property
    def config_json(self) -> str:
        """The validated config, as JSON (every field filled in)."""
    @property
    def num_particles(self) -> int:
        """Number of particles P (fixed once made)."""
    @property
    def action_norm(self) -> float:
        """Largest gripper displacement per action in metres (v)."""
    @property
    def max_steps(self) -> int:
        """The step limit."""
    def reset(self, seed: int | None = None, options_json: str | None = None) -> _Obs | _CameraObs:
        """Starts an episode; ``seed=None`` continues the env's own seed stream. Returns
        ``(points, labels, gripper, place, step)``, or the observation dict in camera modes."""
    def step(self, action: npt.NDArray[np.float32]) -> _Step | _CameraStep:
        """One action in [-1, 1] units (float32 (3,)): the gripper moves by ``action * v``, norm
        capped at v. Returns ``(points, labels, gripper, place, step, reward, terminated, iou,
        final_iou, hull_exit)``; in camera modes ``(obs dict, reward, terminated, iou, final_iou,
        hull_exit, estimated_iou, points_dropped)``."""
    def render_camera(self) -> npt.NDArray[np.uint8]:
        """Camera modes: every camera's view, then a top-down panel of the last cloud, (H, W, 3)."""
    def perceiver_snapshot(self) -> bytes | None:
        """The perceiver's whole state as bytes; None for particles."""
    def restore_perceiver(self, state: bytes) -> None:
        """Restores bytes from ``perceiver_snapshot`` (same perception config and cloth)."""
    def rollout(
        self, actions: npt.NDArray[np.float32]
    ) -> tuple[npt.NDArray[np.float32], npt.NDArray[np.float32], bool, float | None]:
        """Runs actions (float32 (K, 3), [-1, 1] units) in one call, stopping when the episode
        ends. Returns ``(rewards (k,), iou (k,), terminated, final_iou)`` for the k <= K steps taken."""
    def positions(self) -> npt.NDArray[np.float32]:
        """Particle positions (P, 3) in metres."""
    def labels(self) -> npt.NDArray[np.int8]:
        """Per-particle labels (P,): 1 upper (folded half), 0 bottom."""
    def bottom_reference(self) -> npt.NDArray[np.float32]:
        """The frozen t = 0 bottom-half positions (B, 3)."""
    @property
    def gripper(self) -> list[float]:
        """Gripper position (metres)."""
    @property
    def place(self) -> list[float]:
        """Place target (metres)."""
    @property
    def step_index(self) -> int:
        """Actions taken this episode."""
    @property
    def is_done(self) -> bool:
        """Whether the episode has ended."""
    @property
    def iou(self) -> float:
        """Fold IoU of the current state."""
    @property
    def final_iou(self) -> float | None:
        """The final fold IoU, once the episode has ended."""
    @property
    def hull_exit(self) -> bool:
        """Whether the gripper lies outside the flat cloth's convex hull."""
    @property
    def max_stretch(self) -> float:
        """Largest structural stretch seen this episode."""
    @property
    def pick_index(self) -> int:
        """The grasped particle's index."""
    @property
    def particle_radius(self) -> float:
        """Contact radius of a particle in metres."""
    @property
    def episode_cloth_json(self) -> str:
        """This episode's cloth parameters, as JSON."""
    @property
    def hull(self) -> list[list[float]]:
        """Convex hull of the flat cloth at t = 0 (xy vertices)."""
    def snapshot(self) -> bytes:
        """The whole episode state as bytes."""
    def restore(self, state: bytes) -> None:
        """Restores bytes from ``snapshot`` (same config)."""
    def __reduce__(
        self,
    ) -> tuple[type[Env], tuple[str, str | None, str | None], tuple[bytes, bytes | None]]: ...
    def __setstate__(self, state: tuple[bytes, bytes | None]) -> None: ...

@final
class Batch:
    """N environments of one config, stepped in parallel (rayon), each reset with seed 0; with a
    camera ``obs_mode``, one perceiver per env (seeded as ``Env``'s)."""

    def __new__(
        cls, config_json: str, n: int, obs_mode: str | None = None, perception_json: str | None = None
    ) -> Batch: ...
    @property
    def obs_mode(self) -> str | None:
        """The camera observation mode, None for particles."""
    @property
    def perception_json(self) -> str | None:
        """The validated perception config, as JSON; None for particles."""
    def render_camera(self, i: int) -> npt.NDArray[np.uint8]:
        """Env i's camera picture (H, W, 3), as ``Env.render_camera``. Camera modes only."""
    @property
    def num_envs(self) -> int:
        """Number of environments N."""
    @property
    def num_particles(self) -> int:
        """Number of particles P per environment."""
    @property
    def config_json(self) -> str:
        """The validated config, as JSON."""
    def reset(
        self, seeds: list[int | None], options_json: str | None = None, mask: list[bool] | None = None
    ) -> tuple[_BatchObs | _CameraBatchObs, npt.NDArray[np.float32], npt.NDArray[np.bool_]]:
        """Resets the envs where ``mask`` is true (all when None), env i with ``seeds[i]``.
        Returns the batch observation (in camera modes ``(obs dict, estimated_iou,
        points_dropped)``) and ``(iou, hull_exit)``."""
    def step(
        self, actions: npt.NDArray[np.float32], autoreset: bool = True
    ) -> tuple[
        _BatchObs | _CameraBatchObs,
        tuple[
            npt.NDArray[np.float32],  # reward
            npt.NDArray[np.bool_],  # terminated
            npt.NDArray[np.float32],  # iou
            npt.NDArray[np.float32],  # final_iou (NaN where the episode goes on)
            npt.NDArray[np.bool_],  # hull_exit
            npt.NDArray[np.bool_],  # reset on this call
        ],
    ]:
        """Steps every env (actions float32 (N, 3) in [-1, 1] units). With ``autoreset``, an env
        that ended on the previous call is reset instead (NEXT_STEP)."""
    def snapshot(self, i: int) -> bytes:
        """Env i's whole episode state as bytes."""
    def episode_cloth_json(self, i: int) -> str:
        """The cloth parameters of env i's episode, as JSON."""
    def pending_reset(self) -> list[bool]:
        """Whether env i will be reset by the next ``step(autoreset=True)``."""

# -- planners (python/src/agents.rs) ------------------------------------------------------------

_Vec3 = Sequence[float] | npt.NDArray[np.float32]

@final
class Mppi:
    """MPPI as in AdaFold (Algorithm 1, Eq. 3), ask/tell. Shapes: N candidates, L padded steps
    (``H_t`` sampled actions then place reaching), metres throughout.

    ``Mppi(start, place, *, config_json=None, seed=0, centre=(0, 0), action_norm=0.03,
    bounds=((-0.3, -0.3, 0.01), (0.3, 0.3, 0.3)))``, or ``Mppi.from_env(env, ...)``.
    ``config_json``: the planner's config (see ``MPPI_DEFAULT_CONFIG``); invalid settings raise
    ``ValueError``.
    """

    def __new__(
        cls,
        start: _Vec3,
        place: _Vec3,
        *,
        config_json: str | None = None,
        seed: int = 0,
        centre: tuple[float, float] = ...,
        action_norm: float = 0.03,
        bounds: tuple[_Vec3, _Vec3] = ...,
    ) -> Mppi: ...
    @staticmethod
    def from_env(env: Env, *, config_json: str | None = None, seed: int = 0) -> Mppi:
        """A planner for the current episode of ``env`` (a ``_core.Env``, just reset)."""
    def reset(self, seed: int, env: Env | None = None) -> None:
        """Starts a new episode (t = 0, mean re-initialised); with ``env``, re-reads the geometry."""
    @property
    def config_json(self) -> str:
        """The settings, as JSON."""
    @property
    def step_index(self) -> int:
        """t, control steps told so far."""
    @property
    def horizon(self) -> int:
        """``H_t = min(H, T - t)`` (0 once the planned steps are over)."""
    @property
    def mean(self) -> npt.NDArray[np.float32]:
        """The current mean, (H_t, 3) metres."""
    @property
    def plan(self) -> npt.NDArray[np.float32]:
        """The last updated plan, (H, 3) metres."""
    @property
    def weights(self) -> npt.NDArray[np.float32]:
        """Weights of the last update, (N,)."""
    @property
    def effective_samples(self) -> float:
        """Effective sample size of the last update."""
    def ask(
        self, gripper: npt.NDArray[np.float32]
    ) -> tuple[npt.NDArray[np.float32], npt.NDArray[np.float32], npt.NDArray[np.int64], int]:
        """Samples N candidates from ``gripper`` (3,): ``(actions (N, L, 3), paths (N, L, 3),
        lengths (N,), horizon)``. Padding: zero actions, repeated last positions."""
    def cost(
        self,
        upper: npt.NDArray[np.float32],
        bottom: npt.NDArray[np.float32],
        hull: npt.NDArray[np.float32],
    ) -> npt.NDArray[np.float32]:
        """The paper's cost of the pending candidates from predicted upper halves ``upper``
        (N, L, P, 3), the bottom reference (B, 3) and the t = 0 hull (V, 2): (N,) costs.
        Raises ``RuntimeError`` without a pending ``ask()``."""
    def tell(self, costs: npt.NDArray[np.float32]) -> npt.NDArray[np.float32]:
        """Updates the mean from (N,) costs and returns the action to execute, (3,) metres."""
    def update(self, costs: npt.NDArray[np.float32]) -> npt.NDArray[np.float32]:
        """Eq. (3) without executing (another MPPI iteration at the same t): the updated plan."""
    def advance(self) -> npt.NDArray[np.float32] | None:
        """Open loop: the next action of the plan without re-planning (None once used up)."""
    def straight_step(self, gripper: npt.NDArray[np.float32]) -> npt.NDArray[np.float32]:
        """A straight step of at most v from ``gripper`` towards the place, (3,) metres."""

@final
class Agent:
    """A Rust policy acting on a ``_core.Env``: ``Agent.triangular(env)``, ``Agent.fixed(env,
    shape_json)``, ``Agent.random(env, seed)``, ``Agent.oracle(env, config_json, seed)``.
    ``reset(env)`` after each env reset, ``act(env)`` -> (3,) metres; both read the env's true
    state (through a private mirror synced from ``env.snapshot()``)."""

    @staticmethod
    def triangular(env: Env) -> Agent:
        """The paper's Triangular path (apex at the xy midpoint, 0.08 m up)."""
    @staticmethod
    def fixed(env: Env, shape_json: str, reference_split: bool = False) -> Agent:
        """A fixed shape (JSON, see ``reference_grid_json``); ``reference_split`` cuts legs as the
        reference code does (``int(len / v)`` steps)."""
    @staticmethod
    def random(env: Env, seed: int = 0, steps: int = 12) -> Agent:
        """The Random baseline: ``steps`` (T = 12) constrained random actions, then straight to the place."""
    @staticmethod
    def oracle(env: Env, config_json: str | None = None, seed: int = 0) -> Agent:
        """AdaFold-Oracle: MPPI with the simulator itself as the model (rollouts in parallel)."""
    def reset(self, env: Env) -> None:
        """Starts an episode: call after ``env.reset(...)``."""
    def act(self, env: Env) -> npt.NDArray[np.float32]:
        """The next action for ``env``'s current state, (3,) metres. Raises
        ``halffold.EpisodeOverError`` once the episode has ended."""
    @property
    def name(self) -> str:
        """The policy's name."""

def mppi_batch_cost(
    upper: npt.NDArray[np.float32],
    paths: npt.NDArray[np.float32],
    lengths: npt.NDArray[np.int64],
    horizon: int,
    bottom: npt.NDArray[np.float32],
    hull: npt.NDArray[np.float32],
    cost_json: str | None = None,
) -> npt.NDArray[np.float32]:
    """The paper's batched cost: ``upper`` (N, L, P, 3) predicted upper halves, ``paths``
    (N, L, 3) gripper positions, ``lengths`` (N,), ``horizon`` H_t, ``bottom`` (B, 3), ``hull``
    (V, 2) -> (N,). ``cost_json``: the cost weights (default: the paper's)."""

def mppi_weights(costs: npt.NDArray[np.float32], temperature: float) -> npt.NDArray[np.float32]:
    """The MPPI weights of Eq. (3) for (N,) costs at temperature lambda (shifted by the minimum)."""

def fixed_path(env: Env, shape_json: str, reference_split: bool = False) -> npt.NDArray[np.float32]:
    """The gripper positions (K, 3) along a fixed shape (JSON, e.g. ``{"kind": "triangular",
    "height": 0.08}``) for the current episode of ``env``; ``reference_split`` cuts legs as the
    reference code does (``int(len / v)`` steps)."""

def reference_grid_json() -> str:
    """The reference code's grid of fixed shapes (71), as JSON."""
