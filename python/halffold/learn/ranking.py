"""The ranking benchmark: does a model rank the candidates MPPI chooses between as the simulator does?

MPPI asks nothing else of its model. At each control step of the agent's own fold (on a frozen list
of held-out folds, :data:`FOLDS`: the training cloth and four unseen cloths, reset seeds disjoint from
the suite's), the planner's N candidates are scored twice: by the model through the paper's cost,
and by rolling each one out on a clone of the true state (:meth:`halffold._core.Mppi.simulate`).
Per step:

- ``spearman``: rank correlation of the model's cost with the simulated cost;
- ``top10``: whether the model's pick (its lowest cost) is in the simulator's best 10%;
- ``regret``: the best true final IoU among the candidates minus that of the model's pick;
- ``rmse_mm``: RMS distance between the predicted and the simulated upper half at the end of each
  candidate (after place reaching, the state the cost weighs most), millimetres;
- ``iou_bias``: the predicted end state's fold IoU minus the simulated one.

Each is reported over the steps at t = 0 and over the warm-started steps t > 0 (where MPPI refines
its plan with small perturbations); the three ranking metrics with a 95% bootstrap interval that
resamples whole folds (a fold's steps share its cloth and its plan, so they are not independent), and
:func:`paired_difference` compares two models on the same recorded candidates the same way. Beside
the model, misspecified simulators can score the same candidates (``simulators``, ``halffold rank
--simulator``): the true state rolled out with another
cloth's stiffness (a perfect model of the wrong cloth: what a z that holds nothing of the cloth
costs at best), or from positions with Gaussian noise, per particle or one offset of the whole
cloth (a perfect model of a state seen slightly wrong). Their Spearman and top-10% hit are the
ceilings a learned model's are measured against; their end states' RMSE and IoU bias against the
true simulator's say how much of a model's end-state error such a misspecification alone explains.
:func:`record` keeps the steps' inputs and the simulator's verdicts, so :func:`score` can re-rank
the same candidates with another model without simulating: the cheap form used as a validation
metric during training.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from halffold import _core
from halffold.stats import cluster_bootstrap_interval

__all__ = [
    "FOLDS",
    "EXTRA_FOLDS",
    "select_folds",
    "merge",
    "TRAINING_CLOTH",
    "Step",
    "parse_simulator",
    "predict",
    "candidate_costs",
    "step_metrics",
    "record",
    "score",
    "summarize",
    "paired_difference",
    "ranking",
    "rescore",
    "markdown",
    "save_steps",
    "load_steps",
]

#: The held-out folds: (id, cloth, reset seed). The suite's reset seeds are 0-19 and 1000-1019 and
#: its unseen cloths are drawn with seed 2024; these are neither.
FOLDS: list[tuple[str, dict[str, float], int]] = [
    ("train-a", {"elastic": 40.0, "bending": 60.0}, 9000),
    ("train-b", {"elastic": 40.0, "bending": 60.0}, 9001),
    ("train-c", {"elastic": 40.0, "bending": 60.0}, 9002),
    ("unseen-a", {"elastic": 25.0, "bending": 85.0}, 9100),
    ("unseen-b", {"elastic": 90.0, "bending": 30.0}, 9101),
    ("unseen-c", {"elastic": 60.0, "bending": 45.0}, 9102),
]
#: Six more held-out folds, disjoint from :data:`FOLDS` in reset seeds and cloths (``halffold rank
#: --folds extra``; ``--folds all`` runs the twelve): where two models' warm-started rankings differ by
#: less than six folds' interval, twice the steps narrow it by about a third.
EXTRA_FOLDS: list[tuple[str, dict[str, float], int]] = [
    ("train-d", {"elastic": 40.0, "bending": 60.0}, 9003),
    ("train-e", {"elastic": 40.0, "bending": 60.0}, 9004),
    ("train-f", {"elastic": 40.0, "bending": 60.0}, 9005),
    ("unseen-d", {"elastic": 35.0, "bending": 70.0}, 9103),
    ("unseen-e", {"elastic": 75.0, "bending": 95.0}, 9104),
    ("unseen-f", {"elastic": 50.0, "bending": 25.0}, 9105),
]
#: The initial jitter of every fold (as the suite's).
JITTER = {"translation": 0.003, "rotation": 3.0}
#: The training cloth's stiffness (N/m, the simulator's default cloth): ``--simulator cloth=training``.
TRAINING_CLOTH = {key: float(_core.preset("default")["cloth"][key]) for key in ("elastic", "bending")}
_SIMULATOR_KEYS = ("elastic", "bending", "noise", "shift")


def select_folds(spec: str | None) -> list[tuple[str, dict[str, float], int]]:
    """``halffold rank --folds``: None or ``"default"`` (:data:`FOLDS`), ``"N"`` (its first N),
    ``"extra"`` (:data:`EXTRA_FOLDS`) or ``"all"`` (the twelve)."""
    from halffold.exceptions import ConfigError

    named = {"default": FOLDS, "extra": EXTRA_FOLDS, "all": FOLDS + EXTRA_FOLDS}
    if spec is None:
        return list(FOLDS)
    if spec in named:
        return list(named[spec])
    if spec.isdigit() and 1 <= int(spec) <= len(FOLDS):
        return FOLDS[: int(spec)]
    raise ConfigError(
        f"folds must be 1..{len(FOLDS)} (the first of the frozen list), default, extra or all; got {spec!r}",
        field="folds",
    )


def parse_simulator(spec: str) -> dict[str, float]:
    """``halffold rank --simulator``'s ``key=value,...`` (``elastic`` and ``bending`` in N/m,
    ``noise`` and ``shift`` in metres; ``cloth=training``: the training cloth's stiffness) as the
    keywords of :meth:`halffold._core.Mppi.simulate`."""
    from halffold.exceptions import ConfigError

    out: dict[str, float] = {}
    for part in filter(None, (p.strip() for p in spec.split(","))):
        key, sep, value = part.partition("=")
        key, value = key.strip(), value.strip()
        if key == "cloth" and value == "training":
            out.update(TRAINING_CLOTH)
            continue
        if not sep or key not in _SIMULATOR_KEYS:
            raise ConfigError(
                f"simulator {spec!r}: {part!r} is not key=value with key one of {', '.join(_SIMULATOR_KEYS)} "
                "(or cloth=training)",
                field="simulator",
            )
        try:
            out[key] = float(value)
        except ValueError:
            raise ConfigError(f"simulator {spec!r}: {key} must be a number, got {value!r}", field="simulator") from None
        if not math.isfinite(out[key]):
            raise ConfigError(f"simulator {spec!r}: {key} must be finite, got {value!r}", field="simulator")
    if not out:
        raise ConfigError(
            f"simulator {spec!r}: no setting (e.g. cloth=training, elastic=60, noise=0.0005)", field="simulator"
        )
    return out


@dataclass
class Step:
    """One control step: what the model needs to score its candidates, and the simulator's verdict."""

    fold: str
    t: int
    horizon: int
    #: The model's inputs: K + 1 frames of history (points, gripper, actions) and the current frame.
    hist_points: np.ndarray
    hist_gripper: np.ndarray
    hist_action: np.ndarray
    actions: np.ndarray  # (N, L, 3) metres
    paths: np.ndarray  # (N, L, 3)
    lengths: np.ndarray  # (N,)
    bottom: np.ndarray  # (B, 3)
    hull: np.ndarray  # (V, 2)
    cost: dict[str, float]
    #: The simulator's verdict on each candidate.
    sim_cost: np.ndarray  # (N,)
    sim_final_iou: np.ndarray  # (N,)
    sim_end_upper: np.ndarray | None = None  # (N, P', 3), kept by ``record(keep_states=True)``
    #: The model that drove the fold, on the same candidates (None until scored).
    model_cost: np.ndarray | None = None
    extra: dict[str, Any] = field(default_factory=dict)
    #: Misspecified simulators' costs of the same candidates, by name (``record(simulators=...)``).
    ceilings: dict[str, np.ndarray] = field(default_factory=dict)
    #: Their end states against the true simulator's, by name: ``rmse_mm`` and ``iou_bias`` as
    #: for the model (kept with ``keep_states``): the error a perfect model of the wrong cloth makes.
    ceiling_ends: dict[str, dict[str, float]] = field(default_factory=dict)


