"""AdaFold's learned part: the point-cloud dynamics model, its training and its agents. The data
it learns from is :mod:`halffold.data`; its layers are :mod:`halffold.nn`.

- :mod:`halffold.learn.model`: the forward model f_θ and the adaptation module g_ψ, sizes
  ``small`` and ``paper``; safetensors checkpoints with a JSON config.
- :mod:`halffold.learn.train`: ``halffold train``.
- :mod:`halffold.learn.agents`: ``AdaFold``, ``AdaFold-OL`` and ``AdaFold-NL`` on
  :class:`halffold.agents.MppiAgent`; :mod:`halffold.learn.entries`: their registry entries.
- :mod:`halffold.learn.evaluate`: the model's accuracy on a dataset; :mod:`halffold.learn.ranking`:
  the ranking benchmark; :mod:`halffold.learn.probe`: what z holds.
- :mod:`halffold.learn.reader`: the cloth read from an episode's first frame (``train --cloth-reader``).

torch, h5py and safetensors are needed here (``pip install halffold[learn]``); the rest of the
package does not import this module.
"""

from __future__ import annotations

__all__ = ["model", "train", "agents", "entries", "evaluate", "ranking", "probe", "reader"]
