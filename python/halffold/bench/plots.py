"""The summary's figures (matplotlib, imported lazily): Table I's bars, the horizon curve and the
ablation chart. Each takes the summary's rows (:func:`halffold.bench.summary.rows`)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from halffold.bench.suite import GROUPS

__all__ = ["table1", "horizon", "ablations", "pooled", "horizon_families", "DEFAULT_HORIZON"]

#: The planner's horizon when an agent's spec does not set one (the paper's H = 12).
DEFAULT_HORIZON = 12


def _pyplot() -> Any:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _errors(got: list[dict[str, Any]]) -> np.ndarray:
    return np.array([[r["mean"] - r["ci_low"] for r in got], [r["ci_high"] - r["mean"] for r in got]])


def table1(table: list[dict[str, Any]], path: Path, titles: dict[str, str]) -> None:
    """One panel per track: each agent's mean final IoU per cloth group, 95% bootstrap intervals,
    the paper's means as diamonds."""
    plt = _pyplot()
    tracks = list(dict.fromkeys(r["track"] for r in table))
    fig, axes = plt.subplots(1, len(tracks), figsize=(7 * len(tracks), 4), squeeze=False)
    for ax, track in zip(axes[0], tracks):
        sub = [r for r in table if r["track"] == track]
        agents = list(dict.fromkeys(r["agent"] for r in sub))
        groups = [g for g in GROUPS if any(r["group"] == g for r in sub)]
        x = np.arange(len(agents))
        width = 0.8 / len(groups)
        for k, group in enumerate(groups):
            pick = {r["agent"]: r for r in sub if r["group"] == group}
            pos = [x[i] + (k - (len(groups) - 1) / 2) * width for i, a in enumerate(agents) if a in pick]
            got = [pick[a] for a in agents if a in pick]
            ax.bar(pos, [r["mean"] for r in got], width, yerr=_errors(got), capsize=3, label=titles.get(group, group))
            paper = [(p, r["paper_mean"]) for p, r in zip(pos, got) if r["paper_mean"] is not None]
            if paper:
                ax.scatter(*zip(*paper), marker="D", s=22, color="black", zorder=3, label="paper" if k == 0 else None)
        ax.set_xticks(x, agents, rotation=20, ha="right", fontsize=7)
        ax.set_ylim(0, 1)
        ax.set_ylabel("final IoU (95% bootstrap interval)")
        ax.set_title(f"track {track}")
        ax.legend(loc="upper left", fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def pooled(records: list[dict[str, Any]]) -> dict[str, dict[str, Any]]:
    """Agent label -> the statistics of its final IoUs over every fold it ran (all groups)."""
    from halffold.stats import stats

    by_agent: dict[str, list[float]] = {}
    for r in records:
        by_agent.setdefault(r["agent"], []).append(r["final_iou"])
    return {agent: dict(stats(values), agent=agent) for agent, values in by_agent.items()}


def horizon_families(records: list[dict[str, Any]]) -> dict[str, dict[int, str]]:
    """Agents that differ only in ``horizon``: family (the spec without it) -> H -> label. Only
    families with at least two horizons."""
    families: dict[str, dict[int, str]] = {}
    for r in records:
        config = dict(r["agent_config"])
        h = int(config.pop("horizon", DEFAULT_HORIZON))
        key = ",".join([r["entry"], *(f"{k}={v}" for k, v in sorted(config.items()))])
        families.setdefault(key, {})[h] = r["agent"]
    return {k: dict(sorted(v.items())) for k, v in families.items() if len(v) > 1}


def horizon(stats: dict[str, dict[str, Any]], families: dict[str, dict[int, str]], path: Path) -> None:
    """Final IoU (all folds pooled, :func:`pooled`; 95% bootstrap interval) against the planner's
    horizon H, one line per family of :func:`horizon_families`."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(5.5, 3.8))
    for family, by_h in families.items():
        hs = list(by_h)
        got = [stats[by_h[h]] for h in hs]
        ax.errorbar(hs, [r["mean"] for r in got], yerr=_errors(got), marker="o", capsize=3, label=family)
    ax.set_xlabel("horizon H (actions)")
    ax.set_ylabel("final IoU (95% bootstrap interval)")
    ax.set_ylim(0, 1)
    ax.legend(fontsize=7, loc="lower right")
    ax.set_title("horizon sweep")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def ablations(stats: dict[str, dict[str, Any]], path: Path, agents: list[str]) -> None:
    """Horizontal bars: every agent's final IoU (all folds pooled, :func:`pooled`), in ``agents``' order."""
    plt = _pyplot()
    got = [stats[a] for a in agents if a in stats][::-1]
    fig, ax = plt.subplots(figsize=(7, 0.32 * len(got) + 1.2))
    y = np.arange(len(got))
    ax.barh(y, [r["mean"] for r in got], xerr=_errors(got), capsize=3, color="tab:blue")
    ax.set_yticks(y, [r["agent"] for r in got], fontsize=7)
    ax.set_xlim(0, 1)
    ax.set_xlabel("final IoU, all folds (95% bootstrap interval)")
    ax.set_title("ablations")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