def _spearman(a: np.ndarray, b: np.ndarray) -> float:
    ra = np.argsort(np.argsort(a, kind="stable"), kind="stable").astype(np.float64)
    rb = np.argsort(np.argsort(b, kind="stable"), kind="stable").astype(np.float64)
    ra -= ra.mean()
    rb -= rb.mean()
    denom = float(np.sqrt((ra * ra).sum() * (rb * rb).sum()))
    return float((ra * rb).sum() / denom) if denom > 0 else 0.0


def predict(model: Any, step: Step, device: str = "cpu") -> np.ndarray:
    """The model's predicted upper halves (N, L, P', 3) for the step's candidates, from the step's
    recorded history; a list of models (an ensemble): one per member, (E, N, L, P', 3)."""
    import torch

    if isinstance(model, (list, tuple)):
        return np.stack([predict(m, step, device) for m in model])

    with torch.no_grad():
        dev = torch.device(device)
        z = None
        if model.reader is not None:
            raise ValueError(
                "a model with a cloth reader reads the fold's first frame, which recorded steps do not keep: "
                "rank it on its own folds (`halffold rank --model ...`), not by re-scoring saved steps"
            )
        if model.adaptation is not None:
            z = model.encode(
                torch.as_tensor(step.hist_points, device=dev)[None],
                torch.as_tensor(step.hist_gripper, device=dev)[None],
                torch.as_tensor(step.hist_action, device=dev)[None],
            )
        upper = model.predict_candidates(
            torch.as_tensor(step.hist_points[-1], device=dev),
            torch.as_tensor(step.hist_gripper[-1], device=dev),
            torch.as_tensor(step.actions, device=dev),
            torch.as_tensor(step.paths, device=dev),
            torch.as_tensor(step.lengths, device=dev),
            z,
        )
        return upper.cpu().numpy()


