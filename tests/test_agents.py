"""Smoke and contract tests of halffold.agents: the MPPI ask/tell planner from Python, the
batched cost, the oracle agent and the rollout helper (small N so the suite stays fast)."""

from __future__ import annotations

import halffold
import numpy as np
import pytest
from halffold import _core
from halffold.agents import (
    MPPI_DEFAULTS,
    Agent,
    MppiAgent,
    OracleAgent,
    batch_cost,
    core_env,
    mppi_config,
    mppi_weights,
    rollout,
)
from halffold.baselines import Triangular

V = 0.03


@pytest.fixture
def env() -> halffold.HalfFoldEnv:
    return halffold.HalfFoldEnv()


def test_defaults_are_the_papers() -> None:
    d = MPPI_DEFAULTS
    assert (d["candidates"], d["horizon"], d["planned_steps"]) == (100, 12, 12)
    assert d["temperature"] == pytest.approx(0.01)
    assert d["covariance"] == pytest.approx(0.01)
    assert (d["cost"]["w1"], d["cost"]["w2"], d["cost"]["beta"]) == pytest.approx((1.0, 0.03, 0.5))
    assert mppi_config(candidates=8, w2=0.3)["cost"]["w2"] == pytest.approx(0.3)
    with pytest.raises(TypeError):
        mppi_config(candidatez=8)


def test_ask_samples_constrained_candidates_that_reach_the_place(env: halffold.HalfFoldEnv) -> None:
    obs, info = env.reset(seed=0)
    planner = _core.Mppi.from_env(core_env(env), config_json=None, seed=1)
    actions, paths, lengths, horizon = planner.ask(np.asarray(info["gripper"], np.float32))
    n, length, _ = actions.shape
    assert n == 100 and horizon == 12 and paths.shape == actions.shape and lengths.shape == (n,)
    d_pp = np.asarray(info["place"]) - np.asarray(info["gripper"])
    d_pp[2] = 0.0
    sampled = actions[:, :horizon]
    assert np.allclose(np.linalg.norm(sampled, axis=-1), V, atol=1e-6)
    assert (sampled @ d_pp >= 0).all()
    aim = np.array([*info["place"][:2], 0.01])
    ends = paths[np.arange(n), lengths - 1]
    assert (np.linalg.norm(ends - aim, axis=-1) <= 0.024 + 1e-6).all()
    a = planner.tell(np.linspace(0.0, 1.0, n, dtype=np.float32))
    assert np.linalg.norm(a) == pytest.approx(V, abs=1e-6)
    assert planner.weights.sum() == pytest.approx(1.0, abs=1e-5)
    # Warm start: the mean is the un-executed tail of the updated plan.
    assert np.allclose(planner.mean, planner.plan[1:])
    assert planner.step_index == 1 and planner.horizon == 11
    with pytest.raises(RuntimeError):
        planner.tell(np.zeros(n, np.float32))


def test_same_seed_same_plan(env: halffold.HalfFoldEnv) -> None:
    obs, info = env.reset(seed=0)
    g = np.asarray(info["gripper"], np.float32)

    def plan(seed: int) -> np.ndarray:
        p = _core.Mppi.from_env(core_env(env), seed=seed)
        actions, *_ = p.ask(g)
        p.tell(actions[:, 0, 0].astype(np.float32))
        return np.asarray(p.plan)

    assert np.array_equal(plan(3), plan(3))
    assert not np.array_equal(plan(3), plan(4))


def test_weights_sum_to_one_and_survive_huge_costs() -> None:
    w = mppi_weights(np.array([1e6, 0.0, 1e6, 1e6 + 1], np.float32), 0.01)
    assert w.sum() == pytest.approx(1.0) and np.isfinite(w).all()
    assert w[1] == pytest.approx(1.0)
    w = mppi_weights(np.array([0.0, 0.01], np.float32), 0.01)
    assert w[1] / w[0] == pytest.approx(np.exp(-1.0), rel=1e-5)


def test_batch_cost_rewards_alignment_and_counts_hull_exits(env: halffold.HalfFoldEnv) -> None:
    env.reset(seed=0)
    core = core_env(env)
    labels = core.labels()
    bottom = np.asarray(core.bottom_reference(), np.float32)
    upper0 = np.asarray(core.positions(), np.float32)[labels == 1]
    mirrored = upper0 * np.array([1.0, -1.0, 1.0], np.float32)
    hull = np.asarray(core.hull, np.float32)
    n, length = 2, 3
    upper = np.stack([np.stack([upper0] * length), np.stack([mirrored] * length)])
    paths = np.zeros((n, length, 3), np.float32)
    paths[0, 1] = [0.5, 0.0, 0.05]  # outside the hull once
    costs = batch_cost(upper, paths, np.array([3, 3]), 3, bottom, hull)
    assert costs[1] < costs[0]
    # A mirror scores about 0.9 at each of the 3 steps: J = -(0.25 + 0.5 + 1) x IoU.
    assert -1.75 <= costs[1] < -1.4
    no_hull = batch_cost(upper, paths, np.array([3, 3]), 3, bottom, hull, w2=0.0)
    assert costs[0] - no_hull[0] == pytest.approx(0.03, abs=1e-6)


