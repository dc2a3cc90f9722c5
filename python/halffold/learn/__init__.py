"""AdaFold's learned part: the dataset, the point-cloud dynamics model and its agents.

- :mod:`halffold.learn.dataset`: ``halffold collect``, trajectories of the constrained random
  sampler in an HDF5 file (schema in ``docs/DATA.md``), and the windows the model trains on.
- :mod:`halffold.learn.pointnet`: PointNet++ in plain torch (deterministic farthest point
  sampling, nearest-first ball query, set abstraction, feature propagation).
- :mod:`halffold.learn.model`: the forward model f_θ and the adaptation module g_ψ, sizes
  ``small`` and ``paper``; safetensors checkpoints with a JSON config.
- :mod:`halffold.learn.train`: ``halffold train``.
- :mod:`halffold.learn.agents`: ``AdaFold``, ``AdaFold-OL`` and ``AdaFold-NL`` on
  :class:`halffold.agents.MppiAgent`.

torch, h5py and safetensors are needed here (``pip install halffold[learn]``); the rest of the
package does not import this module.
"""

from __future__ import annotations

__all__ = ["dataset", "pointnet", "model", "train", "agents"]