def candidate_costs(upper: np.ndarray, step: Step) -> np.ndarray:
    """The planner's cost (N,) of the step's candidates given their predicted upper halves
    (N, L, P', 3), e.g. :func:`predict`'s; from an ensemble's (E, N, L, P', 3), the mean of its
    members' costs, as the planner weighs them (:meth:`halffold.agents.MppiAgent.cost`)."""
    from halffold.agents import batch_cost, ensemble_cost

    if upper.ndim == 5:
        return ensemble_cost([candidate_costs(member, step) for member in upper])
    return batch_cost(upper, step.paths, step.lengths, step.horizon, step.bottom, step.hull, **step.cost)


def _rmse_mm(end: np.ndarray, truth: np.ndarray) -> float:
    """RMS distance (mm) between end states (N, P', 3) and the simulated ones."""
    return 1000.0 * float(np.sqrt(((end - truth) ** 2).sum(-1).mean()))


def _end_metrics(upper: np.ndarray, step: Step) -> dict[str, float]:
    """End-state RMSE (mm) and IoU bias of the predicted upper halves against the simulated ones
    (an ensemble's: of its members' mean cloud)."""
    from halffold import _core

    if upper.ndim == 5:
        upper = upper.mean(0)
    n = len(step.lengths)
    end = upper[np.arange(n), np.asarray(step.lengths) - 1]  # (N, P', 3)
    out: dict[str, float] = {}
    if step.sim_end_upper is not None and step.sim_end_upper.shape == end.shape:
        out["rmse_mm"] = _rmse_mm(end, step.sim_end_upper)
    predicted_iou = np.asarray(_core.fold_ious(np.ascontiguousarray(end, np.float32), step.bottom))
    out["iou_bias"] = float((predicted_iou - step.sim_final_iou).mean())
    return out


def step_metrics(model_cost: np.ndarray, step: Step) -> dict[str, float]:
    """Spearman, top-10% hit and regret of ``model_cost`` against the step's simulated verdict."""
    pick = int(np.argmin(model_cost))
    k = max(1, int(np.ceil(0.1 * len(model_cost))))
    best = set(np.argsort(step.sim_cost, kind="stable")[:k].tolist())
    return {
        "spearman": _spearman(model_cost, step.sim_cost),
        "top10": float(pick in best),
        "regret": float(step.sim_final_iou.max() - step.sim_final_iou[pick]),
    }


