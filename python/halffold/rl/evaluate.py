"""``halffold rl eval``: a trained policy scored like any other agent, with
:func:`halffold.agents.rollout` on ``HalfFold-v0`` (episode i reset with ``seed + i``)."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

from halffold.stats import stats, success_rate

__all__ = ["evaluate"]


def evaluate(
    checkpoint: str | Path, *, episodes: int = 10, seed: int = 0, device: str = "cpu", deterministic: bool = True
) -> dict[str, Any]:
    """Final IoUs of the checkpoint's policy on ``episodes`` episodes."""
    import gymnasium as gym

    import halffold  # noqa: F401  (registers HalfFold-v0)
    from halffold.agents import rollout
    from halffold.nn.checkpoint import CheckpointError
    from halffold.rl.agent import PolicyAgent

    try:
        agent = PolicyAgent.load(checkpoint, device=device, deterministic=deterministic)
    except (KeyError, TypeError, AttributeError) as err:  # a policy.json that parses but rebuilds no policy
        raise CheckpointError(
            f"{Path(checkpoint) / 'policy.json'}: not a policy of `halffold rl train` ({err!r})"
        ) from err
    env = gym.make("HalfFold-v0", **agent.config["env_kwargs"])
    start = time.perf_counter()
    ious = [rollout(env, agent, seed=seed + i).final_iou for i in range(episodes)]
    env.close()
    summary = stats(ious)
    return {
        "agent": agent.name,
        "checkpoint": str(checkpoint),
        "episodes": episodes,
        "seeds": [seed, seed + episodes - 1],
        "final_ious": ious,
        "mean_final_iou": summary["mean"],
        "std_final_iou": summary["std"],
        "success_rate": success_rate(ious),
        "seconds": time.perf_counter() - start,
    }
