"""Runs agents x folds of the frozen suite, one record per fold, resumable, on one or more cores.

An agent is given as a spec string ``NAME[,key=value,...]``: ``NAME`` is a registered agent
(:mod:`halffold.agents.registry`) and the settings go to its factory (values are read as JSON
where they parse, e.g. ``oracle,candidates=10``). The spec string is the agent's label in the
records, so two settings of one agent never mix.

Each record also carries what its leaderboard row needs (:func:`describe`): the agent's display
name, the row of the paper's Table I it stands for (only the paper's own variant of an agent:
``ddpg-critic,select=best`` is not the paper's DDPG-Critic), the files of its checkpoint with their
sha256 and size, and the git commit of the source that ran it.
"""

from __future__ import annotations

import json
import time
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from halffold import parallel
from halffold.agents.registry import AgentUnavailable, Entry, load, resolve
from halffold.bench import records, suite
from halffold.bench.perception import episode_errors
from halffold.protocol import EnvTap
from halffold.stats import SUCCESS_IOU

__all__ = [
    "AgentSpec",
    "SpecError",
    "parse_agent",
    "describe",
    "about",
    "Task",
    "tasks",
    "pending",
    "run_fold",
    "run",
    "PRESETS",
]


class SpecError(ValueError):
    """An agent spec, a fold id or a track that cannot run: says which and what is allowed."""


#: The quick preset's folds: 6 of the training cloth and one of each of 6 random cloths.
QUICK_FOLDS = [f"train-{i:02d}" for i in range(6)] + [f"cloth-{k:02d}-0" for k in range(6)]
#: AdaFold and the oracle as the quick preset runs them (the paper: N = 100).
_ADAFOLD, _ORACLE = "adafold,candidates=30", "oracle,candidates=10"