class _Recorder:
    """Stands in for the agent's model: predicts with it, then records the step with the
    simulator's verdict on the same candidates."""

    def __init__(
        self,
        fold: str,
        agent: Any,
        core: Any,
        steps: list[Step],
        keep_states: bool,
        simulators: dict[str, dict[str, float]] | None = None,
    ) -> None:
        self.fold, self.agent, self.core, self.steps, self.keep_states = fold, agent, core, steps, keep_states
        self.simulators = simulators or {}
        self.predict = agent.mppi.model
        self.labels = np.zeros(0, np.int8)
        agent.mppi.model = self

    def __call__(self, obs: Any, info: dict[str, Any], actions: np.ndarray, paths: np.ndarray) -> np.ndarray:
        upper = np.ascontiguousarray(self.predict(obs, info, actions, paths), np.float32)
        mppi = self.agent.mppi
        p = mppi.planner
        sim_cost, sim_iou, positions = p.simulate(self.core)
        hp, hg, ha = self.agent.history()
        keep = self.keep_states and self.agent.labels
        step = Step(
            fold=self.fold,
            t=int(p.step_index),
            horizon=int(p.horizon),
            hist_points=hp,
            hist_gripper=hg,
            hist_action=ha,
            actions=np.asarray(actions, np.float32),
            paths=np.asarray(paths, np.float32),
            lengths=np.count_nonzero(np.any(actions != 0.0, axis=2), axis=1),
            bottom=mppi.bottom,
            hull=mppi.hull,
            cost=dict(mppi.config["cost"]),
            sim_cost=np.asarray(sim_cost),
            sim_final_iou=np.asarray(sim_iou),
            sim_end_upper=np.asarray(positions)[:, self.labels == 1] if keep else None,
        )
        step.model_cost = np.asarray(mppi.cost(upper))
        step.extra.update(_end_metrics(upper, step))
        for name, wrong in self.simulators.items():  # each step's noise its own draw
            cost, iou, ends = p.simulate(self.core, **wrong, seed=len(self.steps))
            step.ceilings[name] = np.asarray(cost)
            if step.sim_end_upper is not None:
                upper_end = np.asarray(ends)[:, self.labels == 1]
                step.ceiling_ends[name] = {
                    "rmse_mm": _rmse_mm(upper_end, step.sim_end_upper),
                    "iou_bias": float((np.asarray(iou) - step.sim_final_iou).mean()),
                }
        self.steps.append(step)
        return upper


def record(
    model: Any,
    folds: list[tuple[str, dict[str, float], int]] | None = None,
    *,
    candidates: int = 100,
    seed: int = 0,
    keep_states: bool = True,
    progress: bool = False,
    obs_mode: str = "particles",
    simulators: dict[str, dict[str, float]] | None = None,
    **settings: Any,
) -> tuple[list[Step], list[dict[str, Any]]]:
    """Runs AdaFold with ``model`` (an ``AdaFoldModel``, a checkpoint path, or a list of them: an
    ensemble) on ``folds`` (default :data:`FOLDS`) and records every control step: the candidates,
    the model's costs and the simulator's verdict, and the costs of each of ``simulators`` (name ->
    :meth:`halffold._core.Mppi.simulate`'s misspecification, e.g. :func:`parse_simulator`'s).
    Returns the steps and one row per fold (``final_iou``, ``seconds``)."""
    import gymnasium as gym

    import halffold  # noqa: F401  (registers HalfFold-v0)
    from halffold.agents import core_env
    from halffold.learn.agents import AdaFold

    steps: list[Step] = []
    rows: list[dict[str, Any]] = []
    todo = FOLDS if folds is None else folds
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=len(todo), unit="fold", desc="ranking")
    for fold_id, cloth, reset_seed in todo:
        env = gym.make("HalfFold-v0", obs_mode=obs_mode, config={"jitter": JITTER})
        agent = AdaFold(env, model, seed=seed, candidates=candidates, **settings)
        recorder = _Recorder(fold_id, agent, core_env(env), steps, keep_states, simulators)
        start = time.perf_counter()
        obs, info = env.reset(seed=reset_seed, options={"cloth": dict(cloth)})
        recorder.labels = np.asarray(obs["labels"])
        agent.reset(obs, info)
        done = False
        while not done:
            obs, _r, terminated, truncated, info = env.step(agent.act(obs, info))
            done = terminated or truncated
        rows.append({"fold": fold_id, "final_iou": float(info["final_iou"]), "seconds": time.perf_counter() - start})
        env.close()
        if bar is not None:
            bar.update(1)
            bar.set_postfix_str(f"{fold_id} IoU {rows[-1]['final_iou']:.3f}")
    if bar is not None:
        bar.close()
    return steps, rows


