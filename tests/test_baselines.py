"""Contract tests of halffold.baselines: Triangular, Random and the fixed shapes as agents."""

from __future__ import annotations

import halffold
import numpy as np
import pytest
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


def _follows(env: halffold.HalfFoldEnv, shape: dict, seed: int = 0) -> tuple:
    """Runs `shape` as an agent; checks that the gripper visits the shape's path point by point and
    that replaying the agent's actions through env.step gives the same fold. (rollout, path)"""
    env.reset(seed=seed)
    path = fixed_path(env, shape)  # read at t = 0; rollout() resets to the same start
    r = rollout(env, FixedShape(env, shape=shape), seed=seed)
    k = min(len(path), len(r.actions))
    assert k >= 2
    assert np.allclose(r.grippers[1 : k + 1], path[:k], atol=1e-5), shape
    # The episode ends at the place (within its 3 cm).
    assert np.linalg.norm(r.grippers[-1] - np.asarray(env.core.place)) <= 0.03 + 1e-6
    env.reset(seed=seed)
    for a in r.actions:
        *_, info = env.step(a)
    assert info["final_iou"] == r.final_iou
    return r, path


def test_the_reference_grid_runs_as_fixed_shapes(env: halffold.HalfFoldEnv) -> None:
    grid = reference_grid()
    assert len(grid) == 71
    assert {s["kind"] for s in grid} == {"straight", "triangular", "linear", "trapezoid", "arc3d"}
    for shape in (grid[0], grid[-1], {"kind": "trapezoid", "height": 0.06, "alpha": 0.8}):
        _follows(env, shape)
    with pytest.raises(ValueError):
        FixedShape(env, "spiral", height=0.1)


def test_fixed_shapes_reproduce_their_known_folds(env: halffold.HalfFoldEnv) -> None:
    """The shapes' known scores on the training cloth (docs/BENCHMARKS.md "Planning"): Straight drags
    the corner across (0.14), Triangular folds badly (0.38) and the best arc of the reference grid
    folds well (0.84 with jitter)."""
    straight, path = _follows(env, {"kind": "straight"})
    assert path[:, 2].max() <= straight.grippers[0, 2] + 1e-6  # never lifts
    triangular, path = _follows(env, {"kind": "triangular", "height": 0.08})
    assert path[:, 2].max() == pytest.approx(0.08, abs=1e-6)
    best = {"kind": "arc3d", "height": 0.08, "alpha": 0.7, "offset": 0.07}
    arc, path = _follows(env, best)
    assert path[:, 2].max() > 0.05
    assert straight.final_iou < 0.25
    assert 0.25 < triangular.final_iou < 0.55
    assert arc.final_iou > 0.75
    # The Triangular agent is this fixed shape.
    assert np.array_equal(rollout(env, Triangular(env), seed=0).actions, triangular.actions)
