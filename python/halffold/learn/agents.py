"""AdaFold's agents: MPPI (:class:`halffold.agents.MppiAgent`) with the learned model.

- :class:`AdaFold`: closed loop, re-plans at every step; z is encoded once per control step
  from the real history of observations (the last K + 1 frames and the actions taken).
- :class:`AdaFoldOL` (AdaFold-OL): plans once at t = 0 and executes the plan open loop.
- :class:`AdaFoldNL` (AdaFold-NL): no labels. Its model sees and predicts the whole cloud, and
  the cost scores the label-free estimate: the predicted points on the pick side of the fold
  line (the perpendicular bisector of pick and place) against the t = 0 bottom half.

Each control step: ``ask`` (Rust samples N candidates), the model predicts the N candidates of
each horizon step in one batch (the observation's graph and z computed once), the paper's cost
(Rust), ``tell``. Observations: particles (``obs_mode="particles"``, the paper's simulated
Table I), or the camera clouds (``"camera"``: the labelled upper points; ``"camera_nolabel"``
for AdaFold-NL), resampled to the model's number of points (farthest point sampling).

Example::

    import gymnasium as gym
    import halffold
    from halffold.agents import rollout
    from halffold.learn.agents import AdaFold

    env = gym.make("HalfFold-v0")
    print(rollout(env, AdaFold(env, seed=0), seed=0).final_iou)  # the shipped small model
"""

from __future__ import annotations

import inspect
from pathlib import Path
from typing import Any

import numpy as np

from halffold.agents import MppiAgent, core_env
from halffold.learn.entries import CHECKPOINTS, checkpoint_path, members

__all__ = ["AdaFold", "AdaFoldOL", "AdaFoldNL", "SHIPPED", "shipped_checkpoint", "load_model"]

#: The checkpoints shipped inside the package (``halffold train --size small`` on the default
#: dataset; ``small-nl`` with ``--no-labels``).
SHIPPED: dict[str, Path] = CHECKPOINTS


def shipped_checkpoint(name: str = "small") -> Path:
    """The path of a shipped checkpoint (``small`` or ``small-nl``)."""
    if name not in SHIPPED:
        raise ValueError(f"unknown shipped checkpoint {name!r}; expected one of {sorted(SHIPPED)}")
    if not SHIPPED[name].exists():
        raise FileNotFoundError(f"{SHIPPED[name]} is missing from this installation")
    return SHIPPED[name]


def load_model(model: Any = None, *, default: str = "small", device: str = "cpu") -> Any:
    """An :class:`~halffold.learn.model.AdaFoldModel` in eval mode: ``model`` itself, a shipped
    checkpoint's name (:data:`SHIPPED`), a checkpoint path, or the shipped ``default`` when None."""
    from halffold.learn.model import AdaFoldModel, load

    if isinstance(model, AdaFoldModel):
        return model.to(device).eval()
    path = checkpoint_path(model, default)
    if (model is None or str(model) in SHIPPED) and not path.exists():
        raise FileNotFoundError(f"{path} is missing from this installation")
    return load(path, device=device)


def _resample(points: np.ndarray, n: int) -> np.ndarray:
    """``n`` points of ``points`` (M, 3): farthest point sampling when M > n, all of them and
    then farthest-point repeats when M < n (deterministic)."""
    import torch

    from halffold.nn.pointnet import farthest_point_sample

    m = len(points)
    if m == n:
        return points
    if m == 0:
        raise ValueError("the observation holds no point of the cloth")
    t = torch.as_tensor(points, dtype=torch.float32).unsqueeze(0)
    if m > n:
        return points[farthest_point_sample(t, n)[0].numpy()]
    extra = farthest_point_sample(t, min(m, n - m))[0].numpy()
    out = np.concatenate([points, points[extra]])
    while len(out) < n:
        out = np.concatenate([out, points[: n - len(out)]])
    return out


def _flag(name: str, value: Any) -> bool:
    """A boolean setting, also as an agent spec writes it (``compile=1``, ``zero_z=False``): a
    string is read, never taken for true because it is not empty."""
    if isinstance(value, str):
        if value.lower() not in ("0", "1", "true", "false"):
            raise ValueError(f"{name} must be true or false (or 1 / 0), got {value!r}")
        return value.lower() in ("1", "true")
    return bool(value)