def rows_of(steps: list[Step]) -> list[dict[str, Any]]:
    """One metrics row per recorded step, from the costs of the model that drove the folds."""
    return [
        {"fold": s.fold, "t": s.t, **step_metrics(s.model_cost, s), **s.extra}
        for s in steps
        if s.model_cost is not None
    ]


def score(model: Any, steps: list[Step], *, device: str = "cpu") -> list[dict[str, Any]]:
    """Re-scores the recorded candidates with ``model`` (no simulation): one metrics row per step.
    ``model=None`` scores them with the cloth left where it is (``unchanged``): what the cost's
    terms that need no model (the gripper's path, the hull) rank by themselves, the floor a model
    must rise above."""
    out = []
    for step in steps:
        if model is None:
            n, steps_ = step.actions.shape[:2]
            upper = np.broadcast_to(step.hist_points[-1], (n, steps_, *step.hist_points.shape[1:])).copy()
        else:
            upper = predict(model, step, device)
        cost = candidate_costs(upper, step)
        out.append({"fold": step.fold, "t": step.t, **step_metrics(cost, step), **_end_metrics(upper, step)})
    return out


#: The metrics of how the candidates are ranked: reported with their interval (``<key>_low``, ``<key>_high``).
RANKING_KEYS = ("spearman", "top10", "regret")


def _parts(rows: list[dict[str, Any]], by_cloth: bool = False) -> dict[str, list[dict[str, Any]]]:
    """The steps at t = 0, t > 0 and all; ``by_cloth``: also t > 0 on the training cloth's folds and
    on the unseen cloths' (by fold id)."""
    parts = {"t = 0": [r for r in rows if r["t"] == 0], "t > 0": [r for r in rows if r["t"] > 0], "all": rows}
    if by_cloth:
        later = parts["t > 0"]
        parts["t > 0, training cloth"] = [r for r in later if str(r.get("fold", "")).startswith("train")]
        parts["t > 0, unseen cloths"] = [r for r in later if not str(r.get("fold", "")).startswith("train")]
    return parts


def _folds(rows: list[dict[str, Any]]) -> list[str]:
    """Each row's fold, the cluster the intervals resample (each row its own where none is named)."""
    return [str(r["fold"]) if "fold" in r else f"step {i}" for i, r in enumerate(rows)]


def summarize(rows: list[dict[str, Any]], by_cloth: bool = False) -> dict[str, dict[str, float]]:
    """Mean of each metric over the steps at t = 0 (``"t = 0"``), t > 0 (``"t > 0"``) and all
    (``by_cloth``: also t > 0 per kind of cloth), and for :data:`RANKING_KEYS` its 95% interval over
    the folds (:func:`halffold.stats.cluster_bootstrap_interval`)."""
    out: dict[str, dict[str, float]] = {}
    for name, part in _parts(rows, by_cloth).items():
        out[name] = {"steps": float(len(part))}
        for key in (*RANKING_KEYS, "rmse_mm", "iou_bias"):
            having = [r for r in part if key in r]
            values = [r[key] for r in having]
            out[name][key] = float(np.mean(values)) if values else float("nan")
            if key in RANKING_KEYS:
                out[name][f"{key}_low"], out[name][f"{key}_high"] = cluster_bootstrap_interval(values, _folds(having))
    return out


