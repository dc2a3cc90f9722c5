"""AdaFold's agents as registry entries (``halffold.agents`` entry points in ``pyproject.toml``).

Importing this module imports no torch: each factory loads :mod:`halffold.learn.agents` at its
first call, and each check only looks for the checkpoint file.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

from halffold.agents.registry import AgentUnavailable, Entry

__all__ = ["CHECKPOINTS", "checkpoint_path", "members", "ADAFOLD", "ADAFOLD_OL", "ADAFOLD_NL"]

#: The checkpoints shipped inside the package: ``small`` (``halffold train --size small`` on the
#: paper's dataset, the Table I row), ``small-nl`` (with ``--no-labels``), ``small-v2`` (``small``
#: fine-tuned with windows to the trajectory's end on the paper's dataset and on-policy data of the
#: tuned fixed shape, docs/BENCHMARKS.md "The ranking benchmark"), ``small-v3`` (``small-v2``
#: fine-tuned with the group loss on AdaFold's own candidates as well: ``collect --policy adafold
#: --branches 8``, ``train --group-loss 3``), ``small-v4`` (the same run's best epoch after two more
#: sittings at a lower learning rate, the second with ``small-v3``'s own candidates at covariance 0.111:
#: the single model that ranks the warm-started candidates best, docs/BENCHMARKS.md round 9),
#: ``multi-cloth`` (``small-v2`` fine-tuned the same way on random cloths as well: ``collect
#: --randomize``, beyond the paper's one-cloth protocol), ``cloth-z`` (trained from scratch on the same
#: data with no g_ψ and the cloth reader: z is the cloth read from the first frame and nothing else,
#: docs/BENCHMARKS.md "z as the cloth alone"). ``model=NAME`` picks one.
CHECKPOINTS: dict[str, Path] = {
    name: Path(__file__).resolve().parent / "checkpoints" / f"{name}.safetensors"
    for name in ("small", "small-nl", "small-v2", "small-v3", "small-v4", "multi-cloth", "cloth-z")
}


def checkpoint_path(model: Any, default: str) -> Path:
    """The checkpoint file of a ``model`` setting: a shipped name, a path, or None (``default``)."""
    if model is None:
        return CHECKPOINTS[default]
    return CHECKPOINTS.get(str(model), Path(str(model)))


def members(model: Any) -> list[Any]:
    """The models of a ``model`` setting: one model, a list of them (an ensemble), or a string
    naming several joined by ``+`` (``small-v3+runs/a/model.safetensors``), each a shipped name
    or a path; a string that names an existing file is one path, ``+`` or not."""
    if isinstance(model, (list, tuple)):
        if not model:
            raise ValueError("an ensemble needs at least one model")
        return list(model)
    if isinstance(model, str) and "+" in model and not Path(model).exists():
        parts = model.split("+")
        if not all(parts):
            raise ValueError(f"model {model!r}: an ensemble is NAME+NAME+..., with no empty member")
        return parts
    return [model]


def _checkpoints(config: dict[str, Any], default: str) -> list[Path]:
    return [checkpoint_path(m, default) for m in members(config.get("model"))]


def _check(name: str, default: str) -> Callable[[dict[str, Any]], str | None]:
    def check(config: dict[str, Any]) -> str | None:
        try:
            import torch  # noqa: F401
        except ImportError as err:
            return f"{name} needs the learn extra: pip install halffold[learn] ({err})"
        try:
            paths = _checkpoints(config, default)
        except ValueError as err:
            return str(err)
        for path in paths:
            if not path.exists():
                return (
                    f"{name} needs a trained checkpoint and {path} is missing: train one with "
                    f"`halffold train` and pass it with --agents '{name},model=PATH'"
                )
        return None

    return check


def _factory(name: str, cls: str, default: str) -> Callable[..., Any]:
    def factory(env: Any, seed: int, **config: Any) -> Any:
        reason = _check(name, default)(config)
        if reason:
            raise AgentUnavailable(reason)
        from halffold.learn import agents

        # One torch thread unless told otherwise: the folds are the parallelism, and two intra-op
        # threads made a fold ~4x costlier in CPU on the shared 2-core machine (same results).
        config.setdefault("threads", 1)
        if config.get("model") is not None:
            config["model"] = [str(checkpoint_path(m, default)) for m in members(config["model"])]  # one or more
        return getattr(agents, cls)(env, seed=seed, **config)

    return factory


#: What changes AdaFold's compute, not what it is: the number of candidates (the quick and
#: generalization presets run the paper's AdaFold with 30), torch's threads and compilation (the
#: same predictions).
BUDGET = frozenset({"candidates", "threads", "compile"})


def _entry(name: str, cls: str, default: str, row: str) -> Entry:
    return Entry(
        name,
        _factory(name, cls, default),
        # the paper's agent plans with the model its protocol trained, shipped as `default`
        papers_settings={"model": default},
        budget=BUDGET,
        description=f"{row}: MPPI on the learned model (settings: model=PATH or PATH+PATH, candidates, threads, ...)",
        paper=row,
        check=_check(name, default),
    )


ADAFOLD = _entry("adafold", "AdaFold", "small", "AdaFold")
ADAFOLD_OL = _entry("adafold-ol", "AdaFoldOL", "small", "AdaFold-OL")
ADAFOLD_NL = _entry("adafold-nl", "AdaFoldNL", "small-nl", "AdaFold-NL")