class AdaFold:
    """AdaFold: MPPI on the learned model, re-planning at every step.

    ``env``: the env it acts on (read at reset for the fold's geometry, as
    :class:`~halffold.agents.MppiAgent` does; the model sees only the observations).
    ``model``: an ``AdaFoldModel``, a checkpoint path, or None for the shipped ``small``; or an
    ensemble (a list, or names joined by ``+``: ``model="small-v3+runs/a/model.safetensors"``),
    whose members each predict every candidate with their own z, the planner weighing the mean of
    their costs (:meth:`~halffold.agents.MppiAgent.cost`; E times the model's time per step).
    ``seed`` seeds the planner; ``device`` ``"cpu"`` or ``"cuda"``; ``threads`` sets torch's
    intra-op threads (None leaves torch's setting; on a 2-core machine shared with other jobs
    one thread can be much faster than two, see docs/BENCHMARKS.md); ``compile=True`` runs the
    forward model through ``torch.compile`` (the same predictions, about twice as fast on a
    CPU after a one-time compilation of about a minute; it needs a C++ compiler); ``zero_z``
    plans with z = 0 (an ablation); other keywords are MPPI settings (``candidates``,
    ``horizon``, ...)."""

    #: Whether the model's points are the labelled upper half (False: the whole cloud).
    labels: bool = True
    default_checkpoint = "small"

    def __init__(
        self,
        env: Any,
        model: Any = None,
        *,
        seed: int = 0,
        device: str = "cpu",
        threads: int | None = None,
        zero_z: bool = False,
        open_loop: bool = False,
        compile: bool = False,
        **settings: Any,
    ) -> None:
        import torch

        if threads is not None:
            torch.set_num_threads(int(threads))
        self.device = torch.device(device)
        self.models = [load_model(m, default=self.default_checkpoint, device=device) for m in members(model)]
        self.model = self.models[0]
        for m in self.models:
            if bool(m.config.get("labels", True)) != self.labels:
                raise ValueError(f"{type(self).__name__} needs a model trained with labels={self.labels}")
        for key in ("history", "num_points"):
            values = {m.config.get(key) for m in self.models}
            if len(values) > 1:
                raise ValueError(f"an ensemble's models must share their {key}, got {sorted(map(str, values))}")
        self._env = core_env(env)
        self.obs_mode = getattr(getattr(env, "unwrapped", env), "obs_mode", None) or "particles"
        if self.obs_mode.startswith("camera") and any(m.reader is not None for m in self.models):
            raise ValueError(
                "this model reads the cloth from the first frame's tracked points (cloth_reader), which needs "
                f"the particles in a fixed order; obs_mode={self.obs_mode!r} resamples the camera cloud: plan with "
                "obs_mode='particles' or with a model trained without --cloth-reader"
            )
        if self.obs_mode.startswith("camera") and any(m.config.get("z_motion") for m in self.models):
            raise ValueError(
                "this model's g_ψ reads each point's motion between frames (z_motion), which needs the same "
                f"points in every frame; obs_mode={self.obs_mode!r} resamples the camera cloud each frame: "
                "plan with obs_mode='particles' or with a model trained without --z-motion"
            )
        self.history_length = int(self.model.config["history"])
        self.num_points = int(self.model.config.get("num_points", 0)) or None
        self.zero_z = _flag("zero_z", zero_z)
        # dynamic shapes: the number of candidates still moving changes from step to step
        compiled = _flag("compile", compile)
        self._forwards = [torch.compile(m.forward_model, dynamic=True) if compiled else None for m in self.models]
        self.mppi = MppiAgent(env, self._predict, seed=seed, open_loop=_flag("open_loop", open_loop), **settings)
        self.config = self.mppi.config
        self._frames: list[tuple[np.ndarray, np.ndarray]] = []
        self._actions: list[np.ndarray] = []
        #: Seconds spent in the model at each control step of the current episode.
        self.model_seconds: list[float] = []

    @property
    def name(self) -> str:
        return "adafold-ol" if self.config["open_loop"] else "adafold"

    # -- observations -------------------------------------------------------------------------

    def _cloud(self, obs: Any) -> np.ndarray:
        """The points the model sees, (P', 3) float32."""
        points = np.asarray(obs["points"], np.float32)
        labels = np.asarray(obs["labels"])
        if "valid" in obs:
            keep = np.asarray(obs["valid"]).astype(bool)
            if self.labels:
                keep &= labels == 1
            sel = points[keep]
            return _resample(sel, self.num_points or len(sel)).astype(np.float32)
        if self.labels:
            return points[labels == 1]
        return points

    def reset(self, obs: Any, info: dict[str, Any]) -> None:
        self.mppi.reset(obs, info)
        self._frames = [(self._cloud(obs), np.asarray(info["gripper"], np.float32))]
        self._actions = []
        self.model_seconds = []
        self._z: Any = None
        self._geometry(obs, info)

    def _geometry(self, obs: Any, info: dict[str, Any]) -> None:
        pass

    def act(self, obs: Any, info: dict[str, Any]) -> np.ndarray:
        if self._actions:  # the observation after the last action
            self._frames.append((self._cloud(obs), np.asarray(info["gripper"], np.float32)))
        a = self.mppi.act(obs, info)
        self._actions.append(np.asarray(a, np.float32) * float(self._env.action_norm))
        return a

    # -- the model ----------------------------------------------------------------------------

    def history(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The last K + 1 frames of the real history, ``(points (K+1, P', 3), gripper (K+1, 3),
        actions (K+1, 3))``: padded at the episode start with copies of frame 0 and zero actions,
        the current frame's action zero (as the training windows are cut)."""
        t = len(self._frames) - 1
        ks = [max(0, t + k) for k in range(-self.history_length, 1)]
        pts = np.stack([self._frames[i][0] for i in ks])
        grip = np.stack([self._frames[i][1] for i in ks])
        act = np.zeros((len(ks), 3), np.float32)
        for j, k in enumerate(range(-self.history_length, 0)):
            if t + k >= 0:
                act[j] = self._actions[t + k]
        return pts, grip, act

    def encode(self, model: Any = None) -> Any:
        """z of ``model`` (default: the first member) from :meth:`history`; None for a model
        without z (neither g_ψ nor a cloth reader)."""
        import torch

        model = model if model is not None else self.model
        if not model.takes_z:
            return None
        pts, grip, act = self.history()
        dev = self.device
        first = None
        if model.reader is not None:  # the cloth, read from the episode's first observation
            first = tuple(torch.as_tensor(x, device=dev)[None] for x in self._frames[0])
        return model.encode(
            torch.as_tensor(pts, device=dev)[None],
            torch.as_tensor(grip, device=dev)[None],
            torch.as_tensor(act, device=dev)[None],
            first=first,
        )

    def _predict(self, obs: Any, info: dict[str, Any], actions: np.ndarray, paths: np.ndarray) -> np.ndarray:
        import time

        import torch

        start = time.perf_counter()
        pos, grip = self._frames[-1]
        lengths = np.count_nonzero(np.any(actions != 0.0, axis=2), axis=1)
        dev = self.device
        inputs = [torch.as_tensor(x, device=dev) for x in (pos, grip, actions, paths, lengths)]
        uppers = []
        with torch.no_grad():
            for model, forward in zip(self.models, self._forwards):
                z = self.encode(model)  # None for a model without z
                if z is not None and self.zero_z:
                    z = torch.zeros_like(z)
                if model is self.model:
                    self._z = z  # the first member's, as a single model's
                out = model.predict_candidates(*inputs, z, forward=forward)
                uppers.append(self._upper(out).cpu().numpy())
        self.model_seconds.append(time.perf_counter() - start)
        return uppers[0] if len(uppers) == 1 else np.stack(uppers)

    def _upper(self, predicted: Any) -> Any:
        return predicted


#: AdaFold's own keywords beside MPPI's settings (``seed``, ``device``, ``zero_z``, ...): what a
#: settings object given on a command line may hold besides :data:`~halffold.agents.MPPI_SETTINGS`.
ADAFOLD_KEYWORDS: frozenset[str] = frozenset(
    p.name for p in inspect.signature(AdaFold.__init__).parameters.values() if p.kind is p.KEYWORD_ONLY
)


class AdaFoldOL(AdaFold):
    """AdaFold-OL: :class:`AdaFold` that plans once at t = 0 and executes the plan open loop."""

    def __init__(self, env: Any, model: Any = None, **kwargs: Any) -> None:
        kwargs["open_loop"] = True
        super().__init__(env, model, **kwargs)


class AdaFoldNL(AdaFold):
    """AdaFold-NL: no labels. The model (trained with ``halffold train --no-labels``; default:
    the shipped ``small-nl``) sees and predicts the whole cloud; the cost scores the points on
    the pick side of the fold line (as the perception's label-free IoU estimate does)."""

    labels = False
    default_checkpoint = "small-nl"

    @property
    def name(self) -> str:
        return "adafold-nl"

    def _geometry(self, obs: Any, info: dict[str, Any]) -> None:
        import torch

        pick = np.asarray(info["gripper"], np.float64)[:2]
        place = np.asarray(obs["place"], np.float64)[:2]
        normal = pick - place
        normal /= max(1e-12, float(np.linalg.norm(normal)))
        self._line = (
            torch.tensor((pick + place) / 2, dtype=torch.float32, device=self.device),
            torch.tensor(normal, dtype=torch.float32, device=self.device),
        )
        self._far = torch.tensor([pick[0], pick[1], 0.0], dtype=torch.float32, device=self.device)

    def _upper(self, predicted: Any) -> Any:
        """The pick side of each predicted cloud, as a fixed-size array: points on the place
        side are replaced by a copy of a pick-side point of the same cloud (occupancy unchanged),
        and a cloud with none keeps a single point at the t = 0 pick."""
        import torch

        origin, normal = self._line
        side = ((predicted[..., :2] - origin) * normal).sum(-1) > 0  # (N, L, P)
        first = side.to(torch.int8).argmax(-1)  # a pick-side point (0 if none)
        fill = torch.gather(predicted, 2, first[..., None, None].expand(-1, -1, 1, 3))
        none = ~side.any(-1)
        fill = torch.where(none[..., None, None], self._far.expand_as(fill), fill)
        return torch.where(side[..., None], predicted, fill.expand_as(predicted))