def paired_difference(
    rows: list[dict[str, Any]], baseline: list[dict[str, Any]], key: str, part: str = "t > 0"
) -> dict[str, float]:
    """``rows`` against ``baseline``, two models scored on the same recorded steps (in the same
    order, :func:`score`): the mean difference of ``key`` over ``part``'s steps and its 95% interval
    over the folds (``difference``, ``low``, ``high``)."""
    if len(rows) != len(baseline) or any(a["t"] != b["t"] for a, b in zip(rows, baseline)):
        raise ValueError("paired_difference compares two scorings of the same steps, in the same order")
    chosen = {id(r) for r in _parts(rows, by_cloth=True)[part]}
    pairs = [(a, b) for a, b in zip(rows, baseline) if id(a) in chosen]
    d = [a[key] - b[key] for a, b in pairs]
    low, high = cluster_bootstrap_interval(d, _folds([a for a, _ in pairs]))
    return {"difference": float(np.mean(d)) if d else float("nan"), "low": low, "high": high}


def ranking(
    model: Any,
    folds: list[tuple[str, dict[str, float], int]] | None = None,
    *,
    candidates: int = 100,
    progress: bool = False,
    save_to: str | Path | None = None,
    simulators: dict[str, dict[str, float]] | None = None,
    **settings: Any,
) -> dict[str, Any]:
    """The ranking benchmark of ``model`` on its own folds: ``{"summary": summarize(...), "folds":
    [...], "steps": [...]}``, and with ``simulators`` their ``"ceilings"`` (name -> summary, split
    by cloth as well) on the same candidates; ``save_to`` also keeps the recorded steps
    (:func:`save_steps`)."""
    steps, folds_rows = record(
        model, folds, candidates=candidates, progress=progress, simulators=simulators, **settings
    )
    if save_to is not None:
        save_steps(steps, save_to)
    rows = rows_of(steps)
    # beside ceilings, the model's summary is split by cloth as theirs are
    result: dict[str, Any] = {"summary": summarize(rows, by_cloth=bool(simulators)), "folds": folds_rows, "steps": rows}
    if simulators:
        result["ceilings"] = ceilings_of(steps)
    return result


def ceilings_of(steps: list[Step]) -> dict[str, dict[str, dict[str, float]]]:
    """Each misspecified simulator's summary (split by cloth) on the recorded steps: its ranking
    of the candidates and its end states against the true simulator's."""
    names = list(steps[0].ceilings) if steps else []
    return {
        name: summarize(
            [
                {"fold": s.fold, "t": s.t, **step_metrics(s.ceilings[name], s), **s.ceiling_ends.get(name, {})}
                for s in steps
            ],
            by_cloth=True,
        )
        for name in names
    }


def rescore(model: Any, path: str | Path) -> dict[str, Any]:
    """:func:`ranking`'s result for ``model`` (None: the floor) on the steps saved at ``path``,
    without simulating (no folds: the candidates are those of the model that recorded them)."""
    rows = score(model, load_steps(path))
    return {"summary": summarize(rows), "folds": [], "steps": rows}


def merge(results: list[dict[str, Any]]) -> dict[str, Any]:
    """One result from several runs of the same model and settings on disjoint folds (e.g.
    ``halffold rank --folds extra`` beside the default six; ``halffold rank --merge``): their folds
    and steps joined, the summary over all of them. Each fold runs with its own env and agent, so a
    fold's steps do not depend on the run that held it. Refuses runs of other models, candidates or
    settings, a fold twice, and misspecified simulators' ceilings (they are summaries of steps that
    are not kept)."""
    from halffold.exceptions import ConfigError

    if not results:
        raise ConfigError("merge needs one or more results", field="merge")
    head = {key: results[0].get(key) for key in ("model", "candidates", "config")}
    folds: list[dict[str, Any]] = []
    steps: list[dict[str, Any]] = []
    for i, result in enumerate(results):
        for key, value in head.items():
            if result.get(key) != value:
                raise ConfigError(f"result {i} has {key} {result.get(key)!r}, the first has {value!r}", field=key)
        if result.get("ceilings"):
            raise ConfigError(f"result {i} holds --simulator ceilings, which cannot be merged", field="merge")
        seen = {f["fold"] for f in folds}
        twice = sorted(seen & {f["fold"] for f in result["folds"]})
        if twice:
            raise ConfigError(f"result {i} repeats fold(s) {', '.join(twice)}", field="folds")
        folds += result["folds"]
        steps += result["steps"]
    return {**head, "summary": summarize(steps), "folds": folds, "steps": steps}


