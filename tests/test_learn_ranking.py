"""The ranking benchmark, horizon-long training windows, resumable training, and the planner's
t = 0 references read from the observation (never the simulator's particles in camera modes)."""

from __future__ import annotations

import dataclasses
import json
import re
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

torch = pytest.importorskip("torch")
pytest.importorskip("h5py")
pytest.importorskip("safetensors")

from conftest import TINY, tiny_model  # noqa: E402
from halffold.agents import t0_reference  # noqa: E402
from halffold.data.collect import collect  # noqa: E402
from halffold.data.schema import Trajectories  # noqa: E402
from halffold.data.windows import Windows  # noqa: E402
from halffold.learn import ranking  # noqa: E402
from halffold.learn.agents import AdaFold, load_model  # noqa: E402
from halffold.learn.model import load  # noqa: E402
from halffold.learn.train import Augment, TrainConfig, train  # noqa: E402

CLOTH = {"resolution": 9}


@pytest.fixture(scope="module")
def shipped_steps() -> tuple[list[ranking.Step], list[dict[str, float]]]:
    torch.set_num_threads(1)
    return ranking.record(load_model(None), ranking.FOLDS[:1], candidates=30, threads=1)


@pytest.fixture(scope="module")
def misspecified_steps() -> list[ranking.Step]:
    """A fold with few candidates, each also scored by three misspecified simulators (every one
    rolls out every candidate again: the costliest part of this file)."""
    torch.set_num_threads(1)
    simulators = {
        "truth": ranking.parse_simulator("cloth=training"),  # the first fold's own cloth
        "stiff": ranking.parse_simulator("elastic=100, bending=100"),
        "noisy": ranking.parse_simulator("noise=0.001"),
    }
    return ranking.record(load_model(None), ranking.FOLDS[:1], candidates=8, threads=1, simulators=simulators)[0]


def test_misspecified_simulators_score_the_same_candidates(misspecified_steps: list[ranking.Step]) -> None:
    steps = misspecified_steps
    assert ranking.FOLDS[0][1] == ranking.TRAINING_CLOTH
    for step in steps:
        # the training cloth's stiffness on the training cloth is the simulator itself, bit for bit
        assert np.array_equal(step.ceilings["truth"], step.sim_cost)
        assert step.ceiling_ends["truth"] == {"rmse_mm": 0.0, "iou_bias": 0.0}
        assert step.ceilings["stiff"].shape == step.sim_cost.shape
    later = [s for s in steps if s.t > 0]
    for name in ("stiff", "noisy"):
        assert any(not np.array_equal(s.ceilings[name], s.sim_cost) for s in later), name
        # the wrong simulator's end states lie off the true ones, by millimetres, not metres
        assert all(0.0 < s.ceiling_ends[name]["rmse_mm"] < 100.0 for s in later), name
        # wrong but not blind: each ranks the candidates well above chance
        rho = np.mean([ranking.step_metrics(s.ceilings[name], s)["spearman"] for s in later])
        assert 0.2 < rho < 1.0, (name, rho)
    summary = ranking.ceilings_of(steps)
    assert summary["truth"]["all"]["rmse_mm"] == 0.0 and summary["truth"]["all"]["spearman"] == pytest.approx(1.0)
    assert summary["stiff"]["t > 0"]["rmse_mm"] > 0.0
    table = ranking.markdown({"summary": {}, "folds": [], "ceilings": summary}, "x").split("\n")
    assert [line for line in table if line.startswith("| the simulator, stiff")][0].endswith("| end IoU bias |")


@pytest.mark.parametrize(
    ("spec", "says"),
    [
        ("cloth=cotton", "'cloth=cotton' is not key=value with key one of elastic, bending, noise, shift"),
        ("noise", "'noise' is not key=value"),
        ("noise=abc", "noise must be a number, got 'abc'"),
        ("elastic=inf", "elastic must be finite"),
        (" , ", "no setting"),
    ],
)
def test_a_bad_simulator_spec_is_named(spec: str, says: str) -> None:
    from halffold.exceptions import ConfigError

    with pytest.raises(ConfigError, match=says):
        ranking.parse_simulator(spec)