#: Table I's rows that need no checkpoint outside the package, at the paper's N (the oracle at 30):
#: what the table1 preset runs and what the heldout preset measures its chosen rows against.
_TABLE1_REFERENCES = ["random", "triangular", "tuned-shape", "oracle,candidates=30", "adafold", "adafold-ol"]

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
        "agents": [*_TABLE1_REFERENCES, "adafold-nl", "ddpg-critic", "rl,checkpoint=runs/rl/ppo-49k"],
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
    # The heldout track: the configurations chosen on `sim` run once on folds none was chosen on,
    # beside the rows they are measured against (Table I's AdaFold, AdaFold-OL, the oracle, the
    # fixed shapes).
    "heldout": {
        "tracks": ["heldout"],
        "folds": None,
        "agents": [
            *_TABLE1_REFERENCES,
            "adafold,model=small-v3,covariance=0.111",
            "adafold,model=small-v3+small-v2+multi-cloth,covariance=0.111",
        ],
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
    ``--agent-entry NAME=module:function`` to their target (imported here, and only those)."""
    name, *pairs = [p.strip() for p in spec.split(",")]
    config = {}
    for pair in pairs:
        key, eq, value = pair.partition("=")
        if not eq or not key:
            raise SpecError(f"agent spec {spec!r}: setting {pair!r} is not key=value (e.g. oracle,candidates=10)")
        config[key] = _value(value)
    given = entries or {}
    entry = given.get(name, name)
    try:
        load(entry) if name in given else resolve(entry)  # fails early on an unknown name
    except KeyError as err:
        raise SpecError(f"agent spec {spec!r}: {err}") from err
    except (ImportError, AttributeError, ValueError) as err:
        raise SpecError(f"--agent-entry {name}={entry}: cannot import it ({err})") from err
    return AgentSpec(label=spec, entry=entry, config=config)


def _settings_of(label: str) -> dict[str, Any]:
    """The ``key=value`` settings of an agent label (as :func:`parse_agent` reads them)."""
    out = {}
    for pair in label.split(",")[1:]:
        key, _, value = pair.strip().partition("=")
        out[key] = _value(value)
    return out


#: Display names of the agents the paper has no row for.
NAMES = {"oracle": "AdaFold-Oracle", "tuned-shape": "best fixed shape (tuned on the training cloth)"}


def _default_model(entry: Entry | None) -> str | None:
    """The shipped checkpoint a learned AdaFold agent loads when its config names none: the model
    of the paper's protocol (its entry's ``papers_settings``); None for the other entries."""
    model = ((entry.papers_settings if entry is not None else None) or {}).get("model")
    return model if isinstance(model, str) else None


def _checkpoint_path(entry: str, default: str | None, config: dict[str, Any]) -> tuple[str, Path] | None:
    """(how the record names it, the path) of the checkpoint an agent loads, or None; ``default``:
    the shipped model a learned AdaFold agent loads when its config names none (:func:`_default_model`)."""
    root = Path(__file__).resolve().parent.parent  # the halffold package
    if default is not None and isinstance(config.get("model"), str):
        from halffold.learn.entries import CHECKPOINTS

        if config["model"] in CHECKPOINTS:  # a shipped checkpoint named by its name
            return "halffold/" + CHECKPOINTS[config["model"]].relative_to(root).as_posix(), CHECKPOINTS[config["model"]]
    for key in ("checkpoint", "model"):
        if isinstance(config.get(key), str):
            return config[key], Path(config[key])
    if default is not None:
        from halffold.learn.entries import CHECKPOINTS

        path = CHECKPOINTS[default]
    elif entry == "ddpg-critic":
        from halffold.rl.critic_agent import SHIPPED

        path = SHIPPED
    else:
        return None
    return "halffold/" + path.relative_to(root).as_posix(), path


def _checkpoint(entry: str, default: str | None, config: dict[str, Any], files: bool) -> dict[str, Any] | None:
    """A record's ``checkpoint``: the path and files of what the agent loads; for an ensemble
    (``model=A+B``) the members' paths joined by ``+`` and every member's files, each with its
    ``member`` index."""
    model = config.get("model")
    if default is not None and isinstance(model, str):
        from halffold.learn.entries import members

        parts = members(model)
        if len(parts) > 1:
            wheres = [_checkpoint_path(entry, default, {**config, "model": m}) for m in parts]
            found = [w for w in wheres if w is not None]
            listed = [{"member": i, **f} for i, w in enumerate(found) for f in records.checkpoint_files(w[1])]
            return {"path": "+".join(w[0] for w in found), "files": listed if files else None}
    where = _checkpoint_path(entry, default, config)
    if where is None:
        return None
    return {"path": where[0], "files": records.checkpoint_files(where[1]) if files else None}


def describe(spec: AgentSpec, *, files: bool = True) -> dict[str, Any]:
    """What a record says of its agent beyond its spec: ``name``, ``paper`` (the Table I row it
    stands for, or None) and ``checkpoint`` (``{"path", "files": [{"file", "sha256", "bytes"}]}``,
    or None for an agent that loads none). Imports nothing the spec names (its entry resolves
    through the registry only); ``files=False`` reads no file either (``files`` is then None and
    an RL policy's name has no algorithm): what is known of a record that predates these fields."""
    try:
        entry: Entry | None = resolve(spec.entry)
    except KeyError:
        entry = None
    paper = entry.paper if entry is not None else None
    name = paper or NAMES.get(spec.entry) or spec.label.split(",")[0]
    if entry is not None and entry.is_variant(spec.config):  # named by its every setting: two never share a name
        settings = ", ".join(f"{k}={v}" for k, v in spec.config.items())
        paper, name = None, f"{name} ({settings})"
    checkpoint = _checkpoint(spec.entry, _default_model(entry), spec.config, files)
    if spec.entry == "rl":
        name = "RL (online RL)"
        if checkpoint is not None and files:  # the policy's algorithm and steps, from its folder
            policy = Path(checkpoint["path"]) / "policy.json"
            info = json.loads(policy.read_text()) if policy.is_file() else {}
            steps = f", {info['num_timesteps']:,} env steps" if "num_timesteps" in info else ""
            name = f"{str(info.get('algo', 'RL')).upper()}{steps} (online RL)"
    return {"name": name, "paper": paper, "checkpoint": checkpoint}


@dataclass(frozen=True)
class Task:
    agent: AgentSpec
    track: str
    fold: dict[str, Any]


def tasks(agents: Iterable[AgentSpec], tracks: Iterable[str], fold_ids: list[str] | None) -> list[Task]:
    """Every (agent, track, fold), agents outermost."""
    tracks = list(tracks)
    by_track = {}
    for t in tracks:
        try:
            by_track[t] = suite.folds(t, fold_ids)
        except KeyError as err:
            ids = [f["id"] for f in suite.folds(t)]
            raise SpecError(f"{err.args[0]}; its folds: {_id_ranges(ids)}") from err
    return [Task(a, t, f) for a in agents for t in tracks for f in by_track[t]]


def _id_ranges(ids: list[str]) -> str:
    """Fold ids, runs of one prefix shortened to ``first .. last``."""
    runs: list[list[str]] = []
    for i in ids:
        prefix = i.rsplit("-", 1)[0].rstrip("0123456789")
        if runs and runs[-1][0].rsplit("-", 1)[0].rstrip("0123456789") == prefix:
            runs[-1].append(i)
        else:
            runs.append([i])
    return ", ".join(r[0] if len(r) == 1 else f"{r[0]} .. {r[-1]}" for r in runs)


def pending(out: str | Path, todo: list[Task]) -> list[Task]:
    """The tasks without a record under ``out``; a record of another setting under the same label
    is an error (the two would mix)."""
    left = []
    for task in todo:
        path = records.record_path(out, task.track, task.agent.label, task.fold["id"])
        if not path.exists():
            left.append(task)
            continue
        try:
            done = records.read(path)
        except records.RecordError as err:
            raise records.RecordError(f"{err}; delete it to run that fold again") from err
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


def about(record: dict[str, Any]) -> dict[str, Any]:
    """``name``, ``paper`` and ``checkpoint`` of a record: its own fields, or for an older record what :func:`describe` knows without reading any file or importing anything."""
    if all(key in record for key in ("name", "paper", "checkpoint")):
        return {key: record[key] for key in ("name", "paper", "checkpoint")}
    spec = AgentSpec(record["agent"], record["entry"], dict(record.get("agent_config") or {}))
    return {**describe(spec, files=False), **{k: record[k] for k in ("name", "paper", "checkpoint") if k in record}}


def make(spec: AgentSpec, env: Any, seed: int) -> Any:
    """The agent of ``spec`` on ``env``; a setting its factory refuses is a :class:`SpecError`
    naming the agent (with the settings MPPI knows, for the planners)."""
    from halffold.exceptions import ConfigError

    try:
        return load(spec.entry).factory(env, seed, **spec.config)
    except (TypeError, ConfigError) as err:
        hint = ""
        if "MPPI settings" in str(err):
            from halffold.agents import MPPI_SETTINGS

            hint = f"; MPPI's settings: {', '.join(MPPI_SETTINGS)}"
        raise SpecError(f"agent {spec.label!r}: {str(err).splitlines()[0]}{hint}") from err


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
        agent = _Timed(make(task.agent, env, fold["agent_seed"]))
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
        **describe(task.agent),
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
        "git_commit": records.git_commit(),
        "finished_at": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
    }


