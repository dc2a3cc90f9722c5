"""The HalfFold simulator (Rust): ``Env``, ``Batch``, the config presets, the exceptions and the
planners.

Private to the ``halffold`` package: use ``gymnasium.make("HalfFold-v0")`` instead. An env's
arguments cross as JSON once, when it is made, and each ``reset``/``step`` returns Gymnasium's
tuple with its info dict; every array returned is fresh (the caller's to keep). Errors are raised
as the exception classes defined here (re-exported by :mod:`halffold.exceptions`).

The planners' ask/tell (``Mppi``, ``mppi_batch_cost``) work in metres; ``Agent.act`` returns the
env's [-1, 1] action units.
"""

from collections.abc import Sequence
from typing import Any, final

import numpy as np
import numpy.typing as npt

__all__ = [
    "Env",
    "Batch",
    "preset",
    "perception_default",
    "simulator_version",
    "_panic_for_tests",
    "ENV_VERSION",
    "PRESETS",
    "OBS_MODES",
    "SUCCESS_IOU",
    "GEOMETRY_FIELDS",
    "PALETTE",
    "__version__",
    "HalfFoldError",
    "ConfigError",
    "ActionError",
    "EpisodeOverError",
    "SnapshotError",
    "PlannerError",
    "InternalError",
    "Mppi",
    "Agent",
    "mppi_batch_cost",
    "mppi_weights",
    "fold_ious",
    "convex_hull",
    "fixed_path",
    "reference_grid_json",
    "ball_mlp_forward",
    "ball_mlp_backward",
    "interpolate_forward",
    "interpolate_backward",
    "MPPI_DEFAULT_CONFIG",
    "PAPER_VARIATIONS",
    "PANTS_OUTLINE",
    "TRIANGULAR_HEIGHT",
    "flat_layout",
]

__version__: str
ENV_VERSION: str
PRESETS: list[str]
OBS_MODES: list[str]
SUCCESS_IOU: float
GEOMETRY_FIELDS: list[str]
#: The one palette of every picture (the cameras, the camera modes' compositor and
#: :mod:`halffold.render`): ``(name, rgb)`` pairs, ``rgb`` as 3 bytes.
PALETTE: list[tuple[str, bytes]]
#: The MPPI planner's default config (the paper's settings), as JSON.
MPPI_DEFAULT_CONFIG: str
#: The paper's variations (``Variations::pose()`` and ``Variations::size()``): ``{"pose": ...,
#: "size": ...}``, each ``{"elastic": [lo, hi], "bending": [lo, hi], "rotation": deg, "sizes":
#: [[width, height], ...]}`` (N/m, degrees, metres; floats as their shortest f32 spelling).
PAPER_VARIATIONS: dict[str, dict[str, Any]]
#: The 7-vertex pants outline (``pants_outline()``), metres, counter-clockwise.
PANTS_OUTLINE: list[list[float]]
#: The paper's apex height of the Triangular path, in metres.
TRIANGULAR_HEIGHT: float

class HalfFoldError(Exception):
    """Base class of every HalfFold error."""

    env: int | None

class ConfigError(HalfFoldError, ValueError):
    """A configuration value, keyword argument or reset option is invalid."""

    field: str | None
    reason: str | None
    def __init__(self, message: str, *, field: str | None = None, reason: str | None = None) -> None: ...

class ActionError(HalfFoldError, ValueError):
    """An action is not finite or has the wrong shape."""

    index: int | None
    def __init__(self, message: str, *, index: int | None = None) -> None: ...

class EpisodeOverError(HalfFoldError, RuntimeError):
    """``step`` was called after the episode ended: call ``reset()`` first."""

class SnapshotError(HalfFoldError, ValueError):
    """A saved state does not belong to this environment."""

class PlannerError(HalfFoldError, RuntimeError):
    """A planner was used out of order."""

class InternalError(HalfFoldError, RuntimeError):
    """The simulator panicked (a bug in HalfFold)."""

def preset(name: str) -> dict[str, Any]:
    """The full config of a preset (``"default"`` or ``"reference"``), as a dict."""

def perception_default() -> dict[str, Any]:
    """The default perception config of the camera observation modes (every field)."""

def _panic_for_tests(message: str) -> None:
    """Panics inside the call wrapper (for the test suite): raises ``halffold.InternalError``."""

