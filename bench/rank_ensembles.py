"""Re-scores the recorded steps of ``halffold rank --record FILE`` with several models and their
ensembles, and measures what MPPI's weighted update makes of each model's costs.

    python bench/rank_ensembles.py runs/rank-small-v3.npz small-v3 runs/branches-group/model.safetensors \\
        runs/branches-group/last.safetensors small-v2 multi-cloth --ensemble 0,1,2 --ensemble 0,1,2,3,4

Per model (and per ensemble: the mean of its members' costs, or with ``--states`` also of their
predicted clouds) the warm-started steps' Spearman, top-10% hit rate and regret, as ``halffold rank
--rescore`` reports them, and the "MPPI pick": Σ_n w_n · (true final IoU of candidate n) minus the
candidates' mean, with w the MPPI weights at temperature λ, averaged over the steps at t > 0. It says
how much of the candidates' spread the plan's update would gain with these costs; the simulator's own
costs give the ceiling. Each row's Spearman and top-10% hit rate come with their 95% interval over
the folds, and with their paired difference from the first model's on the same steps (interval
over the folds as well: a fold's steps are not independent).
"""

from __future__ import annotations

import argparse

import numpy as np


def _pick_gain(steps: list, costs: list[np.ndarray], lam: float) -> float:
    from halffold.agents import mppi_weights  # the planner's own weights (Eq. 3)

    gains = [
        float(mppi_weights(c, lam) @ s.sim_final_iou - s.sim_final_iou.mean()) for s, c in zip(steps, costs) if s.t > 0
    ]
    return float(np.mean(gains))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("steps", help="a file of `halffold rank --record FILE`")
    parser.add_argument("models", nargs="+", help="shipped names or checkpoint paths")
    parser.add_argument("--ensemble", action="append", default=[], metavar="I,J,...", help="members by index")
    parser.add_argument("--states", action="store_true", help="also ensembles of the predicted clouds")
    parser.add_argument("--temperatures", default="0.001,0.003,0.01,0.03,0.1", help="λ values (comma-separated)")
    parser.add_argument("--threads", type=int, default=2, help="torch threads")
    args = parser.parse_args()

    import torch
    from halffold.learn import ranking
    from halffold.learn.agents import load_model
    from tqdm import tqdm

    torch.set_num_threads(args.threads)
    steps = ranking.load_steps(args.steps)
    uppers, costs = [], []
    for name in tqdm(args.models, desc="models", unit="model"):
        model = load_model(name)
        uppers.append([ranking.predict(model, s) for s in steps])
        costs.append([ranking.candidate_costs(u, s) for u, s in zip(uppers[-1], steps)])
    rows: dict[str, list[np.ndarray]] = dict(zip(args.models, costs))
    for spec in args.ensemble:
        members = [int(i) for i in spec.split(",")]
        label = " + ".join(args.models[i] for i in members)
        rows[f"mean cost of {label}"] = [np.mean([costs[i][k] for i in members], 0) for k in range(len(steps))]
        if args.states:
            rows[f"mean cloud of {label}"] = [
                ranking.candidate_costs(np.mean([uppers[i][k] for i in members], 0), s) for k, s in enumerate(steps)
            ]
    rows["the simulator's own cost"] = [s.sim_cost for s in steps]
    lams = [float(x) for x in args.temperatures.split(",")]
    first = args.models[0]
    print(
        f"| t > 0 | Spearman | top-10% hit | regret | Spearman against {first} | top-10% against {first} | "
        + " | ".join(f"MPPI pick, λ = {lam:g}" for lam in lams)
        + " |"
    )
    print("|---" * (6 + len(lams)) + "|")
    metrics = {
        label: [{"fold": s.fold, "t": s.t, **ranking.step_metrics(c, s)} for s, c in zip(steps, cs)]
        for label, cs in rows.items()
    }
    for label, cs in rows.items():
        m = ranking.summarize(metrics[label])["t > 0"]
        paired = [ranking.paired_difference(metrics[label], metrics[first], key) for key in ("spearman", "top10")]
        gains = " | ".join(f"{_pick_gain(steps, cs, lam):+.3f}" for lam in lams)
        print(
            f"| {label} | {m['spearman']:.2f} [{m['spearman_low']:.2f}, {m['spearman_high']:.2f}] "
            f"| {100 * m['top10']:.0f}% [{100 * m['top10_low']:.0f}%, {100 * m['top10_high']:.0f}%] "
            f"| {m['regret']:.3f} | {_signed(paired[0], 1, '.2f')} | {_signed(paired[1], 100, '.0f', '%')} | {gains} |"
        )


def _signed(d: dict[str, float], scale: float, fmt: str, unit: str = "") -> str:
    """A paired difference and its interval, e.g. ``+8% [-3%, +18%]``."""
    low, high = (format(scale * d[k], "+" + fmt) + unit for k in ("low", "high"))
    return f"{format(scale * d['difference'], '+' + fmt)}{unit} [{low}, {high}]"


if __name__ == "__main__":
    main()
