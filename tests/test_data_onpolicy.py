"""On-policy data: `halffold collect --policy` writes a registry agent's trajectories (with its
exploration noise) in the one schema the model trains on."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("h5py")

from halffold.data.collect import collect  # noqa: E402
from halffold.data.schema import Trajectories  # noqa: E402

CLOTH = {"resolution": 9}


def test_a_policys_trajectories_replay_and_carry_its_noise(tmp_path: Path) -> None:
    clean = collect(tmp_path / "clean.h5", 2, seed=5, cloth=CLOTH, policy="tuned-shape", progress=False)
    noisy = collect(tmp_path / "noisy.h5", 2, seed=5, cloth=CLOTH, policy="tuned-shape", noise=0.3, progress=False)
    a, b = Trajectories.load(clean["path"]), Trajectories.load(noisy["path"])
    assert a.seed.tolist() == [5, 6] and a.attrs["collect"].count('"policy": "tuned-shape"') == 1
    # the fixed shape repeats itself on the same cloth; the noise moves it off its path
    assert np.allclose(a.action[: a.length[0]], a.action[a.start[1] : a.start[1] + a.length[1]], atol=2e-3)
    k = int(min(a.length[0], b.length[0]))
    assert not np.allclose(a.action[:k], b.action[:k], atol=2e-3)
    # actions are the gripper's moves: the frames chain
    n = int(a.length[0])
    assert np.allclose(a.gripper[1 : n + 1], a.gripper[:n] + a.action[:n], atol=1e-5)
    again = collect(tmp_path / "again.h5", 2, seed=5, cloth=CLOTH, policy="tuned-shape", noise=0.3, progress=False)
    assert Path(again["path"]).read_bytes() == Path(noisy["path"]).read_bytes()


def test_an_unknown_policy_names_the_known_ones(tmp_path: Path) -> None:
    with pytest.raises(KeyError, match="tuned-shape"):
        collect(tmp_path / "x.h5", 1, policy="nonsense", progress=False)
    with pytest.raises(ValueError, match="noise"):
        collect(tmp_path / "x.h5", 1, policy="triangular", noise=float("nan"), progress=False)