def test_rollout_and_protocol(env: halffold.HalfFoldEnv) -> None:
    agent = Triangular(env)
    assert isinstance(agent, Agent)
    r = rollout(env, agent, seed=0)
    assert 0.0 < r.final_iou <= 1.0
    assert r.grippers.shape == (len(r.actions) + 1, 3)
    assert (np.linalg.norm(r.actions, axis=-1) <= 1.0 + 1e-5).all()
    assert r.final_iou == rollout(env, agent, seed=0).final_iou


def test_oracle_agent_folds_reproducibly(env: halffold.HalfFoldEnv) -> None:
    settings = dict(candidates=4, horizon=3, planned_steps=3)
    a = rollout(env, OracleAgent(env, seed=5, **settings), seed=1)
    b = rollout(env, OracleAgent(env, seed=5, **settings), seed=1)
    assert a.final_iou == b.final_iou and np.array_equal(a.actions, b.actions)
    assert np.allclose(np.linalg.norm(a.actions[:3], axis=-1), 1.0, atol=1e-5)
    assert not np.array_equal(a.actions, rollout(env, OracleAgent(env, seed=6, **settings), seed=1).actions)


def _drive(env: halffold.HalfFoldEnv, agent: Agent, detour: np.ndarray, steps: int) -> list[np.ndarray]:
    """The agent's first `steps` actions when its first action is replaced by `detour`."""
    obs, info = env.reset(seed=1)
    agent.reset(obs, info)
    taken = []
    for t in range(steps):
        a = agent.act(obs, info)
        taken.append(a)
        obs, _, terminated, _, info = env.step(detour if t == 0 else a)
        assert not terminated
    return taken


def test_open_loop_oracle_executes_its_t0_plan(env: halffold.HalfFoldEnv) -> None:
    settings = dict(candidates=4, horizon=3, planned_steps=3, seed=5)
    ol = rollout(env, OracleAgent(env, open_loop=True, **settings), seed=1)
    closed = rollout(env, OracleAgent(env, **settings), seed=1)
    # t = 0 is the same ask/tell with the same stream in both modes.
    assert np.array_equal(ol.actions[0], closed.actions[0])
    assert np.allclose(np.linalg.norm(ol.actions[:3], axis=-1), 1.0, atol=1e-5)
    # Actions 1 and 2 were fixed at t = 0: a detour at t = 0 does not change them, while the
    # re-planning oracle answers the detour (so this check tells the two modes apart).
    detour = np.array([0.0, 0.0, 1.0], np.float32)
    assert not np.array_equal(ol.actions[0], detour)
    moved = _drive(env, OracleAgent(env, open_loop=True, **settings), detour, 3)
    assert np.array_equal(np.asarray(moved), ol.actions[:3])
    replanned = _drive(env, OracleAgent(env, **settings), detour, 3)
    assert np.array_equal(replanned[0], ol.actions[0]) and not np.array_equal(replanned[1], ol.actions[1])
    # After the plan: straight steps of at most v toward the place (at the lowest gripper height).
    place = np.asarray(env.core.place, np.float64)
    aim = np.array([place[0], place[1], max(place[2], env.config["task"]["min_gripper_z"])])
    assert len(ol.actions) > 3
    for k in range(3, len(ol.actions)):
        d = aim - ol.grippers[k]
        expected = d * min(1.0, V / np.linalg.norm(d))
        assert np.allclose(ol.actions[k] * V, expected, atol=1e-6)


class _Recorder:
    """Wraps an MppiAgent and records the planner's plan after each action."""

    def __init__(self, agent: MppiAgent) -> None:
        self.agent = agent
        self.plans: list[np.ndarray] = []

    def reset(self, obs, info) -> None:  # type: ignore[no-untyped-def]
        self.agent.reset(obs, info)
        self.plans = []

    def act(self, obs, info) -> np.ndarray:  # type: ignore[no-untyped-def]
        a = self.agent.act(obs, info)
        self.plans.append(np.array(self.agent.planner.plan))
        return a


