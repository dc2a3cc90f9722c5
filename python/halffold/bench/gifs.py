"""A GIF of one fold per agent (``halffold bench --gif``): the fold is run again with frames drawn
(the simulator is deterministic, so it is the fold of the record)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from halffold.bench import records, suite
from halffold.bench.runner import AgentSpec, make, tasks

__all__ = ["write_gif", "write_gifs"]


def write_gif(out: str | Path, agent: AgentSpec, track: str, fold: dict[str, Any]) -> tuple[Path, float]:
    """Runs ``fold`` with ``agent``, writes ``OUT/gifs/<agent>.gif``; returns the path and the final IoU."""
    import gymnasium as gym

    from halffold.agents import rollout
    from halffold.render import FrameRecorder, save_gif

    env = gym.make("HalfFold-v0", **suite.env_kwargs(track, fold))
    try:
        recorder = FrameRecorder(env, f"{agent.label}  {track}/{fold['id']}")
        policy = make(agent, env, fold["agent_seed"])
        result = rollout(recorder, policy, seed=fold["reset_seed"], options=suite.reset_options(fold))
        fps = env.metadata.get("render_fps", 8)
    finally:
        env.close()
    path = Path(out) / "gifs" / f"{records.slug(agent.label)}.gif"
    path.parent.mkdir(parents=True, exist_ok=True)
    save_gif(str(path), recorder.frames + [recorder.frames[-1]] * 4, fps=fps)
    return path, result.final_iou


def write_gifs(out: str | Path, agents: list[AgentSpec], track: str, fold_id: str) -> dict[str, Path]:
    """One GIF per agent of ``fold_id`` on ``track``; label -> path."""
    (task,) = tasks(agents[:1], [track], [fold_id])  # an unknown fold id: SpecError naming the track's folds
    fold = task.fold
    return {agent.label: write_gif(out, agent, track, fold)[0] for agent in agents}
