"""DDPG-Critic's per-point critic for Stable-Baselines3 (a custom ``make_critic``).

SB3's stock critic concatenates ``features(obs)`` with the action before an MLP. The paper's critic has
the forward model's shape instead: the action enters per point, as in f_θ, and the value is read from the
first point of the segmentation output. Here that is a PointNet segmentation head in plain torch (a shared
per-point MLP, a max-pooled global feature concatenated back to every point, a per-point MLP); it is not the
PointNet++ of :mod:`halffold.learn` (set abstraction and feature propagation), which would cost far more per
gradient step on a CPU. Each point's input is its position, its label, the gripper and place offsets, the episode's progress (the
observed step over the step limit: the value of a move depends on how many steps are left) and the
action (in [-1, 1] units).
"""

from __future__ import annotations

from typing import Any, cast

import torch as th
from gymnasium import spaces
from stable_baselines3.common.policies import BaseModel
from stable_baselines3.td3.policies import MultiInputPolicy

__all__ = ["PerPointCritic", "PerPointCriticPolicy"]

_IN = 3 + 1 + 3 + 3 + 1 + 3  # point, label, point - gripper, place - point, progress, action


def _mlp(sizes: list[int], last_activation: bool) -> th.nn.Sequential:
    layers: list[th.nn.Module] = []
    for i, (a, b) in enumerate(zip(sizes[:-1], sizes[1:])):
        layers.append(th.nn.Linear(a, b))
        if i < len(sizes) - 2 or last_activation:
            layers.append(th.nn.ReLU())
    return th.nn.Sequential(*layers)


class _PointNetQ(th.nn.Module):
    def __init__(self, hidden: int) -> None:
        super().__init__()
        self.local = _mlp([_IN, hidden, hidden], last_activation=True)
        self.head = _mlp([2 * hidden, hidden, 1], last_activation=False)

    def forward(self, x: th.Tensor) -> th.Tensor:  # (B, P, IN) -> (B, P)
        local = self.local(x)
        glob = local.max(dim=1, keepdim=True).values.expand_as(local)
        return self.head(th.cat([local, glob], dim=-1)).squeeze(-1)


class PerPointCritic(BaseModel):
    """Q(s, a) from the first point of a per-point segmentation output; ``n_critics`` heads, as
    SB3's ``ContinuousCritic`` (``forward`` returns a tuple, ``q1_forward`` the first)."""

    def __init__(
        self, observation_space: spaces.Space, action_space: spaces.Space, *, hidden: int = 64, n_critics: int = 1
    ) -> None:
        super().__init__(observation_space, action_space)
        self.n_critics = n_critics
        step_space = cast(spaces.Dict, observation_space)["step"]
        self.max_steps = float(cast(spaces.Discrete, step_space).n - 1)
        self.q_networks = th.nn.ModuleList([_PointNetQ(hidden) for _ in range(n_critics)])

    def point_inputs(self, obs: dict[str, th.Tensor], actions: th.Tensor) -> th.Tensor:
        """Each point's input, (B, P, 14)."""
        points = obs["points"].float()
        b, n = points.shape[:2]
        labels = obs["labels"].float().reshape(b, n, 1)
        gripper = obs["gripper"].float()[:, None, :]
        place = obs["place"].float()[:, None, :]
        progress = (obs["step"].float().reshape(b, 1, 1) / self.max_steps).expand(-1, n, -1)
        act = actions.float()[:, None, :].expand(-1, n, -1)
        return th.cat([points, labels, points - gripper, place - points, progress, act], dim=-1)

    def forward(self, obs: dict[str, th.Tensor], actions: th.Tensor) -> tuple[th.Tensor, ...]:
        x = self.point_inputs(obs, actions)
        return tuple(q(x)[:, :1] for q in self.q_networks)

    def q1_forward(self, obs: dict[str, th.Tensor], actions: th.Tensor) -> th.Tensor:
        return self.q_networks[0](self.point_inputs(obs, actions))[:, :1]


class PerPointCriticPolicy(MultiInputPolicy):
    """SB3's TD3/DDPG ``MultiInputPolicy`` (stock actor) with :class:`PerPointCritic`;
    ``critic_hidden`` sets its width."""

    def __init__(self, *args: Any, critic_hidden: int = 64, **kwargs: Any) -> None:
        self.critic_hidden = critic_hidden
        super().__init__(*args, **kwargs)

    def make_critic(self, features_extractor: Any = None) -> Any:
        n = int(self.critic_kwargs.get("n_critics", 1))  # type: ignore[call-overload]
        return PerPointCritic(self.observation_space, self.action_space, hidden=self.critic_hidden, n_critics=n).to(
            self.device
        )

    def _get_constructor_parameters(self) -> dict[str, Any]:
        data = super()._get_constructor_parameters()
        data["critic_hidden"] = self.critic_hidden
        return data
