"""``halffold bench --preset perception``: the perception tracks, the IoU estimate's error in the
records, the perception table of the summary."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
from halffold.agents.registry import resolve
from halffold.bench import records, runner, suite, summary
from halffold.cli import main
from halffold.config import default_perception

TWO_FOLDS = ["train-00", "cloth-00-0"]
TRACKS = ["camera-front", "camera-nolabel"]


def test_perception_tracks() -> None:
    published = suite.load_suite()["tracks"]
    cameras = default_perception()["cameras"]
    assert set(suite.PERCEPTION_TRACKS) <= set(published) and set(suite.TRACKS) == set(published)
    assert sorted(suite.PERCEPTION_TRACKS.values()) == sorted(
        (rep, setup) for rep in ("labels", "none") for setup in ("front", "back", "both")
    )
    for name, (rep, setup) in suite.PERCEPTION_TRACKS.items():
        env = published[name]["env"]
        assert published[name]["folds"] == published["sim"]["folds"]
        assert env["obs_mode"] == {"labels": "camera", "none": "camera_nolabel"}[rep]
        picked = {"front": [cameras[0]], "back": [cameras[1]]}.get(setup)
        assert env.get("perception", {}).get("cameras") == picked  # Both: the default pair
    assert suite.PERCEPTION_TRACKS["camera"] == ("labels", "both")
    assert runner.PRESETS["perception"]["tracks"] == list(suite.PERCEPTION_TRACKS)


def _by_hand(track: str, fold: dict, agent: str) -> list[float]:
    """estimated − true IoU at the reset and after every step of the fold, stepped here."""
    env = gym.make("HalfFold-v0", **suite.env_kwargs(track, fold))
    policy = resolve(agent).factory(env, fold["agent_seed"])
    obs, info = env.reset(seed=fold["reset_seed"], options=suite.reset_options(fold))
    policy.reset(obs, info)
    errors = [info["estimated_iou"] - info["iou"]]
    done = False
    while not done:
        obs, _, done, _, info = env.step(np.asarray(policy.act(obs, info), np.float32))
        errors.append(info["estimated_iou"] - info.get("final_iou", info["iou"]))
    env.close()
    return errors


def test_records_and_table(tmp_path: Path) -> None:
    out = tmp_path / "bench"
    argv = ["bench", "--out", str(out), "--agents", "triangular", "random", "--track", *TRACKS]
    assert main([*argv, "--folds", *TWO_FOLDS, "--quiet", "--no-plot"]) == 0
    recs = list(records.iter_records(out))
    assert len(recs) == 8 and all(r["schema"] == records.SCHEMA == 2 for r in recs)
    for r in recs:
        (fold,) = suite.folds(r["track"], [r["fold"]])
        errors = np.array(_by_hand(r["track"], fold, r["agent"]))
        p = r["perception"]
        assert (p["representation"], p["cameras"]) == suite.PERCEPTION_TRACKS[r["track"]]
        assert p["observations"] == len(errors) == r["steps"] + 1
        assert p["mae"] == pytest.approx(np.abs(errors).mean(), abs=1e-9)
        assert p["signed_error"] == pytest.approx(errors.mean(), abs=1e-9)
        assert p["final_error"] == pytest.approx(errors[-1], abs=1e-9)
        assert p["final_abs_error"] == pytest.approx(abs(errors[-1]), abs=1e-9)

    # The table: pooled over every observation of a track (every-step) and over folds (final).
    cells = {c["track"]: c for c in summary.perception_cells(out)}
    assert set(cells) == set(TRACKS)
    for track, cell in cells.items():
        mine = [r["perception"] for r in recs if r["track"] == track]
        n = sum(p["observations"] for p in mine)
        mae = sum(p["mae"] * p["observations"] for p in mine) / n
        final = np.mean([p["final_abs_error"] for p in mine])
        assert cell["observations"] == n and cell["folds"] == 2 and cell["agents"] == ["random", "triangular"]
        assert cell["perception_mae"] == pytest.approx(mae) and cell["perception_final_mae"] == pytest.approx(final)
    md = (out / "summary.md").read_text()
    front, none_both = cells["camera-front"], cells["camera-nolabel"]
    assert f"| No semantics (fold-line split) | — | — | {none_both['perception_mae']:.3f} |" in md
    assert f"| AdaFold labels | {front['perception_mae']:.3f} | — | — |" in md
    assert f"| AdaFold labels | {front['perception_final_mae']:.3f} | — | — |" in md
    assert "| paper: No Semantic | 0.39 | 0.15 | 0.21 |" in md and "| paper: AdaFold | 0.09 | 0.09 | 0.04 |" in md
    assert "## Track `camera-front`" in md  # the final-IoU table stays
    with (out / "summary.csv").open() as f:
        rows = list(csv.DictReader(f))
    pooled = {r["track"]: r for r in rows if r["agent"] == "all"}
    assert set(pooled) == set(TRACKS) and len(rows) == 8 + 2
    for track, cell in cells.items():
        assert float(pooled[track]["perception_mae"]) == pytest.approx(cell["perception_mae"])
        assert float(pooled[track]["perception_final_mae"]) == pytest.approx(cell["perception_final_mae"])
        assert pooled[track]["cameras"] == cell["cameras"] and pooled[track]["n"] == "4"
    assert float(pooled["camera-nolabel"]["paper_perception_mae"]) == 0.21


def test_old_records_and_particle_tracks(tmp_path: Path) -> None:
    (task,) = runner.tasks([runner.parse_agent("triangular")], ["sim"], ["train-00"])
    record = runner.run_fold(task)
    assert "perception" not in record
    # A record of schema 1 (before ``perception``) is still read and summarised.
    record["schema"] = 1
    path = records.write(tmp_path, record)
    assert records.read(path)["schema"] == 1
    summary.write_summary(tmp_path, plot=False)
    assert "Perception" not in (tmp_path / "summary.md").read_text()
    assert "perception_mae" not in (tmp_path / "summary.csv").read_text()
    path.write_text(json.dumps(dict(record, schema=99)))
    with pytest.raises(ValueError, match="schema 99"):
        records.read(path)
