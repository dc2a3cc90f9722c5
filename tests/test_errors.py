"""The exception hierarchy: one root, ValueError/RuntimeError where Python users expect them."""

from __future__ import annotations

import json

import halffold
import numpy as np
import pytest
from conftest import SMALL
from halffold import _core, exceptions


def test_hierarchy() -> None:
    assert issubclass(halffold.ConfigError, (halffold.HalfFoldError, ValueError))
    assert issubclass(halffold.ConfigError, ValueError)
    assert issubclass(halffold.ActionError, ValueError)
    assert issubclass(halffold.SnapshotError, ValueError)
    assert issubclass(halffold.EpisodeOverError, RuntimeError)
    assert issubclass(halffold.InternalError, RuntimeError)
    for name in exceptions.__all__:
        assert issubclass(getattr(halffold, name), halffold.HalfFoldError)


def test_core_config_errors_carry_their_field() -> None:
    with pytest.raises(halffold.ConfigError) as excinfo:
        _core.Env('{"cloth": {"elastic": -3}}')
    assert excinfo.value.field == "cloth.elastic"
    assert "must be in" in excinfo.value.reason
    assert "cloth.elastic" in str(excinfo.value)


def test_core_parse_errors_are_config_errors() -> None:
    with pytest.raises(halffold.ConfigError, match="elastik"):
        _core.Env('{"cloth": {"elastik": 3}}')
    with pytest.raises(halffold.ConfigError, match="parse"):
        _core.Env("{not json")
    with pytest.raises(halffold.ConfigError, match="preset"):
        _core.preset("nope")


def test_core_action_errors() -> None:
    env = _core.Env(json.dumps({"config": halffold.HalfFoldEnv(**SMALL).config}))
    with pytest.raises(halffold.ActionError) as excinfo:
        env.step(np.array([np.nan, 0, 0], np.float32))
    assert excinfo.value.index == 0
    with pytest.raises(ValueError, match="shape"):
        env.step(np.zeros(4, np.float32))
    with pytest.raises(TypeError):
        env.step(np.zeros(3, np.float64))  # the core takes float32 only; the Python env converts


def test_episode_over_in_batch_without_autoreset() -> None:
    batch = _core.Batch(json.dumps({"config": halffold.HalfFoldEnv(max_steps=1, **SMALL).config}), 2)
    z = np.zeros((2, 3), np.float32)
    _, reward, terminated, _, _ = batch.step(z, False)
    assert terminated.all()
    with pytest.raises(halffold.EpisodeOverError, match="env 0") as excinfo:
        batch.step(z, False)
    assert excinfo.value.env == 0
    _, reward, terminated, _, was_reset = batch.step(z, True)
    assert was_reset.all() and not terminated.any() and not reward.any()


def test_a_panic_becomes_an_internal_error() -> None:
    with pytest.raises(halffold.InternalError, match="boom") as excinfo:
        _core._panic_for_tests("boom")
    assert isinstance(excinfo.value, RuntimeError)
    assert isinstance(excinfo.value, Exception)  # pyo3's PanicException is a BaseException only