def test_an_out_of_range_misspecification_names_its_field() -> None:
    from halffold.exceptions import ConfigError

    for wrong, field in (({"elastic": -1.0}, "elastic"), ({"noise": 0.5}, "noise")):
        with pytest.raises(ConfigError, match=field):
            ranking.record(load_model(None), ranking.FOLDS[:1], candidates=4, threads=1, simulators={"x": wrong})


def test_the_metrics_reward_the_simulators_own_ranking(shipped_steps: tuple[list[ranking.Step], list]) -> None:
    step = shipped_steps[0][1]
    same = ranking.step_metrics(step.sim_cost, step)
    assert same["spearman"] == pytest.approx(1.0) and same["top10"] == 1.0
    assert same["regret"] == pytest.approx(step.sim_final_iou.max() - step.sim_final_iou[np.argmin(step.sim_cost)])
    reversed_ = ranking.step_metrics(-step.sim_cost, step)
    assert reversed_["spearman"] == pytest.approx(-1.0) and reversed_["top10"] == 0.0
    assert reversed_["regret"] > same["regret"]


def test_the_shipped_model_ranks_the_first_plan(shipped_steps: tuple[list[ranking.Step], list]) -> None:
    steps, folds = shipped_steps
    rows = ranking.rows_of(steps)
    summary = ranking.summarize(rows)
    assert [s.t for s in steps] == list(range(len(steps))) and summary["t = 0"]["steps"] == 1
    assert summary["t = 0"]["spearman"] > 0.4  # an untrained model ranks at chance (~0)
    assert 0.0 < summary["all"]["rmse_mm"] < 100.0 and summary["all"]["regret"] >= 0.0
    assert 0.5 < folds[0]["final_iou"] <= 1.0


def test_recorded_steps_rescore_as_they_were_scored(
    shipped_steps: tuple[list[ranking.Step], list], tmp_path: Path
) -> None:
    steps = shipped_steps[0][:3]
    back = ranking.load_steps(ranking.save_steps(steps, tmp_path / "steps.npz"))
    rescored = ranking.score(load_model(None), back)
    for s, r in zip(steps, rescored):
        assert r["spearman"] == pytest.approx(ranking.step_metrics(s.model_cost, s)["spearman"], abs=1e-6)
    unchanged = ranking.summarize(ranking.score(None, back))  # the cost's model-free part alone
    assert unchanged["all"]["steps"] == 3 and -1.0 <= unchanged["all"]["spearman"] <= 1.0
    table = ranking.markdown(ranking.rescore(load_model(None), tmp_path / "steps.npz"), "rescored")
    assert "nan" not in table and table.count("—") == 3  # saved steps keep no simulated end states: no RMSE


def test_the_ranking_metrics_come_with_intervals_over_the_folds(
    shipped_steps: tuple[list[ranking.Step], list],
) -> None:
    rows = ranking.rows_of(shipped_steps[0])
    two_folds = [{**r, "fold": "a" if i % 2 else "b"} for i, r in enumerate(rows)]
    for key in ranking.RANKING_KEYS:
        m = ranking.summarize(two_folds)["all"]
        assert m[f"{key}_low"] <= m[key] <= m[f"{key}_high"], key
        one = ranking.summarize(rows)["all"]  # one fold: nothing to resample, the interval is the mean
        assert one[f"{key}_low"] == pytest.approx(one[key]) == pytest.approx(one[f"{key}_high"])
    table = ranking.markdown({"summary": ranking.summarize(two_folds), "folds": []}, "x")
    assert re.search(r"\| all \| \d+ \| -?[\d.]+ \[-?[\d.]+, -?[\d.]+\] \|", table), table
    # a model against itself on the same steps differs by nothing; other steps are refused
    same = ranking.paired_difference(two_folds, two_folds, "top10", "all")
    assert (same["difference"], same["low"], same["high"]) == (0.0, 0.0, 0.0)
    worse = [{**r, "spearman": r["spearman"] - 0.5} for r in two_folds]
    d = ranking.paired_difference(worse, two_folds, "spearman", "all")
    assert d["difference"] == pytest.approx(-0.5) and d["low"] == pytest.approx(-0.5)
    with pytest.raises(ValueError, match="same steps"):
        ranking.paired_difference(two_folds[1:], two_folds, "top10")