def simulator_version() -> str:
    """The simulator's version string (``HalfFold-v0/halffold-env x.y.z``)."""

def flat_layout(particles: int) -> list[tuple[str, int]]:
    """The parts of the ``particles_flat`` vector of P particles, in order, with their lengths:
    points (3 P), labels (P), gripper (3), place (3), step (1)."""

#: An observation: the particles' dict (``points`` (P, 3) f32, ``labels`` (P,) i8, ``gripper``
#: (3,) f32, ``place`` (3,) f32, ``step`` np.int64), the ``particles_flat`` vector (4 P + 7,), or
#: the camera dict (``points``/``labels``/``valid`` (M, ...) or ``depth``/``rgb`` (C, H, W, ...),
#: then ``gripper``, ``place``, ``step``). A ``Batch`` adds a leading N to every array.
_Obs = Any
_Info = dict[str, Any]
_F32 = npt.NDArray[np.float32]

@final
class Env:
    """One observed HalfFold environment, made from its arguments as JSON (``{"preset",
    "config", "cloth", "randomize", "max_steps", "obs_mode", "perception"}``, each optional),
    reset with seed 0. Actions are in [-1, 1] units."""

    def __new__(cls, args_json: str = "{}") -> Env: ...
    @property
    def obs_mode(self) -> str:
        """The observation mode."""
    @property
    def perception(self) -> dict[str, Any] | None:
        """The full perception config in camera modes; None for particles."""
    @property
    def config(self) -> dict[str, Any]:
        """The full, validated config (a fresh dict)."""
    @property
    def config_json(self) -> str:
        """The validated config, as JSON (every field filled in)."""
    @property
    def bounds(self) -> dict[str, Any]:
        """The bounds of the observation space."""
    @property
    def num_particles(self) -> int:
        """Number of particles P (fixed once made)."""
    @property
    def action_norm(self) -> float:
        """Largest gripper displacement per action in metres (v)."""
    @property
    def max_steps(self) -> int:
        """The step limit."""
    def reset(self, seed: int | None = None, options_json: str | None = None) -> tuple[_Obs, _Info]:
        """Starts an episode; ``seed=None`` continues the seed stream (before any seed, draws one
        from entropy). Returns ``(obs, info)``."""
    def step(self, action: npt.NDArray[np.float32]) -> tuple[_Obs, float, bool, bool, _Info]:
        """One action in [-1, 1] units (float32 (3,)): the gripper moves by ``action * v``, norm
        capped at v. Returns ``(obs, reward, terminated, truncated, info)``. Another shape is a
        ``halffold.ActionError``."""
    def render_camera(self) -> npt.NDArray[np.uint8]:
        """Camera modes: every camera's view, then a top-down panel of the last cloud, (H, W, 3)."""
    def rollout(
        self, actions: npt.NDArray[np.float32]
    ) -> tuple[npt.NDArray[np.float32], npt.NDArray[np.float32], bool, float | None]:
        """Runs actions (float32 (K, 3), [-1, 1] units) in one call, stopping when the episode
        ends (``ObservedEnv::rollout``). Returns ``(rewards (k,), iou (k,), terminated,
        final_iou)`` for the k <= K steps taken."""
    def render_particles(self, header: int = 0) -> npt.NDArray[np.uint8]:
        """The particle modes' picture (H, W, 3): top view beside side view, ``header`` blank rows
        on top (for a caption)."""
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
    def pick_index(self) -> int:
        """The grasped particle's index."""
    @property
    def particle_radius(self) -> float:
        """Contact radius of a particle in metres."""
    @property
    def hull(self) -> list[list[float]]:
        """Convex hull of the flat cloth at t = 0 (xy vertices)."""
    def snapshot(self) -> bytes:
        """The whole state as bytes (episode, initial IoU, perceiver)."""
    def restore(self, state: bytes) -> None:
        """Restores bytes from ``snapshot`` (an env of the same arguments)."""
    def __reduce__(self) -> tuple[type[Env], tuple[str], bytes]: ...
    def __setstate__(self, state: bytes) -> None: ...

