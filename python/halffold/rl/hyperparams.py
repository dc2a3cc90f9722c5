"""The shipped hyperparameters of ``halffold rl train`` (rl-baselines3-zoo style: one JSON file per
algorithm in ``halffold/rl/hyperparams/``, keyed by env id), and their conversion to SB3 kwargs.

A file holds the algorithm's constructor kwargs, ``policy_kwargs`` (``activation_fn`` as a name:
``"relu"``, ``"tanh"``, ...; ``features_extractor_class`` as a name too: ``"pointnet"``, the PointNet++
extractor of :mod:`halffold.rl.features`, with its ``features_extractor_kwargs``) and a few keys of the zoo that are not constructor kwargs:
``n_timesteps`` and ``n_envs`` (the defaults of ``--steps`` and ``--envs``) and, for TD3 and DDPG,
``noise_type`` (``"normal"``) with ``noise_std`` (the exploration noise, in [-1, 1] action units).
"""

from __future__ import annotations

import copy
import inspect
import json
from importlib import resources
from typing import Any

import numpy as np

__all__ = ["ALGOS", "ENV_ID", "META_KEYS", "POLICIES", "load", "apply_overrides", "sb3_kwargs", "invalid_keys"]

ENV_ID = "HalfFold-v0"
#: Algorithms of ``halffold rl train``.
ALGOS = ("sac", "td3", "ppo", "ddpg")
#: Keys of a hyperparameter file that are not constructor kwargs of the algorithm.
META_KEYS = frozenset({"n_timesteps", "n_envs", "noise_type", "noise_std"})
#: The SB3 policy of each observation mode.
POLICIES = {"particles": "MultiInputPolicy", "particles_flat": "MlpPolicy"}

_ACTIVATIONS = ("relu", "tanh", "elu", "leaky_relu", "gelu", "silu")
#: The features extractors that ``policy_kwargs.features_extractor_class`` can name (their classes
#: are in :data:`halffold.rl.features.FEATURES_EXTRACTORS`, imported only when used).
FEATURES_EXTRACTORS = ("pointnet",)


def algo_class(algo: str) -> Any:
    """The SB3 class of ``algo``."""
    import stable_baselines3 as sb3

    if algo not in ALGOS:
        raise ValueError(f"unknown algorithm {algo!r}; choose from {', '.join(ALGOS)}")
    return getattr(sb3, algo.upper())


def load(algo: str, env_id: str = ENV_ID) -> dict[str, Any]:
    """The shipped hyperparameters of ``algo`` for ``env_id`` (JSON form, a fresh copy)."""
    if algo not in ALGOS:
        raise ValueError(f"unknown algorithm {algo!r}; choose from {', '.join(ALGOS)}")
    text = resources.files("halffold.rl").joinpath("hyperparams").joinpath(f"{algo}.json").read_text()
    table = json.loads(text)
    if env_id not in table:
        raise KeyError(f"hyperparams/{algo}.json has no entry for {env_id!r}")
    return copy.deepcopy(table[env_id])


def _parse_value(text: str) -> Any:
    try:
        return json.loads(text)
    except json.JSONDecodeError:
        return text


def apply_overrides(hp: dict[str, Any], overrides: list[str]) -> dict[str, Any]:
    """``hp`` with ``KEY=VALUE`` overrides (VALUE read as JSON, else a string; ``policy_kwargs.KEY``
    sets one policy kwarg)."""
    out = copy.deepcopy(hp)
    for item in overrides:
        key, sep, value = item.partition("=")
        if not sep or not key:
            raise ValueError(f"a hyperparameter override is KEY=VALUE, got {item!r}")
        *parents, leaf = key.split(".")
        node = out
        for p in parents:
            node = node.setdefault(p, {})
        node[leaf] = _parse_value(value)
    return out


def _activation(name: str) -> Any:
    import torch.nn as nn

    classes = {
        "relu": nn.ReLU,
        "tanh": nn.Tanh,
        "elu": nn.ELU,
        "leaky_relu": nn.LeakyReLU,
        "gelu": nn.GELU,
        "silu": nn.SiLU,
    }
    if name not in classes:
        raise ValueError(f"activation_fn must be one of {', '.join(_ACTIVATIONS)}, got {name!r}")
    return classes[name]


def _features_extractor(name: Any) -> Any:
    if not isinstance(name, str) or name not in FEATURES_EXTRACTORS:
        raise ValueError(
            f"policy_kwargs.features_extractor_class must be one of {', '.join(FEATURES_EXTRACTORS)}, got {name!r}"
        )
    from halffold.rl.features import FEATURES_EXTRACTORS as classes

    return classes[name]


def sb3_kwargs(hp: dict[str, Any]) -> dict[str, Any]:
    """The constructor kwargs of the algorithm for the JSON form ``hp`` (meta keys dropped, the
    activation and the features extractor resolved, the action noise built)."""
    kwargs = {k: copy.deepcopy(v) for k, v in hp.items() if k not in META_KEYS}
    policy_kwargs = kwargs.get("policy_kwargs")
    if policy_kwargs and isinstance(policy_kwargs.get("activation_fn"), str):
        policy_kwargs["activation_fn"] = _activation(policy_kwargs["activation_fn"])
    if policy_kwargs and "features_extractor_class" in policy_kwargs:
        policy_kwargs["features_extractor_class"] = _features_extractor(policy_kwargs["features_extractor_class"])
    noise = hp.get("noise_type")
    if noise is not None:
        from stable_baselines3.common.noise import NormalActionNoise

        if noise != "normal":
            raise ValueError(f"noise_type must be 'normal', got {noise!r}")
        std = float(hp.get("noise_std", 0.1))
        kwargs["action_noise"] = NormalActionNoise(np.zeros(3), np.full(3, std))
    return kwargs


def invalid_keys(algo: str, hp: dict[str, Any], obs_mode: str = "particles") -> list[str]:
    """The keys of ``hp`` that are not kwargs of the algorithm's constructor or of its policy (nor,
    for a named features extractor, of the extractor)."""
    cls = algo_class(algo)
    allowed = set(inspect.signature(cls.__init__).parameters) - {"self", "policy", "env"}
    bad = [k for k in hp if k not in META_KEYS and k not in allowed]
    policy_cls = cls.policy_aliases[POLICIES[obs_mode]]
    policy_allowed = set(inspect.signature(policy_cls.__init__).parameters) - {
        "self",
        "observation_space",
        "action_space",
        "lr_schedule",
    }
    policy_kwargs = hp.get("policy_kwargs", {})
    bad += [f"policy_kwargs.{k}" for k in policy_kwargs if k not in policy_allowed]
    name = policy_kwargs.get("features_extractor_class")
    if isinstance(name, str) and name in FEATURES_EXTRACTORS:
        extractor = _features_extractor(name)
        extractor_allowed = set(inspect.signature(extractor.__init__).parameters) - {"self", "observation_space"}
        bad += [
            f"policy_kwargs.features_extractor_kwargs.{k}"
            for k in policy_kwargs.get("features_extractor_kwargs", {})
            if k not in extractor_allowed
        ]
    if "noise_std" in hp and "noise_type" not in hp:
        bad.append("noise_std")
    return bad
