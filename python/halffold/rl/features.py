"""A PointNet++ features extractor for the SB3 policies of ``halffold rl train`` (``particles``
observations, ``MultiInputPolicy``).

Select it in a hyperparameter file or on the command line by name::

    "policy_kwargs": {"features_extractor_class": "pointnet", "features_extractor_kwargs": {"k": 8}}
    halffold rl train --algo ppo --hp policy_kwargs.features_extractor_class=pointnet

:func:`halffold.rl.hyperparams.sb3_kwargs` resolves the name (:data:`FEATURES_EXTRACTORS`), so
checkpoints keep the JSON form.

The encoder reuses :mod:`halffold.nn.pointnet`: each point's input is its label and its offsets
to the gripper and to the place target (in decimetres); one or more set abstractions (farthest
point sampling, nearest-first ball query, max over the ball) and a global abstraction give a
global feature, concatenated with the gripper, the place target and the step (one-hot, as SB3
preprocesses a ``Discrete`` observation) and mapped to ``features_dim`` by a linear layer and a
ReLU.

Every choice is deterministic. Farthest point sampling starts from the point farthest from the
centroid, ties to the lowest index, so the features are invariant to the order of the points only
where no distances tie (a jittered cloth, not the exact grid of a flat one).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import torch as th
from gymnasium import spaces
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor

from halffold.nn.pointnet import GlobalAbstraction, SetAbstraction

__all__ = ["PointNetFeatures", "FEATURES_EXTRACTORS"]

_KEYS = ("points", "labels", "gripper", "place", "step")
_POS_SCALE = 10.0  # metres -> decimetres: the cloth's coordinates become O(1)
_POINT_IN = 1 + 3 + 3  # label, point - gripper, place - point


class PointNetFeatures(BaseFeaturesExtractor):
    """PointNet++ features of the ``particles`` observation (a ``Dict`` of points (P, 3), labels
    (P,), gripper (3,), place (3,) and step ``Discrete(T)``).

    - ``centres``: centres of each set abstraction (the first samples the P points, each next one
      the previous centres); ``radii``: their ball radii in metres; ``k``: neighbours per ball;
    - ``sa_dims``: the MLP widths of each set abstraction; ``global_dims``: those of the global
      abstraction;
    - ``features_dim``: the output width.
    """

    def __init__(
        self,
        observation_space: spaces.Space,
        features_dim: int = 128,
        centres: Sequence[int] = (64,),
        radii: Sequence[float] = (0.05,),
        k: int = 16,
        sa_dims: Sequence[Sequence[int]] = ((32, 64),),
        global_dims: Sequence[int] = (64, 128),
    ) -> None:
        if not isinstance(observation_space, spaces.Dict) or any(key not in observation_space.spaces for key in _KEYS):
            raise ValueError(
                "the pointnet features extractor takes the particles observation (a Dict of "
                f"{', '.join(_KEYS)}; obs particles, MultiInputPolicy), got {observation_space}"
            )
        if not (len(centres) == len(radii) == len(sa_dims)) or not centres:
            raise ValueError(
                "pointnet: centres, radii and sa_dims give one entry per set abstraction, got "
                f"{len(centres)}, {len(radii)} and {len(sa_dims)}"
            )
        step_space = observation_space["step"]
        if not isinstance(step_space, spaces.Discrete):
            raise ValueError(f"pointnet: the step observation must be Discrete, got {step_space}")
        super().__init__(observation_space, int(features_dim))
        layers = []
        points_shape = observation_space["points"].shape
        assert points_shape is not None
        in_features, points = _POINT_IN, int(points_shape[0])
        for m, r, dims in zip(centres, radii, sa_dims):
            m = int(min(max(m, 1), points))
            sa = SetAbstraction(m / points, float(r), int(k), in_features, [int(d) for d in dims])
            layers.append(sa)
            in_features, points = sa.out_features, sa.num_centres(points)
        self.set_abstractions = th.nn.ModuleList(layers)
        self.glob = GlobalAbstraction(in_features, [int(d) for d in global_dims], scale=_POS_SCALE)
        self.num_steps = int(step_space.n)
        self.head = th.nn.Sequential(
            th.nn.Linear(self.glob.out_features + 3 + 3 + self.num_steps, int(features_dim)), th.nn.ReLU()
        )

    def point_inputs(self, obs: dict[str, th.Tensor]) -> th.Tensor:
        """Each point's input features, (B, P, 7): label, (point - gripper) and (place - point) in
        decimetres."""
        points = obs["points"].float()
        b, n = points.shape[:2]
        labels = obs["labels"].float().reshape(b, n, 1)
        gripper = obs["gripper"].float().reshape(b, 1, 3)
        place = obs["place"].float().reshape(b, 1, 3)
        return th.cat([labels, (points - gripper) * _POS_SCALE, (place - points) * _POS_SCALE], dim=-1)

    def forward(self, observations: dict[str, th.Tensor]) -> th.Tensor:
        pos = observations["points"].float()
        feat = self.point_inputs(observations)
        for sa in self.set_abstractions:
            pos, feat, _ = sa(pos, feat)
        g = self.glob(pos, feat)
        b = g.shape[0]
        step = observations["step"].float().reshape(b, -1)  # one-hot (SB3's preprocess_obs)
        gripper = observations["gripper"].float().reshape(b, 3) * _POS_SCALE
        place = observations["place"].float().reshape(b, 3) * _POS_SCALE
        return self.head(th.cat([g, gripper, place, step], dim=-1))


#: The features extractors that ``policy_kwargs.features_extractor_class`` can name.
FEATURES_EXTRACTORS: dict[str, Any] = {"pointnet": PointNetFeatures}
