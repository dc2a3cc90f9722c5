"""Networks shared by HalfFold's learned agents, in plain torch.

- :mod:`halffold.nn.pointnet`: PointNet++ (deterministic farthest point sampling, nearest-first
  ball query, set abstraction, feature propagation), used by AdaFold's model and by the RL
  extractor and DDPG-Critic's per-point critic;
- :mod:`halffold.nn.checkpoint`: the one way weights are saved and loaded, safetensors beside a
  JSON record, never a pickle.
"""

from __future__ import annotations

__all__ = ["pointnet", "checkpoint"]
