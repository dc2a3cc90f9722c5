"""The frozen evaluation suite from Python: run any agent on the published folds.

    from halffold.evaluate import evaluate, folds

    records = evaluate("triangular", track="sim")              # a registered agent, all 40 folds
    records = evaluate(my_factory, folds=["train-00", "cloth-00-0"], out="out/mine")
    print(summary_of(records))                                  # mean, std, 95% bootstrap interval per group

``my_factory(env, seed, **config)`` returns an agent of :class:`halffold.agents.Agent`. With
``jobs > 1`` it must be importable (a module-level function), since the folds run in other
processes. ``halffold bench`` is the same from the shell (:mod:`halffold.bench`).
"""

from __future__ import annotations

import tempfile
from collections.abc import Callable
from typing import Any

from halffold.agents.registry import register
from halffold.bench import runner
from halffold.bench.suite import TRACKS, folds, load_suite, track
from halffold.bench.summary import stats

__all__ = ["evaluate", "summary_of", "folds", "track", "load_suite", "TRACKS"]


def evaluate(
    agent: str | Callable[..., Any],
    *,
    track: str = "sim",
    folds: list[str] | None = None,
    out: str | None = None,
    jobs: int = 1,
    progress: bool = False,
    **config: Any,
) -> list[dict[str, Any]]:
    """Runs ``agent`` (a registered name or spec such as ``"oracle,candidates=10"``, or a factory)
    on the folds of ``track`` and returns their records; with ``out``, records are kept there and
    finished folds are not run again."""
    if callable(agent):
        entry = f"{agent.__module__}:{agent.__qualname__}"
        register(entry, agent, description="evaluate()")
        spec = runner.AgentSpec(label=getattr(agent, "__name__", entry), entry=entry, config=dict(config))
    else:
        spec = runner.parse_agent(agent)
        if config:
            spec = runner.AgentSpec(spec.label, spec.entry, {**spec.config, **config})
    todo = runner.tasks([spec], [track], folds)
    if out is None:
        with tempfile.TemporaryDirectory() as tmp:
            return runner.run(tmp, todo, jobs=jobs, quiet=not progress)
    runner.run(out, todo, jobs=jobs, quiet=not progress)
    from halffold.bench import records

    return [records.read(records.record_path(out, t.track, t.agent.label, t.fold["id"])) for t in todo]


def summary_of(results: list[dict[str, Any]]) -> dict[str, dict[str, float]]:
    """Cloth group -> statistics of the final IoU (``n``, ``mean``, ``std``, ``ci_low``, ``ci_high``, ...)."""
    groups: dict[str, list[float]] = {}
    for r in results:
        groups.setdefault(r["group"], []).append(r["final_iou"])
    return {g: stats(v) for g, v in groups.items()}
