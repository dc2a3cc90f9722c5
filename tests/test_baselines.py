"""Contract tests of halffold.baselines: Triangular, Random and the fixed shapes as agents."""

from __future__ import annotations

import numpy as np
import pytest

import halffold
from halffold.agents import Agent, rollout
from halffold.baselines import FixedShape, Random, Triangular, fixed_path, reference_grid


@pytest.fixture
def env() -> halffold.HalfFoldEnv:
    return halffold.HalfFoldEnv()


def test_triangular_steps_at_most_v_and_ends_at_the_place(env: halffold.HalfFoldEnv) -> None:
    agent = Triangular(env)
    assert isinstance(agent, Agent)
    r = rollout(env, agent, seed=0)
    assert (np.linalg.norm(r.actions, axis=-1) <= 1.0 + 1e-5).all()
    place = np.asarray(env.core.place)
    assert np.linalg.norm(r.grippers[-1] - place) <= 0.03 + 1e-6
    # The apex is at the xy midpoint of pick and place, 0.08 m up.
    path = fixed_path(env, {"kind": "triangular", "height": 0.08})
    apex = path[np.argmax(path[:, 2])]
    assert apex[2] == pytest.approx(0.08, abs=1e-6)
    assert np.linalg.norm(path[1:] - path[:-1], axis=-1).max() <= 0.03 + 1e-6


def test_random_is_seeded_and_constrained(env: halffold.HalfFoldEnv) -> None:
    a = rollout(env, Random(env, seed=4), seed=0)
    b = rollout(env, Random(env, seed=4), seed=0)
    c = rollout(env, Random(env, seed=5), seed=0)
    assert np.array_equal(a.actions, b.actions) and a.final_iou == b.final_iou
    assert not np.array_equal(a.actions, c.actions)
    d_pp = np.asarray(env.core.place) - a.grippers[0]
    d_pp[2] = 0.0
    first = a.actions[:12]
    assert np.allclose(np.linalg.norm(first, axis=-1), 1.0, atol=1e-5)
    assert (first @ d_pp >= 0).all()


def test_the_reference_grid_runs_as_fixed_shapes(env: halffold.HalfFoldEnv) -> None:
    grid = reference_grid()
    assert len(grid) == 71
    assert {s["kind"] for s in grid} == {"straight", "triangular", "linear", "trapezoid", "arc3d"}
    for shape in (grid[0], grid[-1], {"kind": "trapezoid", "height": 0.06, "alpha": 0.8}):
        r = rollout(env, FixedShape(env, shape=shape), seed=0)
        assert 0.0 <= r.final_iou <= 1.0
    r = rollout(env, FixedShape(env, "arc3d", height=0.05, alpha=0.9, offset=0.03), seed=0)
    assert r.final_iou > 0.0
    with pytest.raises(ValueError):
        FixedShape(env, "spiral", height=0.1)