@final
class Batch:
    """N observed environments of one set of arguments (as ``Env``), stepped in parallel
    (rayon); the batch owns Gymnasium's NEXT_STEP autoreset and checks every action first."""

    def __new__(cls, args_json: str, n: int) -> Batch: ...
    @property
    def obs_mode(self) -> str:
        """The observation mode."""
    @property
    def perception(self) -> dict[str, Any] | None:
        """The full perception config in camera modes; None for particles."""
    @property
    def config(self) -> dict[str, Any]:
        """The full, validated config (a fresh dict)."""
    @property
    def bounds(self) -> dict[str, Any]:
        """The bounds of one env's observation space."""
    @property
    def num_envs(self) -> int:
        """Number of environments N."""
    @property
    def num_particles(self) -> int:
        """Number of particles P per environment."""
    def reset(
        self, seeds: list[int | None], options_json: str | None = None, mask: list[bool] | None = None
    ) -> tuple[_Obs, list[_Info]]:
        """Resets the envs where ``mask`` is true (all when None), env i with ``seeds[i]``.
        Returns the batch observation and one info dict per env."""
    def step(
        self, actions: npt.NDArray[np.float32], autoreset: bool = True
    ) -> tuple[_Obs, npt.NDArray[np.float32], npt.NDArray[np.bool_], list[_Info], npt.NDArray[np.bool_]]:
        """Steps every env (actions float32 (N, 3) in [-1, 1] units): ``(obs, rewards,
        terminated, infos, was_reset)``. With ``autoreset``, an env that ended on the previous
        call is reset instead (NEXT_STEP)."""
    def render_camera(self, i: int) -> npt.NDArray[np.uint8]:
        """Env i's camera picture (H, W, 3), as ``Env.render_camera``. Camera modes only."""
    def render_particles(self, i: int, header: int = 0) -> npt.NDArray[np.uint8]:
        """Env i's picture in the particle modes, as ``Env.render_particles``."""
    def snapshot(self, i: int) -> bytes:
        """Env i's whole state as bytes (as ``Env.snapshot``)."""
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
    ``halffold.ConfigError``.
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
        Raises ``halffold.PlannerError`` without a pending ``ask()``."""
    def tell(self, costs: npt.NDArray[np.float32]) -> npt.NDArray[np.float32]:
        """Updates the mean from (N,) costs and returns the action to execute, (3,) metres."""
    def update(self, costs: npt.NDArray[np.float32]) -> npt.NDArray[np.float32]:
        """Eq. (3) without executing (another MPPI iteration at the same t): the updated plan."""
    def simulate(
        self,
        env: Env,
        *,
        elastic: float | None = None,
        bending: float | None = None,
        noise: float = 0.0,
        shift: float = 0.0,
        seed: int = 0,
    ) -> tuple[npt.NDArray[np.float32], npt.NDArray[np.float32], npt.NDArray[np.float32]]:
        """The pending candidates rolled out on clones of ``env``'s true state: ``(costs (N,),
        final_ious (N,), positions (N, P, 3))`` (the cost J, the IoU after place reaching, every
        particle's final position). The planner's state is unchanged. ``elastic``, ``bending``
        (N/m), ``noise`` (metres of Gaussian noise on each free particle's position) and
        ``shift`` (metres per axis of one translation of all free particles), seeded by ``seed``,
        misspecify the simulator: the ranking benchmark's ceilings."""
    def advance(self) -> npt.NDArray[np.float32] | None:
        """Open loop: the next action of the plan without re-planning (None once used up)."""
    def straight_step(self, gripper: npt.NDArray[np.float32]) -> npt.NDArray[np.float32]:
        """A straight step of at most v from ``gripper`` towards the place, (3,) metres."""

@final
class Agent:
    """A Rust policy acting on a ``_core.Env`` (or env ``index`` of a ``_core.Batch``):
    ``Agent.triangular(env)``, ``Agent.fixed(env, shape_json)``, ``Agent.random(env, seed)``,
    ``Agent.oracle(env, config_json, seed)``. ``reset(env)`` after each env reset, ``act(env)``
    -> (3,) in the env's [-1, 1] units (metres with ``metres=True``); both read the env's true
    state in place."""

    @staticmethod
    def triangular(env: Env | Batch) -> Agent:
        """The paper's Triangular path (apex at the xy midpoint, 0.08 m up)."""
    @staticmethod
    def fixed(env: Env | Batch, shape_json: str, reference_split: bool = False) -> Agent:
        """A fixed shape (JSON, see ``reference_grid_json``); ``reference_split`` cuts legs as the
        reference code does (``int(len / v)`` steps)."""
    @staticmethod
    def random(env: Env | Batch, seed: int = 0, steps: int = 12, episode: int = 0) -> Agent:
        """The Random baseline: ``steps`` (T = 12) constrained random actions, then straight to the
        place; its next episode is episode ``episode`` of ``seed``'s streams (0: the first)."""
    @staticmethod
    def oracle(env: Env | Batch, config_json: str | None = None, seed: int = 0) -> Agent:
        """AdaFold-Oracle: MPPI with the simulator itself as the model (rollouts in parallel).
        ``config_json``'s errors name their field (``candidates``) and its range."""
    def reset(self, env: Env | Batch, index: int | None = None) -> None:
        """Starts an episode: call after ``env.reset(...)`` (``index``: env ``index`` of a ``Batch``)."""
    def act(self, env: Env | Batch, index: int | None = None, *, metres: bool = False) -> npt.NDArray[np.float32]:
        """The next action for ``env``'s current state (``index``: env ``index`` of a ``Batch``),
        (3,) in [-1, 1] units, or the displacement in metres with ``metres=True``. Raises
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

def fold_ious(
    upper: npt.NDArray[np.float32], bottom: npt.NDArray[np.float32], cell: float = ...
) -> npt.NDArray[np.float32]:
    """The fold IoU of each of N clouds ``upper`` (N, P, 3) against one ``bottom`` (B, 3), (N,);
    ``cell``: the metric's cell in metres (default the env's, 0.01)."""

def convex_hull(points: npt.NDArray[np.float32]) -> npt.NDArray[np.float32]:
    """The convex hull of the xy projections of ``points`` (P, 3), counter-clockwise, (V, 2)."""

def mppi_weights(costs: npt.NDArray[np.float32], temperature: float) -> npt.NDArray[np.float32]:
    """The MPPI weights of Eq. (3) for (N,) costs at temperature lambda (shifted by the minimum)."""

def fixed_path(env: Env, shape_json: str, reference_split: bool = False) -> npt.NDArray[np.float32]:
    """The gripper positions (K, 3) along a fixed shape (JSON, e.g. ``{"kind": "triangular",
    "height": 0.08}``) for the current episode of ``env``; ``reference_split`` cuts legs as the
    reference code does (``int(len / v)`` steps)."""

def reference_grid_json() -> str:
    """The reference code's grid of fixed shapes (71), as JSON."""

def ball_mlp_forward(
    f: _F32, c: _F32, nb: npt.NDArray[np.int64], w1: _F32, b1: _F32, w2: _F32, b2: _F32
) -> tuple[_F32, npt.NDArray[np.uint8]]:
    """A set abstraction's MLP after its first layer and the max over each ball
    (``halffold.nn.pointnet.BallMlp``): ``f`` (B, N, d0), ``c`` (B, M, d0), ``nb`` (B or 1, M, k),
    ``w1`` (d1, d0), ``b1`` (d1,), ``w2`` (d2, d1), ``b2`` (d2,) -> (y (B, M, d2), the neighbour of
    each channel's max (B, M, d2))."""

def ball_mlp_backward(
    f: _F32,
    c: _F32,
    nb: npt.NDArray[np.int64],
    w1: _F32,
    b1: _F32,
    w2: _F32,
    b2: _F32,
    arg: npt.NDArray[np.uint8],
    gy: _F32,
) -> tuple[_F32, _F32, _F32, _F32, _F32, _F32]:
    """The gradients (f, c, w1, b1, w2, b2) of :func:`ball_mlp_forward`'s y for ``gy`` (B, M, d2)."""

def interpolate_forward(feat: _F32, idx: npt.NDArray[np.int64], w: _F32) -> _F32:
    """Feature propagation's interpolation (``halffold.nn.pointnet.Interpolate``): ``feat``
    (B, N, C), ``idx`` (B or 1, M, k) neighbours in N, ``w`` (B, M, k) their weights -> y (B, M, C),
    the weighted sum of each query's neighbours' features."""

def interpolate_backward(feat: _F32, idx: npt.NDArray[np.int64], w: _F32, gy: _F32) -> tuple[_F32, _F32]:
    """The gradients (feat (B, N, C), w (B, M, k)) of :func:`interpolate_forward`'s y for ``gy`` (B, M, C)."""
