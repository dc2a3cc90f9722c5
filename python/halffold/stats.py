"""The one place final-IoU statistics are computed (the bench, its leaderboard, RL evaluation): over a set of folds, the mean, the sample standard deviation
(``ddof=1``) and a 95% percentile bootstrap interval of the mean (10,000 resamples of the folds,
numpy ``default_rng(0)``, so the same records give the same interval), and the success rate (final
IoU >= :data:`SUCCESS_IOU`, the threshold Rust's metric defines)."""

from __future__ import annotations

from typing import Any

import numpy as np

from halffold import _core

__all__ = [
    "BOOTSTRAP_RESAMPLES",
    "SUCCESS_IOU",
    "bootstrap_interval",
    "cluster_bootstrap_interval",
    "stats",
    "success_rate",
]

#: A fold succeeds when its final IoU reaches this (``_core.SUCCESS_IOU``).
SUCCESS_IOU: float = float(_core.SUCCESS_IOU)

BOOTSTRAP_RESAMPLES = 10_000


def bootstrap_interval(
    values: Any, *, level: float = 0.95, resamples: int = BOOTSTRAP_RESAMPLES, seed: int = 0
) -> tuple[float, float]:
    """Percentile bootstrap interval of the mean of ``values``."""
    x = np.asarray(values, dtype=np.float64)
    idx = np.random.default_rng(seed).integers(0, len(x), size=(resamples, len(x)))
    return _percentiles(x[idx].mean(axis=1), level)


def cluster_bootstrap_interval(
    values: Any,
    clusters: Any,
    *,
    denominators: Any = None,
    level: float = 0.95,
    resamples: int = BOOTSTRAP_RESAMPLES,
    seed: int = 0,
) -> tuple[float, float]:
    """Percentile bootstrap interval of the mean of ``values`` that come in correlated clusters
    (the control steps of one fold share its cloth and its plan): whole clusters are resampled,
    and each resample's mean is over all the values of the clusters it drew. With few clusters the
    interval is wide, as it should be; with one it is the mean itself. NaN for no values.

    With ``denominators`` (one per value) it is the interval of the ratio ``sum(values) /
    sum(denominators)`` instead (an error relative to another, over the same resampled clusters)."""
    x = np.asarray(values, dtype=np.float64)
    if len(x) == 0:
        return float("nan"), float("nan")
    _, which = np.unique(np.asarray(clusters), return_inverse=True)
    below = None if denominators is None else np.asarray(denominators, dtype=np.float64)
    if below is not None and below.shape != x.shape:
        raise ValueError(f"denominators: one per value ({x.shape}), got {below.shape}")
    sums, counts = np.bincount(which, weights=x), np.bincount(which, weights=below).astype(np.float64)
    idx = np.random.default_rng(seed).integers(0, len(sums), size=(resamples, len(sums)))
    return _percentiles(sums[idx].sum(axis=1) / counts[idx].sum(axis=1), level)


def _percentiles(means: np.ndarray, level: float) -> tuple[float, float]:
    """The central ``level`` interval of the resampled means."""
    tail = 100.0 * (1.0 - level) / 2.0
    low, high = np.percentile(means, [tail, 100.0 - tail])
    return float(low), float(high)


def stats(values: Any) -> dict[str, float]:
    """``n``, ``mean``, ``std`` (ddof = 1; 0 for one value), ``ci_low``, ``ci_high``, ``min``, ``max``."""
    x = np.asarray(values, dtype=np.float64)
    low, high = bootstrap_interval(x)
    return {
        "n": int(len(x)),
        "mean": float(x.mean()),
        "std": float(x.std(ddof=1)) if len(x) > 1 else 0.0,
        "ci_low": low,
        "ci_high": high,
        "min": float(x.min()),
        "max": float(x.max()),
    }


def success_rate(values: Any) -> float:
    """The fraction of ``values`` (final IoUs) at or above :data:`SUCCESS_IOU`."""
    return float(np.mean(np.asarray(values, dtype=np.float64) >= SUCCESS_IOU))
