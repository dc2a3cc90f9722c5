"""Runs agents x folds of the frozen suite, one record per fold, resumable, on one or more cores.

An agent is given as a spec string ``NAME[,key=value,...]``: ``NAME`` is a registered agent
(:mod:`halffold.agents.registry`) and the settings go to its factory (values are read as JSON
where they parse, e.g. ``oracle,candidates=10``). The spec string is the agent's label in the
records, so two settings of one agent never mix.
"""

from __future__ import annotations

import json
import time
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from halffold import parallel
from halffold.agents.registry import AgentUnavailable, resolve
from halffold.bench import records, suite
from halffold.bench.perception import episode_errors
from halffold.protocol import EnvTap
from halffold.stats import SUCCESS_IOU

__all__ = ["AgentSpec", "parse_agent", "Task", "tasks", "pending", "run_fold", "run", "PRESETS"]

#: The quick preset's folds: 6 of the training cloth and one of each of 6 random cloths.
QUICK_FOLDS = [f"train-{i:02d}" for i in range(6)] + [f"cloth-{k:02d}-0" for k in range(6)]
#: AdaFold and the oracle as the quick preset runs them (the paper: N = 100).
_ADAFOLD, _ORACLE = "adafold,candidates=30", "oracle,candidates=10"

#: ``halffold bench --preset``: tracks, fold ids (None: all), agent specs, and the plots of its
#: summary (``table1``: the bars of every track; ``horizon``: final IoU against H; ``ablations``).
PRESETS: dict[str, dict[str, Any]] = {
    # A few minutes on 2 cores (docs/BENCHMARKS.md); the oracle with 10 candidates, the learned
    # agents with 30.
    "quick": {
        "tracks": ["sim"],
        "folds": QUICK_FOLDS,
        "agents": [
            "random",
            "triangular",
            "tuned-shape",
            _ORACLE,
            _ADAFOLD,
            "adafold-ol,candidates=30",
            "adafold-nl,candidates=30",
            "ddpg-critic",
        ],
    },
    # The paper's protocol: every fold of the sim track; the learned agents at the paper's N = 100.
    # PPO runs where its checkpoint is (not shipped, 5.5 MB: `halffold rl train --algo ppo --steps 49152
    # --out runs/rl/ppo-49k`); DDPG-Critic's critic is shipped.
    "table1": {
        "tracks": ["sim"],
        "folds": None,
        "agents": [
            "random",
            "triangular",
            "tuned-shape",
            "oracle,candidates=30",
            "adafold",
            "adafold-ol",
            "adafold-nl",
            "ddpg-critic",
            "rl,checkpoint=runs/rl/ppo-49k",
        ],
    },
    # The paper's ablations of AdaFold (each one setting changed from the reference: beta = 0.5,
    # w2 = 0.03, mean init zero, H = 12) and the horizon sweep, for AdaFold and the oracle, on the
    # quick folds; Triangular is the bar every ablation should clear.
    "ablations": {
        "tracks": ["sim"],
        "folds": QUICK_FOLDS,
        "agents": [
            "triangular",
            _ADAFOLD,
            f"{_ADAFOLD},beta=0",
            f"{_ADAFOLD},w2=0",
            f"{_ADAFOLD},w2=0.3",
            f"{_ADAFOLD},init=random",
            f"{_ADAFOLD},init=triangular",
            *(f"{_ADAFOLD},horizon={h}" for h in (1, 3, 6, 9)),
            _ORACLE,
            *(f"{_ORACLE},horizon={h}" for h in (1, 3, 6, 9)),
        ],
        "plots": ["ablations", "horizon"],
    },
    # Poses, sizes and pants (the generalization track), agents as in the quick preset.
    "generalization": {
        "tracks": ["generalization"],
        "folds": None,
        "agents": ["random", "triangular", "tuned-shape", _ORACLE, _ADAFOLD, "adafold-ol,candidates=30"],
    },
    # The paper's perception table (docs/BENCHMARKS.md): the IoU estimate's error per representation
    # (AdaFold labels / no semantics) and camera set-up (Front / Back / Both), every fold of the six
    # perception tracks, seen while the scripted agents (which do not read the observation) fold.
    # 480 folds (40 x 6 tracks x 2 agents): 59 s wall in one process on the shared 2-core machine (load ~4.5).
    "perception": {
        "tracks": list(suite.PERCEPTION_TRACKS),
        "folds": None,
        "agents": ["random", "triangular"],
    },
}


@dataclass(frozen=True)
class AgentSpec:
    label: str
    entry: str
    config: dict[str, Any] = field(default_factory=dict)

    def as_dict(self) -> dict[str, Any]:
        return {"label": self.label, "entry": self.entry, "config": dict(self.config)}


def _value(text: str) -> Any:
    try:
        return json.loads(text)
    except json.JSONDecodeError:
        return text


def parse_agent(spec: str, entries: dict[str, str] | None = None) -> AgentSpec:
    """``NAME[,key=value,...]`` -> :class:`AgentSpec`; ``entries`` maps names given by
    ``--agent-entry NAME=module:function`` to their target."""
    name, *pairs = [p.strip() for p in spec.split(",")]
    config = {}
    for pair in pairs:
        key, eq, value = pair.partition("=")
        if not eq or not key:
            raise ValueError(f"agent setting {pair!r} of {spec!r} is not key=value")
        config[key] = _value(value)
    entry = (entries or {}).get(name, name)
    resolve(entry)  # fails early on an unknown name
    return AgentSpec(label=spec, entry=entry, config=config)


@dataclass(frozen=True)
class Task:
    agent: AgentSpec
    track: str
    fold: dict[str, Any]