def _crude_model(calls: list):  # type: ignore[no-untyped-def]
    def model(obs, info, actions, paths):  # type: ignore[no-untyped-def]
        # A crude model: the upper half translates with the gripper.
        labels = np.asarray(obs["labels"]) == 1
        upper = np.asarray(obs["points"], np.float32)[labels]
        shift = paths - np.asarray(info["gripper"], np.float32)
        calls.append(actions.shape)
        return upper[None, None] + shift[:, :, None, :]

    return model


def test_mppi_agent_with_a_python_model(env: halffold.HalfFoldEnv) -> None:
    calls: list = []
    agent = _Recorder(MppiAgent(env, _crude_model(calls), seed=0, candidates=8, horizon=4, planned_steps=4))
    r = rollout(env, agent, seed=2)
    assert len(calls) == 4 and all(c[0] == 8 for c in calls)
    # Closed loop: each of the 4 planned actions is the first action of that step's updated plan,
    # the plan shrinks with the horizon, and the planner is not just replaying its first plan.
    for t in range(4):
        assert agent.plans[t].shape == (4 - t, 3)
        assert np.allclose(r.actions[t] * V, agent.plans[t][0], atol=1e-7)
    assert not np.allclose(agent.plans[1], agent.plans[0][1:], atol=1e-7)
    # With this model the planner still folds: the gripper ends at the place (within 3 cm).
    assert np.linalg.norm(r.grippers[-1] - np.asarray(env.core.place)) <= 0.03 + 1e-6


def test_open_loop_mppi_agent_executes_its_t0_plan(env: halffold.HalfFoldEnv) -> None:
    calls: list = []
    agent = _Recorder(
        MppiAgent(env, _crude_model(calls), seed=0, candidates=8, horizon=4, planned_steps=4, open_loop=True)
    )
    r = rollout(env, agent, seed=2)
    assert len(calls) == 1  # one ask/tell, at t = 0
    plan = agent.plans[0]
    assert plan.shape == (4, 3) and np.allclose(np.linalg.norm(plan, axis=-1), V, atol=1e-6)
    assert np.allclose(r.actions[:4] * V, plan, atol=1e-7)
    # The same planner closed-loop re-plans from step 1 on, and departs from the t = 0 plan.
    closed = rollout(env, MppiAgent(env, _crude_model([]), seed=0, candidates=8, horizon=4, planned_steps=4), seed=2)
    assert np.array_equal(closed.actions[0], r.actions[0])
    assert not np.allclose(closed.actions[1:4], r.actions[1:4], atol=1e-6)


@pytest.mark.parametrize(
    ("settings", "field", "reason"),
    [
        ({"candidates": -3}, "candidates", "must be an integer >= 1, got -3"),
        ({"candidates": 0}, "candidates", "must be an integer >= 1, got 0"),
        ({"horizon": 2.5}, "horizon", "must be an integer >= 1, got 2.5"),
        ({"planned_steps": 1001}, "planned_steps", "must be an integer in [0, 1000], got 1001"),
        ({"temperature": -1.0}, "temperature", "must be finite and > 0, got -1"),
        ({"init": "nope"}, "init", "unknown variant"),
        ({"w1": "heavy"}, "cost.w1", "invalid type"),
    ],
)
def test_mppi_settings_errors_name_the_field_and_its_range(
    env: halffold.HalfFoldEnv, settings: dict, field: str, reason: str
) -> None:
    env.reset(seed=0)
    for make in (lambda: OracleAgent(env, **settings), lambda: MppiAgent(env, _crude_model([]), **settings)):
        with pytest.raises(halffold.ConfigError) as excinfo:
            make()
        assert excinfo.value.field == field
        assert reason in str(excinfo.value.reason) and field in str(excinfo.value)


def test_a_random_agent_acts_on_an_env_of_a_batch(env: halffold.HalfFoldEnv) -> None:
    """The Random baseline on env 1 of a native batch, episode k of its seed: the same moves, in
    metres, as a fresh agent's k-th episode on a single env reset alike."""
    batch = _core.Batch(f'{{"config": {env.core.config_json}}}', 2)
    batch.reset([None, 3])
    agent = _core.Agent.random(batch, 7, 12, episode=1)
    agent.reset(batch, 1)
    moves = [agent.act(batch, 1, metres=True) for _ in range(3)]
    single = _core.Agent.random(env.core, 7, 12)
    for _ in range(2):  # episodes 0 and 1
        env.reset(seed=3)
        single.reset(env.core)
    expected = [single.act(env.core, metres=True) for _ in range(3)]
    assert all(np.array_equal(a, b) for a, b in zip(moves, expected))
    assert np.allclose(np.linalg.norm(moves, axis=-1), V, atol=1e-6)
    with pytest.raises(halffold.ConfigError, match="index"):
        agent.act(env.core, 0)
