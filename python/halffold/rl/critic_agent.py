"""DDPG-Critic at test time: AdaFold's sampler (the MPPI planner's ``ask``) draws N candidate action
sequences, the per-point critic scores their first actions, and the best candidate is executed.

``select`` says how (the paper's "execute the best one" reads two ways):

- ``"sequence"`` (default): score once, at t = 0, and execute the best candidate whole, its sampled
  actions and its straight place reaching, without re-planning;
- ``"best"``: re-plan every step and execute the best first action;
- ``"mppi"``: re-plan every step and execute the planner's Q-weighted mean.

The planner is told the costs ``-Q`` so that its mean follows the critic; once the planned steps
are over (``H_t = 0``) it goes straight to the place, as every agent of the project does. On the
suite (docs/BENCHMARKS.md) re-planning drives the gripper past the place: the dataset's
trajectories never go there, and the critic's values beyond them are extrapolated.

Checkpoints: :func:`save` / :func:`load` (the DDPG policy's weights in safetensors and a JSON record;
nothing is unpickled)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from halffold.agents import PlannerAgent
from halffold.nn.checkpoint import CheckpointError, load_weights, read_record, save_weights, write_record

__all__ = ["CriticAgent", "SHIPPED", "save", "load", "make_agent", "check"]

FORMAT = "halffold-ddpg-critic/2"  # 2: the critic sees the episode's progress
SELECT = ("sequence", "best", "mppi")
#: The shipped critic, trained by `halffold rl offline` on the default dataset (docs/BENCHMARKS.md).
SHIPPED = Path(__file__).resolve().parent / "checkpoints" / "ddpg-critic"


def save(model: Any, directory: str | Path, config: dict[str, Any]) -> Path:
    """Writes ``model.policy``'s weights and ``config`` (the kwargs of :func:`offline.make_model`)."""
    d = Path(directory)
    save_weights(model.policy, d / "critic.safetensors")
    write_record(d / "critic.json", dict(config, format=FORMAT))
    return d


def load(directory: str | Path, device: str = "cpu") -> tuple[Any, dict[str, Any]]:
    """The DDPG model of a DDPG-Critic checkpoint (rebuilt, weights copied in) and its config."""
    from halffold.rl.offline import make_model

    d = Path(directory)
    config = read_record(d / "critic.json", FORMAT)
    config.pop("format")
    try:
        model = make_model(buffer_size=1, device=device, **config)
    except TypeError as err:
        raise CheckpointError(f"{d / 'critic.json'}: not a DDPG-Critic config ({err})") from err
    load_weights(model.policy, d / "critic.safetensors", device=device)
    model.policy.set_training_mode(False)
    return model, config


class CriticAgent(PlannerAgent):
    """Executes the candidate with the highest Q (see the module)."""

    def __init__(
        self, env: Any, critic: Any, *, seed: int = 0, device: str = "cpu", select: str = "sequence", **settings: Any
    ) -> None:
        if select not in SELECT:
            raise ValueError(f"select must be one of {SELECT}, got {select!r}")
        super().__init__(env, seed=seed, **settings)
        self.select = select
        self.critic = critic
        self.device = device

    def reset(self, obs: Any, info: dict[str, Any]) -> None:
        super().reset(obs, info)
        self._plan: list[np.ndarray] | None = None  # select="sequence": the chosen candidate's actions

    def _q(self, obs: Any, first: np.ndarray) -> np.ndarray:
        """Q of each candidate first action (in [-1, 1] units) from ``obs``."""
        import torch as th

        n = len(first)
        batch = {
            k: th.as_tensor(np.repeat(np.asarray(v)[None], n, axis=0), device=self.device)
            for k, v in obs.items()
            if k in ("points", "labels", "gripper", "place", "step")
        }
        with th.no_grad():
            q = self.critic.q1_forward(batch, th.as_tensor(first, device=self.device))
        return np.asarray(q.cpu().numpy(), np.float32).reshape(n)

    def act(self, obs: Any, info: dict[str, Any]) -> np.ndarray:
        gripper = np.asarray(info["gripper"], np.float32)
        p = self.planner
        if self._plan is not None:
            return self._units(self._plan.pop(0) if self._plan else p.straight_step(gripper))
        if p.horizon == 0:
            return self._units(p.straight_step(gripper))
        actions, _paths, lengths, _h = p.ask(gripper)
        first = np.clip(np.asarray(actions[:, 0], np.float32) / self._v, -1.0, 1.0)
        q = self._q(obs, first)
        mean = p.tell(np.ascontiguousarray(-q, np.float32))
        best = int(np.argmax(q))
        if self.select == "mppi":
            return self._units(mean)
        if self.select == "sequence":
            self._plan = list(actions[best, 1 : int(lengths[best])])
        return first[best].astype(np.float32)


def make_agent(
    env: Any, seed: int, *, checkpoint: str | None = None, device: str = "cpu", **settings: Any
) -> CriticAgent:
    """The benchmark's factory: ``checkpoint`` is a folder of ``halffold rl offline`` (default: the
    shipped :data:`SHIPPED`); ``settings`` are the sampler's (``candidates``, ...) and ``select``."""
    model, _ = load(checkpoint or SHIPPED, device)
    return CriticAgent(env, model.critic, seed=seed, device=device, **settings)


def check(config: dict[str, Any]) -> str | None:
    """Why :func:`make_agent` cannot run with ``config``, or None."""
    path = config.get("checkpoint") or SHIPPED
    if not (Path(path) / "critic.json").exists():
        return (
            f"{path} is not a `halffold rl offline` checkpoint (no critic.json): train one with `halffold rl offline`"
        )
    return None