def tasks(agents: Iterable[AgentSpec], tracks: Iterable[str], fold_ids: list[str] | None) -> list[Task]:
    """Every (agent, track, fold), agents outermost."""
    tracks = list(tracks)
    return [Task(a, t, f) for a in agents for t in tracks for f in suite.folds(t, fold_ids)]


def pending(out: str | Path, todo: list[Task]) -> list[Task]:
    """The tasks without a record under ``out``; a record of another setting under the same label
    is an error (the two would mix)."""
    left = []
    for task in todo:
        path = records.record_path(out, task.track, task.agent.label, task.fold["id"])
        if not path.exists():
            left.append(task)
            continue
        done = records.read(path)
        if done["entry"] != task.agent.entry or done["agent_config"] != task.agent.config:
            raise ValueError(
                f"{path} was run with {done['entry']} {done['agent_config']}, not "
                f"{task.agent.entry} {task.agent.config}: use another --out or another label"
            )
    return left


class _Timed:
    """Times an agent's ``act``."""

    def __init__(self, agent: Any) -> None:
        self.agent, self.seconds = agent, 0.0

    def reset(self, obs: Any, info: dict[str, Any]) -> None:
        self.agent.reset(obs, info)

    def act(self, obs: Any, info: dict[str, Any]) -> Any:
        t0 = time.perf_counter()
        a = self.agent.act(obs, info)
        self.seconds += time.perf_counter() - t0
        return a


class _InfoLog(EnvTap):
    """Keeps the infos of an env's reset and steps (what :func:`halffold.agents.rollout` drops)."""

    def __init__(self, env: Any) -> None:
        super().__init__(env)
        self.infos: list[dict[str, Any]] = []

    def reset(self, **kwargs: Any) -> tuple[Any, dict[str, Any]]:
        self.infos = []
        return super().reset(**kwargs)

    def on_info(self, info: dict[str, Any]) -> None:
        self.infos.append(info)


def run_fold(task: Task) -> dict[str, Any]:
    """Runs one fold and returns its record (does not write it)."""
    import gymnasium as gym

    import halffold
    from halffold import _core
    from halffold.agents import rollout

    fold = task.fold
    start = time.perf_counter()
    env = gym.make("HalfFold-v0", **suite.env_kwargs(task.track, fold))
    try:
        agent = _Timed(resolve(task.agent.entry).factory(env, fold["agent_seed"], **task.agent.config))
        logged = _InfoLog(env)
        result = rollout(logged, agent, seed=fold["reset_seed"], options=suite.reset_options(fold))
    finally:
        env.close()
    steps = len(result.actions)
    perception = episode_errors(logged.infos)
    if perception is not None:
        representation, cameras = suite.PERCEPTION_TRACKS.get(task.track, (None, None))
        perception = {"representation": representation, "cameras": cameras, **perception}
    return {
        "schema": records.SCHEMA,
        "agent": task.agent.label,
        "entry": task.agent.entry,
        "agent_config": dict(task.agent.config),
        "track": task.track,
        "env": suite.env_kwargs(task.track, fold),
        "fold": fold["id"],
        "group": fold["group"],
        "cloth_id": fold["cloth_id"],
        "cloth": fold["cloth"],
        "pose": fold["pose"],
        "jitter": fold["jitter"],
        "reset_seed": fold["reset_seed"],
        "agent_seed": fold["agent_seed"],
        "final_iou": result.final_iou,
        "success": result.final_iou >= SUCCESS_IOU,
        "steps": steps,
        "hull_exits": result.hull_exits,
        "planning_s_per_step": agent.seconds / max(steps, 1),
        "planning_s": agent.seconds,
        **({"perception": perception} if perception is not None else {}),
        "wall_s": time.perf_counter() - start,
        "env_version": _core.ENV_VERSION,
        "halffold": halffold.__version__,
        "simulator": halffold.SIMULATOR_VERSION,
        "suite_version": suite.SUITE_VERSION,
        "machine": records.machine(),
        "finished_at": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
    }


def _progress(total: int, quiet: bool) -> Any:
    from tqdm import tqdm

    return tqdm(total=total, unit="fold", disable=quiet, dynamic_ncols=True)


def _note(bar: Any, record: dict[str, Any]) -> None:
    bar.set_postfix_str(f"{record['agent']} {record['track']}/{record['fold']} IoU {record['final_iou']:.3f}")
    bar.update(1)


def run(
    out: str | Path, todo: list[Task], *, jobs: int = 1, ray: str | None = None, quiet: bool = False
) -> list[dict[str, Any]]:
    """Runs the tasks without a record under ``out`` and writes their records; returns the new ones.
    ``jobs > 1`` runs folds in a process pool, one rayon thread each. ``ray`` runs them as Ray tasks
    instead (:mod:`halffold.parallel`): ``""`` on a local Ray instance of ``jobs`` CPUs (all
    cores if ``jobs`` is 1), otherwise on the cluster at that address; the driver writes the records."""
    left = pending(out, todo)
    new: list[dict[str, Any]] = []
    bar = _progress(len(left), quiet)
    try:
        for record in parallel.imap(run_fold, left, jobs=jobs, ray=ray, ordered=False):
            records.write(out, record)
            new.append(record)
            _note(bar, record)
    finally:
        bar.close()
    return new


def check_agents(agents: list[AgentSpec]) -> dict[str, str]:
    """Label -> why it cannot run here, for the agents that cannot."""
    out = {}
    for spec in agents:
        reason = resolve(spec.entry).unavailable(spec.config)
        if reason:
            out[spec.label] = reason
    return out


__all__ += ["check_agents", "AgentUnavailable"]
