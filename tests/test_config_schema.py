"""The TypedDicts of ``halffold.config`` (for users' editors) match the simulator's config: a
field added on one side only fails here."""

from __future__ import annotations

import typing
from typing import Any

import halffold
import pytest
from halffold import config

SECTIONS = {
    "cloth": config.ClothConfig,
    "pose": config.PoseConfig,
    "sim": config.SimConfig,
    "task": config.TaskConfig,
    "jitter": config.JitterConfig,
    "randomize": config.RandomizeConfig,
}


def fields(typed_dict: Any) -> set[str]:
    return set(typing.get_type_hints(typed_dict))


@pytest.mark.parametrize("name", halffold.PRESETS)
def test_env_config_typed_dicts_match_the_simulator(name: str) -> None:
    full = config.preset(name)
    assert fields(config.EnvConfig) == set(full) == set(SECTIONS)
    for section, typed in SECTIONS.items():
        assert fields(typed) == set(full[section]), section


def test_perception_typed_dict_matches_the_simulator() -> None:
    assert fields(config.PerceptionConfig) == set(config.default_perception())


def test_reset_options_split_the_cloth_into_physics_and_geometry() -> None:
    physics, geometry = fields(config.PhysicsOverrides), set(config.GEOMETRY_FIELDS)
    assert not physics & geometry
    assert physics | geometry == set(config.preset()["cloth"])
    assert fields(config.ResetOptions) == {"cloth", "pose"}
