"""The learning curve of ``halffold rl train``: mean final IoU on the fixed evaluation seeds
against env steps, as a PNG (matplotlib, headless)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

__all__ = ["plot_curve"]


def plot_curve(
    curve: Sequence[Mapping[str, float]], path: str | Path, title: str, references: Mapping[str, float] | None = None
) -> Path:
    """Plots ``curve`` (rows with ``timesteps``, ``mean_final_iou``, ``std_final_iou``) to ``path``;
    ``references`` draws a dashed line per named final IoU (e.g. other agents)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    steps = np.array([r["timesteps"] for r in curve], float)
    mean = np.array([r["mean_final_iou"] for r in curve], float)
    std = np.array([r["std_final_iou"] for r in curve], float)
    fig, ax = plt.subplots(figsize=(6, 4), dpi=120)
    ax.plot(steps, mean, marker="o", label="policy (deterministic)")
    ax.fill_between(steps, mean - std, mean + std, alpha=0.2)
    for i, (name, value) in enumerate((references or {}).items()):
        ax.axhline(value, linestyle=("--", ":", "-.")[i % 3], color=f"C{i + 1}", label=name)
    ax.set_xlabel("env steps")
    ax.set_ylabel("mean final IoU (fixed eval seeds)")
    ax.set_ylim(0, 1)
    ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend(loc="upper left")
    fig.tight_layout()
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out)
    plt.close(fig)
    return out
