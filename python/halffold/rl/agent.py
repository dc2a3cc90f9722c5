"""A trained ``halffold rl`` policy as an agent of the project's protocol
(:class:`halffold.agents.Agent`), and the factory the benchmark registers."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["PolicyAgent", "make_agent", "check"]

_FLAT_ORDER = ("points", "labels", "gripper", "place", "step")


class PolicyAgent:
    """Acts with an SB3 policy (``policy.predict``, deterministic by default). Takes the env's
    particle observations: a dict (``particles``) or its flat vector (``particles_flat``); a dict is
    flattened (points, labels, gripper, place, step) for a policy trained on flat observations."""

    def __init__(self, policy: Any, config: dict[str, Any], *, deterministic: bool = True) -> None:
        self.policy = policy
        self.config = config
        self.obs_mode = config["env_kwargs"].get("obs_mode", "particles")
        self.deterministic = deterministic
        self.name = f"{config['algo'].upper()} ({self.obs_mode})"

    def _batch(self, obs: Any) -> Any:
        if isinstance(obs, dict):
            if "valid" in obs:
                raise ValueError(f"{self.name} was trained on particle observations, not camera ones")
            if self.obs_mode == "particles_flat":
                parts = [np.asarray(obs[k], np.float32).ravel() for k in _FLAT_ORDER]
                return np.concatenate(parts)[None]
            return {k: np.asarray(v)[None] for k, v in obs.items()}
        if self.obs_mode != "particles_flat":
            raise ValueError(f"{self.name} takes dict observations (obs_mode='particles')")
        return np.asarray(obs, np.float32)[None]

    def reset(self, obs: Any, info: dict[str, Any]) -> None:
        pass

    def act(self, obs: Any, info: dict[str, Any]) -> np.ndarray:
        action, _ = self.policy.predict(self._batch(obs), deterministic=self.deterministic)
        return np.clip(np.asarray(action, np.float32).reshape(3), -1.0, 1.0)

    @classmethod
    def load(cls, directory: str | Path, *, device: str = "cpu", deterministic: bool = True) -> PolicyAgent:
        """The agent of a checkpoint folder (``policy.safetensors`` and ``policy.json``)."""
        from halffold.rl.checkpoint import load_policy

        policy, config = load_policy(directory, device)
        return cls(policy, config, deterministic=deterministic)

    def __repr__(self) -> str:
        return f"PolicyAgent({self.name})"


def make_agent(env: Any, seed: int, *, checkpoint: str, device: str = "cpu", deterministic: bool = True) -> PolicyAgent:
    """The benchmark's factory (``factory(env, seed, **config)``): ``checkpoint`` is the folder
    written by ``halffold rl train``. The policy is deterministic, so ``seed`` is not used."""
    return PolicyAgent.load(checkpoint, device=device, deterministic=deterministic)


def check(config: dict[str, Any]) -> str | None:
    """Why :func:`make_agent` cannot run with ``config``, or None."""
    path = config.get("checkpoint")
    if path is None:
        return "an rl agent needs checkpoint=DIR (a folder written by `halffold rl train`)"
    if not (Path(path) / "policy.json").exists():
        return f"{path} is not a `halffold rl train` checkpoint (no policy.json)"
    try:
        import safetensors  # noqa: F401
        import stable_baselines3  # noqa: F401
    except ImportError as err:
        return f"an rl agent needs stable-baselines3 and safetensors ({err})"
    return None
