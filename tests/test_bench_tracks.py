"""The generalization track (poses, sizes, pants: each fold's geometry reaches the env) and the
summary of a run with ablations and a horizon sweep (hand-computed statistics, the plots)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
from halffold.bench import plots, records, runner, suite, summary


def test_generalization_folds_cover_poses_sizes_and_pants() -> None:
    folds = suite.folds("generalization")
    by_group: dict[str, list[dict[str, Any]]] = {}
    for f in folds:
        by_group.setdefault(f["group"], []).append(f)
    assert sorted(f["pose"]["rotation"] for f in by_group["pose"]) == [-45.0 + 10.0 * k for k in range(10)]
    sizes = {(f["env"]["cloth"]["width"], f["env"]["cloth"]["height"]) for f in by_group["size"]}
    assert sizes == {(0.20, 0.30), (0.17, 0.25), (0.28, 0.20)} and len(by_group["size"]) == 6
    assert len(by_group["pants"]) == 2 and all(len(f["env"]["cloth"]["polygon"]) == 7 for f in by_group["pants"])
    assert len(by_group["pants-leg"]) == 2 and all(
        len(f["env"]["cloth"]["polygon"]) == 5 for f in by_group["pants-leg"]
    )
    seeds = [f["reset_seed"] for f in folds] + [f["reset_seed"] for f in suite.folds("sim")]
    assert len(set(seeds)) == len(seeds)  # no fold replays another's jitter


def test_heldout_track_is_table1_shaped_on_folds_no_other_track_has() -> None:
    held, sim = suite.folds("heldout"), suite.folds("sim")
    assert suite.track("heldout")["env"] == suite.track("sim")["env"]
    assert "heldout" in suite.TABLE1_TRACKS and runner.PRESETS["heldout"]["tracks"] == ["heldout"]
    training = [f for f in held if f["group"] == "training"]
    random_ = [f for f in held if f["group"] == "random"]
    assert len(training) == 20 and all(f["cloth"] == suite.TRAINING_CLOTH for f in training)
    cloths = {f["cloth_id"]: tuple(f["cloth"].values()) for f in random_}
    assert len(random_) == 20 and len(set(cloths.values())) == 10
    assert all(20.0 <= v <= 100.0 for c in cloths.values() for v in c)
    assert not set(cloths.values()) & {tuple(f["cloth"].values()) for f in sim}  # other cloths
    # no fold replays the jitter of another track's, nor of the ranking benchmark's folds
    from halffold.learn.ranking import FOLDS as RANKING_FOLDS

    others = {f["reset_seed"] for t in ("sim", "generalization") for f in suite.folds(t)}
    others |= {seed for _, _, seed in RANKING_FOLDS}
    seeds = [f["reset_seed"] for f in held]
    assert len(set(seeds)) == 40 and not set(seeds) & others
    assert not {f["id"] for f in held} & {f["id"] for f in sim}  # a record names its fold unambiguously


@pytest.mark.parametrize("fold_id", ["pose-00", "size-28x20-0", "pants-0", "pants-leg-1", "pants-prefolded-0"])
def test_a_folds_geometry_and_pose_reach_the_env(fold_id: str) -> None:
    (fold,) = suite.folds("generalization", [fold_id])
    env = gym.make("HalfFold-v0", **suite.env_kwargs("generalization", fold))
    _, info = env.reset(seed=fold["reset_seed"], options=suite.reset_options(fold))
    cloth = info["cloth"]
    geometry = fold.get("env", {}).get("cloth", {})
    if "width" in geometry:
        assert cloth["width"] == pytest.approx(geometry["width"]) and cloth["height"] == pytest.approx(
            geometry["height"]
        )
    if "polygon" in geometry:
        assert np.allclose(cloth["polygon"], geometry["polygon"])
    # The grasped corner (-1, 1) of the cloth's extent, turned by the fold's rotation (± the jitter
    # and the lattice's spacing).
    if "polygon" in geometry:
        xy = np.asarray(geometry["polygon"])
        half = (xy.max(axis=0) - xy.min(axis=0)) / 2
    else:
        half = np.array([geometry.get("width", 0.2), geometry.get("height", 0.2)]) / 2
    a = np.radians(fold["pose"]["rotation"])
    corner = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]]) @ (half * [-1.0, 1.0])
    assert np.linalg.norm(np.asarray(info["gripper"])[:2] - corner) < 0.015, (info["gripper"], corner)
    record = runner.run_fold(runner.Task(runner.parse_agent("triangular"), "generalization", fold))
    assert record["group"] == fold["group"] and record["env"] == suite.env_kwargs("generalization", fold)
    assert 0.0 < record["final_iou"] <= 1.0


def _record(agent: str, entry: str, config: dict[str, Any], fold: str, group: str, iou: float) -> dict[str, Any]:
    return {
        "schema": records.SCHEMA,
        "agent": agent,
        "entry": entry,
        "agent_config": config,
        "track": "sim",
        "fold": fold,
        "group": group,
        "cloth_id": "training" if group == "training" else f"c-{fold}",
        "final_iou": iou,
        "success": iou >= 0.8,
        "steps": 10,
        "planning_s_per_step": 0.1,
        "wall_s": 1.0,
    }


def test_ablation_and_horizon_summary_match_a_hand_computation(tmp_path: Path) -> None:
    ious = {1: [0.2, 0.4], 6: [0.5, 0.7], 12: [0.8, 0.6]}
    for h, values in ious.items():
        config = {"candidates": 30} if h == 12 else {"candidates": 30, "horizon": h}
        label = "adafold,candidates=30" + ("" if h == 12 else f",horizon={h}")
        for k, (iou, group) in enumerate(zip(values, ["training", "random"])):
            records.write(tmp_path, _record(label, "adafold", config, f"f{k}", group, iou))
    records.write(tmp_path, _record("adafold,candidates=30,beta=0", "adafold", {"beta": 0}, "f0", "training", 0.3))
    (tmp_path / "bench.json").write_text(json.dumps({"preset": "ablations", "agents": []}))
    recs = list(records.iter_records(tmp_path))
    families = plots.horizon_families(recs)
    assert list(families.values()) == [
        {1: "adafold,candidates=30,horizon=1", 6: "adafold,candidates=30,horizon=6", 12: "adafold,candidates=30"}
    ]
    paths = summary.write_summary(tmp_path, plot=False)
    md = paths["md"].read_text()
    for h, values in ious.items():
        mean, std = np.mean(values), np.std(values, ddof=1)
        assert f"{mean:.3f} ± {std:.3f}" in md, (h, md)
    assert "## Ablations" in md and "| adafold,candidates=30,beta=0 | 0.300 ± 0.000" in md
    assert "| H = 1 | H = 6 | H = 12 |" in md
    pytest.importorskip("matplotlib")
    paths = summary.write_summary(tmp_path)
    assert paths["horizon"].stat().st_size > 1000 and paths["ablations"].stat().st_size > 1000
