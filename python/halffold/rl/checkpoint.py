"""Checkpoints of ``halffold rl train`` without pickles: the policy's weights in
``policy.safetensors`` and what rebuilds it in ``policy.json`` (algorithm, observation mode, env
kwargs, hyperparameters in their JSON form). Loading rebuilds the SB3 model from that JSON on a
one-env batch and copies the weights in; nothing is unpickled.

SB3's own ``model.save`` zip is not used: its ``data`` part stores spaces, schedules and the
action noise with cloudpickle, and ``BasePolicy.load`` calls ``torch.load(weights_only=False)``.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from halffold.nn.checkpoint import CheckpointError, load_weights, read_record, save_weights, write_record

__all__ = ["WEIGHTS", "CONFIG", "save", "load_config", "load_model", "load_policy"]

WEIGHTS = "policy.safetensors"
CONFIG = "policy.json"
FORMAT = "halffold-rl-policy/1"


def save(model: Any, directory: str | Path, config: dict[str, Any]) -> Path:
    """Writes ``model.policy``'s weights and ``config`` (JSON-serialisable) into ``directory``."""
    d = Path(directory)
    save_weights(model.policy, d / WEIGHTS)
    write_record(d / CONFIG, dict(config, format=FORMAT, num_timesteps=int(model.num_timesteps)))
    return d


def load_config(directory: str | Path) -> dict[str, Any]:
    """The ``policy.json`` of a checkpoint."""
    d = Path(directory)
    if not (d / CONFIG).exists() or not (d / WEIGHTS).exists():
        raise CheckpointError(f"{d}: not a halffold rl checkpoint (it needs {CONFIG} and {WEIGHTS})")
    return read_record(d / CONFIG, FORMAT)


def load_model(directory: str | Path, device: str = "cpu") -> tuple[Any, dict[str, Any]]:
    """The SB3 model of a checkpoint (rebuilt on a one-env batch, with a one-transition replay
    buffer: it is for acting, not for resuming training) and its config."""
    from halffold.rl.build import build_model

    config = load_config(directory)
    hp = dict(config["hyperparams"])
    if "buffer_size" in hp:
        hp["buffer_size"] = 1
    if config["algo"] == "ppo":  # one env: a minibatch of the whole (unused) rollout buffer
        hp["batch_size"] = hp.get("n_steps", 2048)
    model = build_model(config["algo"], hp, num_envs=1, seed=0, env_kwargs=config["env_kwargs"], device=device)
    load_weights(model.policy, Path(directory) / WEIGHTS, device=device)
    model.policy.set_training_mode(False)
    return model, config


def load_policy(directory: str | Path, device: str = "cpu") -> tuple[Any, dict[str, Any]]:
    """The SB3 policy of a checkpoint and its config."""
    model, config = load_model(directory, device)
    policy = model.policy
    model.env.close()
    return policy, config