def _cell(value: float, fmt: str) -> str:
    """A table cell; "—" where nothing was measured (a rescore has no simulated end states)."""
    return "—" if math.isnan(value) else fmt.format(value)


def _interval(m: dict[str, float], key: str, fmt: str, scale: float = 1.0) -> str:
    """`` [low, high]``, the metric's interval over the folds, where the summary has one that is
    not a point (one fold, or none)."""
    low, high = m.get(f"{key}_low", math.nan), m.get(f"{key}_high", math.nan)
    if math.isnan(low) or low == high:
        return ""
    return f" [{fmt.format(scale * low)}, {fmt.format(scale * high)}]"


def _table(title: str, summary: dict[str, dict[str, float]]) -> list[str]:
    """One summary's rows (the model's or a misspecified simulator's), headed by ``title``."""
    lines = [
        f"| {title} | steps | Spearman | top-10% hit | regret (IoU) | end RMSE (mm) | end IoU bias |",
        "|---|---|---|---|---|---|---|",
    ]
    for part, m in summary.items():
        cells = [
            _cell(m["spearman"], "{:.2f}") + _interval(m, "spearman", "{:.2f}"),
            _cell(100 * m["top10"], "{:.0f}%") + _interval(m, "top10", "{:.0f}%", 100),
            _cell(m["regret"], "{:.3f}") + _interval(m, "regret", "{:.3f}"),
            _cell(m["rmse_mm"], "{:.1f}"),
            _cell(m["iou_bias"], "{:+.3f}"),
        ]
        lines.append(f"| {part} | {int(m['steps'])} | " + " | ".join(cells) + " |")
    return lines


def markdown(result: dict[str, Any], title: str) -> str:
    """The benchmark's table for docs/BENCHMARKS.md (the brackets: 95% intervals over the folds)."""
    lines = _table(title, result["summary"])
    for name, summary in result.get("ceilings", {}).items():
        lines += ["", *_table(f"the simulator, {name}", summary)]
    ious = [f["final_iou"] for f in result["folds"]]
    if ious:
        lines.append("")
        lines.append(f"Final IoU of the folds: {np.mean(ious):.3f} ({', '.join(f'{x:.2f}' for x in ious)}).")
    return "\n".join(lines)


_ARRAYS = ("hist_points", "hist_gripper", "hist_action", "actions", "paths", "lengths", "bottom", "hull")


def save_steps(steps: list[Step], path: str | Path) -> Path:
    """Writes recorded steps (without the simulated end states) to an ``.npz`` file: the cheap
    ranking metric's input (:func:`load_steps`, :func:`score`)."""
    import json

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    arrays: dict[str, np.ndarray] = {}
    meta = []
    for i, s in enumerate(steps):
        for key in (*_ARRAYS, "sim_cost", "sim_final_iou"):
            arrays[f"{i}.{key}"] = np.asarray(getattr(s, key))
        meta.append({"fold": s.fold, "t": s.t, "horizon": s.horizon, "cost": s.cost})
    arrays["meta"] = np.array(json.dumps(meta))
    np.savez_compressed(path, **arrays)  # type: ignore[arg-type]  # numpy stubs: a key could be allow_pickle
    return path


def load_steps(path: str | Path) -> list[Step]:
    """The steps of :func:`save_steps`."""
    import json

    with np.load(path, allow_pickle=False) as f:
        meta = json.loads(str(f["meta"]))
        return [
            Step(
                fold=m["fold"],
                t=m["t"],
                horizon=m["horizon"],
                cost=m["cost"],
                sim_cost=f[f"{i}.sim_cost"],
                sim_final_iou=f[f"{i}.sim_final_iou"],
                **{key: f[f"{i}.{key}"] for key in _ARRAYS},
            )
            for i, m in enumerate(meta)
        ]
