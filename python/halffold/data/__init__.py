"""HalfFold's datasets: one HDF5 schema and the code that writes and reads it.

- :mod:`halffold.data.schema`: the format, its version check and :class:`Trajectories`, the one reader;
- :mod:`halffold.data.collect`: ``halffold collect``, trajectories of the constrained random sampler
  on the native vector env (``--ray`` through :mod:`halffold.parallel`);
- :mod:`halffold.data.windows`: the (history, M future steps) samples AdaFold's model trains on.

h5py is needed (``pip install halffold[learn]``); numpy only otherwise, no torch.
"""

from __future__ import annotations

__all__ = ["schema", "collect", "windows"]
