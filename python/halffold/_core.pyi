"""The HalfFold simulator (Rust): ``Env``, ``Batch`` and the config presets.

Private to the ``halffold`` package: use ``gymnasium.make("HalfFold-v0")`` instead. Configs cross
as JSON once, when an env is made; every array returned is fresh (the caller's to keep). Errors
are raised as :mod:`halffold.exceptions` classes.
"""

from typing import final

import numpy as np
import numpy.typing as npt

__version__: str
ENV_VERSION: str
PRESETS: list[str]

def preset_json(name: str) -> str:
    """The full config of a preset (``"default"`` or ``"reference"``), as JSON."""

def validate_config(config_json: str) -> str:
    """Parses and validates a JSON config; returns it with every field filled in."""

def _panic_for_tests(message: str) -> None:
    """Panics inside the call wrapper (for the test suite): raises ``halffold.InternalError``."""

def simulator_version() -> str:
    """The simulator's version string (``HalfFold-v0/halffold-env x.y.z``)."""

_Obs = tuple[
    npt.NDArray[np.float32],  # points (P, 3)
    npt.NDArray[np.int8],  # labels (P,)
    npt.NDArray[np.float32],  # gripper (3,)
    npt.NDArray[np.float32],  # place (3,)
    int,  # step
]

_BatchObs = tuple[
    npt.NDArray[np.float32],  # points (N, P, 3)
    npt.NDArray[np.int8],  # labels (N, P)
    npt.NDArray[np.float32],  # gripper (N, 3)
    npt.NDArray[np.float32],  # place (N, 3)
    npt.NDArray[np.int64],  # step (N,)
]

@final
class Env:
    """One HalfFold environment, made from a JSON config (reset with seed 0)."""

    def __new__(cls, config_json: str) -> Env: ...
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
    def reset(self, seed: int | None = None, options_json: str | None = None) -> _Obs:
        """Starts an episode; ``seed=None`` continues the env's own seed stream."""
    def step(
        self, action: npt.NDArray[np.float32]
    ) -> tuple[
        npt.NDArray[np.float32],
        npt.NDArray[np.int8],
        npt.NDArray[np.float32],
        npt.NDArray[np.float32],
        int,
        float,
        bool,
        float,
        float | None,
        bool,
    ]:
        """One action in [-1, 1] units (float32 (3,)): the gripper moves by ``action * v``, norm
        capped at v. Returns ``(points, labels, gripper, place, step, reward, terminated, iou,
        final_iou, hull_exit)``."""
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
    def __reduce__(self) -> tuple[type[Env], tuple[str], bytes]: ...
    def __setstate__(self, state: bytes) -> None: ...

@final
class Batch:
    """N environments of one config, stepped in parallel (rayon), each reset with seed 0."""

    def __new__(cls, config_json: str, n: int) -> Batch: ...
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
    ) -> tuple[_BatchObs, npt.NDArray[np.float32], npt.NDArray[np.bool_]]:
        """Resets the envs where ``mask`` is true (all when None), env i with ``seeds[i]``.
        Returns the batch observation and ``(iou, hull_exit)``."""
    def step(
        self, actions: npt.NDArray[np.float32], autoreset: bool = True
    ) -> tuple[
        _BatchObs,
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