def _progress(total: int, quiet: bool) -> Any:
    from tqdm import tqdm

    return tqdm(total=total, unit="fold", disable=quiet, dynamic_ncols=True)


def _note(bar: Any, record: dict[str, Any]) -> None:
    bar.set_postfix_str(f"{record['agent']} {record['track']}/{record['fold']} IoU {record['final_iou']:.3f}")
    bar.update(1)


def run(
    out: str | Path,
    todo: list[Task],
    *,
    jobs: int = 1,
    ray: str | None = None,
    quiet: bool = False,
    written: list[dict[str, Any]] | None = None,
) -> list[dict[str, Any]]:
    """Runs the tasks without a record under ``out`` and writes their records; returns the new ones.
    ``jobs > 1`` runs folds in a process pool, one rayon thread each. ``ray`` runs them as Ray tasks
    instead (:mod:`halffold.parallel`): ``""`` on a local Ray instance of ``jobs`` CPUs (all
    cores if ``jobs`` is 1), otherwise on the cluster at that address; the driver writes the records.
    ``written``, when given, receives each record as it is written (what a failed run did write)."""
    left = pending(out, todo)
    new: list[dict[str, Any]] = [] if written is None else written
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
        reason = load(spec.entry).unavailable(spec.config)
        if reason:
            out[spec.label] = reason
    return out


__all__ += ["check_agents", "AgentUnavailable"]
