"""Builds the SB3 model of ``halffold rl``: an algorithm, its hyperparameters and the native batch."""

from __future__ import annotations

from typing import Any

from halffold.rl.hyperparams import POLICIES, algo_class, sb3_kwargs

__all__ = ["make_env", "build_model"]


def make_env(num_envs: int, seed: int, env_kwargs: dict[str, Any]) -> Any:
    """The native batch (``halffold.sb3.make_vec_env``, monitored so that ``final_iou`` is logged)."""
    import halffold.sb3

    return halffold.sb3.make_vec_env(num_envs, seed=seed, **env_kwargs)


def build_model(
    algo: str,
    hp: dict[str, Any],
    *,
    num_envs: int,
    seed: int,
    env_kwargs: dict[str, Any],
    device: str = "cpu",
    tensorboard_log: str | None = None,
    verbose: int = 0,
) -> Any:
    """``ALGO(policy, env, **hp)`` on a fresh batch of ``num_envs`` envs; the policy follows the
    observation mode (``MultiInputPolicy`` for ``particles``, ``MlpPolicy`` for ``particles_flat``)."""
    obs_mode = env_kwargs.get("obs_mode", "particles")
    if obs_mode not in POLICIES:
        raise ValueError(f"halffold rl trains on {', '.join(POLICIES)} observations, got {obs_mode!r}")
    env = make_env(num_envs, seed, env_kwargs)
    cls = algo_class(algo)
    return cls(
        POLICIES[obs_mode],
        env,
        seed=seed,
        device=device,
        tensorboard_log=tensorboard_log,
        verbose=verbose,
        **sb3_kwargs(hp),
    )
