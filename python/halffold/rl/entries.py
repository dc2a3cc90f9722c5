"""The SB3 policies and DDPG-Critic as registry entries (``halffold.agents`` entry points in
``pyproject.toml``). Importing this module imports neither SB3 nor torch."""

from __future__ import annotations

from halffold.agents.registry import Entry, lazy

__all__ = ["RL", "DDPG_CRITIC"]

RL = Entry(
    "rl",
    lazy("halffold.rl.agent:make_agent"),
    check=lazy("halffold.rl.agent:check"),
    description="a policy of `halffold rl train` (SAC, TD3, PPO, DDPG; particle tracks; settings: checkpoint=DIR)",
)

DDPG_CRITIC = Entry(
    "ddpg-critic",
    lazy("halffold.rl.critic_agent:make_agent"),
    paper="DDPG-Critic",
    check=lazy("halffold.rl.critic_agent:check"),
    papers_settings={"select": "sequence"},  # the paper's critic scores whole sequences
    budget=frozenset({"candidates", "threads", "compile"}),  # compute, as AdaFold's
    description="DDPG-Critic: a per-point critic trained offline (`halffold rl offline`) picks the best of the "
    "sampler's candidates (settings: checkpoint=DIR, default the shipped critic; select=sequence|best|mppi; "
    "candidates, ...)",
)
