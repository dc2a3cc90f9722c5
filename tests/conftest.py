"""Shared helpers of the Python test suite (small budgets: the whole run takes a few minutes)."""

from __future__ import annotations

from typing import Any

import halffold  # noqa: F401  (registers HalfFold-v0)
import numpy as np
import pytest

#: The settings of a tiny AdaFold model (a few hundred weights): tests train and plan with it in seconds.
TINY = {"sa1": [8, 8], "sa2": [8, 8], "global": [16], "fp3": [8], "fp2": [8], "fp1": [8], "head": [8]}
TINY.update({"rnn": 8, "z_mlp": 8, "z_dim": 4})


def tiny_model(seed: int = 0, num_points: int = 40, **settings: Any) -> Any:
    """A freshly initialised tiny ``AdaFoldModel`` (torch seeded with ``seed``) for clouds of ``num_points``."""
    import torch
    from halffold.learn.model import AdaFoldModel, model_config

    torch.manual_seed(seed)
    cfg = model_config("small", **{**TINY, **settings})
    cfg["num_points"] = num_points
    return AdaFoldModel(cfg)


@pytest.fixture(autouse=True, scope="session")
def _private_cache(tmp_path_factory: pytest.TempPathFactory) -> None:
    """Caches the tests write (the training graphs) go to a folder of this run, not the user's."""
    import os

    os.environ["HALFFOLD_CACHE"] = str(tmp_path_factory.mktemp("cache"))


#: A cheaper cloth for tests that do not need the default one.
SMALL: dict[str, Any] = {"cloth": {"resolution": 9}}


def toward_place(obs: Any, v: float = 0.03) -> np.ndarray:
    """An action (in [-1, 1] units) straight toward the place, capped at v."""
    d = np.asarray(obs["place"], np.float64) - np.asarray(obs["gripper"], np.float64)
    d[2] += 0.02
    return (d / max(v, float(np.linalg.norm(d)))).astype(np.float32)


def env_makers(**kwargs: Any) -> tuple[Any, Any]:
    """Makers of a single env and of a native vector env of 2 with ``kwargs`` (for checks that
    must hold for both)."""
    import gymnasium as gym

    return (
        lambda: gym.make("HalfFold-v0", **kwargs),
        lambda: gym.make_vec("HalfFold-v0", num_envs=2, vectorization_mode="vector_entry_point", **kwargs),
    )


def random_actions(seed: int, n: int, shape: tuple[int, ...] = (3,)) -> list[np.ndarray]:
    rng = np.random.default_rng(seed)
    return [rng.uniform(-1, 1, size=shape).astype(np.float32) for _ in range(n)]


def assert_same(a: Any, b: Any) -> None:
    """Bit-identical observations (dicts or arrays)."""
    if isinstance(a, dict):
        assert a.keys() == b.keys()
        for k in a:
            assert_same(a[k], b[k])
    else:
        a, b = np.asarray(a), np.asarray(b)
        assert a.shape == b.shape and a.dtype == b.dtype
        assert np.array_equal(
            a.view(np.uint8) if a.dtype.kind == "f" else a, b.view(np.uint8) if b.dtype.kind == "f" else b
        )


@pytest.fixture
def small_env() -> Any:
    env = halffold.HalfFoldEnv(**SMALL)
    yield env
    env.close()