def test_an_ensemble_rescores_on_its_members_mean_cost(shipped_steps: tuple[list[ranking.Step], list]) -> None:
    step = shipped_steps[0][1]
    a, b = load_model("small"), load_model("small-v2")
    upper = ranking.predict([a, b], step)
    assert upper.shape[0] == 2
    costs = [ranking.candidate_costs(ranking.predict(m, step), step) for m in (a, b)]
    np.testing.assert_allclose(ranking.candidate_costs(upper, step), (costs[0] + costs[1]) / 2, rtol=1e-6)
    # one model twice ranks exactly as the model alone
    assert ranking.score([a, a], [step]) == ranking.score(a, [step])


@pytest.fixture(scope="module")
def tiny_data(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    d = tmp_path_factory.mktemp("rank")
    collect(d / "train.h5", 6, seed=0, num_envs=3, cloth=CLOTH, progress=False)
    collect(d / "val.h5", 2, seed=1000, num_envs=2, cloth=CLOTH, progress=False)
    return {"train": d / "train.h5", "val": d / "val.h5", "dir": d}


def test_windows_to_the_end_mask_the_steps_past_it(tiny_data: dict[str, Path]) -> None:
    data = Trajectories.load(tiny_data["train"])
    w = Windows(data, horizon=18, history=3, to_end=True)
    assert len(w) == int(data.length.sum())  # every step of every trajectory starts a window
    last = np.flatnonzero(w.index[:, 0] == 0)[-1]  # trajectory 0's last step
    b = w.sample([last])
    assert b["mask"][0].tolist() == [1.0] + [0.0] * 17
    assert np.array_equal(b["target"][0, 0], b["target"][0, -1])  # past the end: the last frame
    assert not b["action"][0, 1:].any()


def test_validation_takes_batches_whose_windows_all_end_early(tiny_data: dict[str, Path]) -> None:
    from halffold.learn.train import evaluate_loss

    w = Windows(Trajectories.load(tiny_data["val"]), horizon=18, history=3, to_end=True)
    model = tiny_model(0, num_points=w.num_points)
    loss, steps = evaluate_loss(model, w, batch=2, device="cpu")  # the last batches roll out 1-2 steps
    assert np.isfinite(loss) and len(steps) == 18 and steps[0] > 0
    # each step's error is over the windows that reach it, however they are batched
    _, whole = evaluate_loss(model, w, batch=len(w), device="cpu")
    np.testing.assert_allclose(steps, whole, rtol=1e-4)


def _config(tiny_data: dict[str, Path], out: Path, epochs: int, **kw: object) -> TrainConfig:
    return TrainConfig(
        data=str(tiny_data["train"]),
        val_data=str(tiny_data["val"]),
        out=str(out),
        epochs=epochs,
        samples_per_epoch=32,
        batch=16,
        lr=3e-3,
        horizon=12,
        to_end=True,
        threads=1,
        progress=False,
        augment=Augment(noise=0.001),
        model={**TINY, "graph_refresh": 4},
        patience=100,
        **kw,  # type: ignore[arg-type]
    )


def test_a_resumed_run_ends_where_an_unbroken_one_does(tiny_data: dict[str, Path]) -> None:
    torch.set_num_threads(1)
    d = tiny_data["dir"]
    train(_config(tiny_data, d / "whole", 3))
    train(_config(tiny_data, d / "broken", 1))
    record = train(_config(tiny_data, d / "broken", 3, resume=True))
    assert [h["epoch"] for h in record["history"]] == [0, 1, 2]
    a, b = load(d / "whole" / "last.safetensors"), load(d / "broken" / "last.safetensors")
    assert a.config["graph_refresh"] == 4
    for (name, x), (_, y) in zip(a.state_dict().items(), b.state_dict().items()):
        assert torch.equal(x, y), name
    meta = json.loads((d / "broken" / "model.json").read_text())
    assert len(meta["history"]) == 3


def test_a_sitting_that_changes_settings_is_recorded(tiny_data: dict[str, Path]) -> None:
    torch.set_num_threads(1)
    out = tiny_data["dir"] / "lower-lr"
    train(_config(tiny_data, out, 1))
    record = train(dataclasses.replace(_config(tiny_data, out, 2, resume=True), lr=1e-3))
    assert record["sittings"] == [{"epoch": 1, "changed": {"epochs": [1, 2], "lr": [3e-3, 1e-3]}}]
    assert [h["lr"] for h in record["history"]] == [3e-3, 1e-3]  # the resumed epochs ran at the new lr
    assert json.loads((out / "model.json").read_text())["sittings"] == record["sittings"]
    # each sitting against the last one's settings; the limit on validation windows is a setting
    # like any other, the windows' count is beside it
    again = train(dataclasses.replace(_config(tiny_data, out, 3, resume=True), lr=1e-3, val_samples=8))
    assert again["sittings"][-1] == {"epoch": 2, "changed": {"epochs": [2, 3], "val_samples": [None, 8]}}
    assert again["train"]["val_windows"] > 8


def test_resume_without_a_run_says_so(tiny_data: dict[str, Path]) -> None:
    from halffold.nn.checkpoint import CheckpointError

    with pytest.raises(CheckpointError, match="nothing to resume"):
        train(_config(tiny_data, tiny_data["dir"] / "never", 1, resume=True))


class _NoSimulatorState:
    """An env core that refuses to hand out the simulator's particles."""

    @property
    def hull(self) -> object:
        raise AssertionError("a camera-mode agent read the simulator's hull")

    def bottom_reference(self) -> object:
        raise AssertionError("a camera-mode agent read the simulator's bottom particles")


def test_camera_agents_take_their_references_from_the_camera_cloud() -> None:
    env = gym.make("HalfFold-v0", obs_mode="camera")
    obs, info = env.reset(seed=3)
    bottom, hull = t0_reference(obs, info, _NoSimulatorState())
    valid = obs["valid"].astype(bool)
    assert np.array_equal(bottom, obs["points"][valid & (obs["labels"] == 0)])
    assert hull.shape[1] == 2 and len(hull) >= 3
    agent = AdaFold(env, seed=0, candidates=8, threads=1)
    agent.reset(obs, info)
    assert np.array_equal(agent.mppi.bottom, bottom)  # not the simulator's bottom half
    env.close()


def test_z_swap_and_probe_measure_what_z_holds(tiny_data: dict[str, Path]) -> None:
    from halffold.learn import probe
    from halffold.learn.model import AdaFoldModel, model_config

    torch.manual_seed(0)
    model = AdaFoldModel(model_config("small", **TINY)).eval()
    d = tiny_data["dir"]
    per_cloth = []
    for elastic in (25.0, 90.0):
        path = collect(d / f"swap-{elastic}.h5", 2, seed=77, cloth={**CLOTH, "elastic": elastic}, progress=False)
        per_cloth.append(Windows(Trajectories.load(path["path"]), 3, 3))
    swap = probe.z_swap(model, per_cloth)
    assert swap["own"] > 0 and swap["across_ratio"] == pytest.approx(swap["across"] / swap["own"])
    assert swap["across_minus_within"] == pytest.approx(swap["across_ratio"] - swap["within_ratio"])
    assert swap["episodes"] == 2  # the intervals resample the two episodes, each on both cloths
    for key in ("across_ratio", "within_ratio", "across_minus_within"):
        low, high = swap[f"{key}_interval"]
        assert low <= swap[key] + 1e-9 and swap[key] - 1e-9 <= high, key
    with pytest.raises(ValueError, match="no trajectory is long enough for windows of 40 steps"):
        probe.z_swap(model, [Windows(w.data, 40, 3) for w in per_cloth])
    other_seed = collect(d / "other.h5", 2, seed=78, cloth=CLOTH, progress=False)
    with pytest.raises(ValueError, match="collect them with one seed"):
        probe.z_swap(model, [per_cloth[0], Windows(Trajectories.load(other_seed["path"]), 3, 3)])
    rand = collect(d / "rand.h5", 8, seed=5, cloth=CLOTH, randomize=True, progress=False)
    result = probe.linear_probe(model, Windows(Trajectories.load(rand["path"]), 3, 3))
    assert result["cloths"] == 8 and result["r2_fit"] <= 1.0
    # the swap's cloths, joined, differ by the cloth alone: the model's share of what sets them apart
    joined = Windows(Trajectories.concat([w.data for w in per_cloth]), 3, 3)
    effect = probe.cloth_effect(model, joined)
    assert effect["groups"] == len(per_cloth[0]) and effect["effect"] > 0 and effect["error"] > 0
    assert effect["explained"] == pytest.approx(1.0 - effect["error"] / effect["effect"])
    assert effect["carried"] < 1.0  # carrying the start's offsets forward misses how the cloths move apart
    with pytest.raises(ValueError, match="collect --cloth-groups"):
        probe.cloth_effect(model, per_cloth[0])


def test_the_probe_report_runs_its_three_tests_on_fresh_data(capsys: pytest.CaptureFixture[str]) -> None:
    from halffold.learn import probe
    from halffold.learn.model import AdaFoldModel, model_config

    torch.manual_seed(0)
    model = AdaFoldModel(model_config("small", **TINY)).eval()
    result = probe.report(model, trajectories=2, probe_trajectories=6, horizon=2, progress=True)
    assert result["swap"]["episodes"] == 2 and result["probe"]["cloths"] == 6
    assert result["cloth_effect"]["groups"] > 0
    bar = capsys.readouterr().err
    assert "probe: 100%" in bar and "9/9" in bar and "cloth effect" in bar


def test_datasets_join_into_one(tiny_data: dict[str, Path]) -> None:
    a, b = Trajectories.load(tiny_data["train"]), Trajectories.load(tiny_data["val"])
    both = Trajectories.concat([a, b])
    assert len(both) == len(a) + len(b) and both.seed.tolist() == a.seed.tolist() + b.seed.tolist()
    last = len(a)  # the first trajectory of the second file
    frames = both.points[both.start[last] : both.start[last] + both.length[last] + 1]
    assert np.array_equal(frames, b.points[: b.length[0] + 1])


def test_a_shipped_model_is_named_by_its_name_and_is_not_the_papers_row() -> None:
    from halffold.bench import runner
    from halffold.learn.entries import CHECKPOINTS, checkpoint_path

    assert checkpoint_path("small-v2", "small") == CHECKPOINTS["small-v2"] and CHECKPOINTS["small-v2"].is_file()
    assert checkpoint_path(None, "small") == CHECKPOINTS["small"]
    v2 = runner.describe(runner.parse_agent("adafold,model=small-v2"))
    assert v2["paper"] is None and v2["name"] == "AdaFold (model=small-v2)"
    assert v2["checkpoint"]["path"] == "halffold/learn/checkpoints/small-v2.safetensors"
    assert runner.describe(runner.parse_agent("adafold"))["paper"] == "AdaFold"
    # an ensemble's record names every member and keeps each one's files
    both = runner.describe(runner.parse_agent("adafold,model=small-v2+small-v3"))
    assert both["paper"] is None and both["name"] == "AdaFold (model=small-v2+small-v3)"
    assert (
        both["checkpoint"]["path"]
        == "halffold/learn/checkpoints/small-v2.safetensors+halffold/learn/checkpoints/small-v3.safetensors"
    )
    assert [(f["member"], f["file"]) for f in both["checkpoint"]["files"]] == [
        (0, "small-v2.safetensors"),
        (0, "small-v2.json"),
        (1, "small-v3.safetensors"),
        (1, "small-v3.json"),
    ]
    assert load_model(str(CHECKPOINTS["small-v2"])).config["num_points"] == load_model(None).config["num_points"]


@pytest.mark.parametrize(
    ("config", "says"),
    [
        ("{covariance: 1}", "--config must be a JSON object"),
        ("[0.111]", "a JSON object of planner settings, got list"),
        ('{"candidates": 30}', "give candidates with its own option"),
        ('{"covariancee": 0.1}', r"unknown planner settings \['covariancee'\]; AdaFold's settings: beta, cell, "),
    ],
)
def test_a_bad_rank_config_is_named(config: str, says: str, capsys: pytest.CaptureFixture[str]) -> None:
    from halffold.cli import main

    assert main(["rank", "--folds", "1", "--config", config]) == 2
    assert re.search(says, capsys.readouterr().err)


def test_rank_plans_with_the_configs_settings(tmp_path: Path) -> None:
    from halffold.cli import main

    out, steps = tmp_path / "rank.json", tmp_path / "steps.npz"
    config = '{"horizon": 5, "covariance": 0.111}'
    argv = ["rank", "--folds", "1", "--candidates", "4", "--config", config, "--out", str(out), "--record", str(steps)]
    assert main(argv) == 0
    assert json.loads(out.read_text())["config"] == {"horizon": 5, "covariance": 0.111}
    assert {s.horizon for s in ranking.load_steps(steps)} <= set(range(1, 6))  # the default H is 12


def test_the_extra_folds_are_new_seeds_and_cloths() -> None:
    from halffold.exceptions import ConfigError

    extra, default = ranking.select_folds("extra"), ranking.select_folds(None)
    assert default == ranking.FOLDS and ranking.select_folds("all") == default + extra
    assert not {seed for *_, seed in extra} & {seed for *_, seed in default}
    unseen = [tuple(sorted(c.items())) for name, c, _ in default + extra if name.startswith("unseen")]
    assert len(set(unseen)) == len(unseen) == 6
    assert ranking.select_folds("2") == default[:2]
    for bad in ("0", "7", "every"):
        with pytest.raises(ConfigError, match="folds must be 1..6"):
            ranking.select_folds(bad)


def test_runs_on_disjoint_folds_merge_into_one(
    shipped_steps: tuple[list[ranking.Step], list], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from halffold.cli import main
    from halffold.exceptions import ConfigError

    rows = ranking.rows_of(shipped_steps[0])
    half = len(rows) // 2
    head = {"model": "small", "candidates": 30, "config": {}}
    a = {**head, "folds": [{"fold": "f1", "final_iou": 0.8}], "steps": [{**r, "fold": "f1"} for r in rows[:half]]}
    b = {**head, "folds": [{"fold": "f2", "final_iou": 0.7}], "steps": [{**r, "fold": "f2"} for r in rows[half:]]}
    merged = ranking.merge([a, b])
    assert merged["summary"] == ranking.summarize(a["steps"] + b["steps"]) and len(merged["folds"]) == 2
    for other, says in (
        ({**b, "config": {"covariance": 0.111}}, "result 1 has config"),
        (a, "repeats fold"),
        ({**b, "ceilings": {"x": {}}}, "ceilings"),
    ):
        with pytest.raises(ConfigError, match=says):
            ranking.merge([a, other])
    files = []
    for i, result in enumerate((a, b)):
        files.append(tmp_path / f"r{i}.json")
        files[-1].write_text(json.dumps(result))
    out = tmp_path / "merged.json"
    assert main(["rank", "--merge", *map(str, files), "--out", str(out)]) == 0
    assert "| t > 0 |" in capsys.readouterr().out and len(json.loads(out.read_text())["steps"]) == len(rows)
    (tmp_path / "bad.json").write_text("[1, 2]")
    for argv, says in (
        (["--merge", str(files[0]), "--model", "small-v2"], "--model set a run"),
        (["--merge", str(tmp_path / "bad.json")], "not a result of halffold rank --out"),
        (["--merge", str(tmp_path / "missing.json")], "missing.json: No such file"),
        (["--floor"], "--floor scores recorded steps"),
    ):
        assert main(["rank", *argv]) == 2, argv
        assert says in capsys.readouterr().err, argv
