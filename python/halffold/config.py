"""Configuration as plain data. The TypedDicts describe the config for editors and type
checkers (a test keeps them equal to the simulator's fields); the config itself lives in Rust.

An env's arguments cross into Rust once, as JSON: there the preset's config is merged with
``config={...}`` and then with the convenience kwargs (``cloth=``, ``randomize=``,
``max_steps=``), parsed and validated once; a :class:`~halffold.ConfigError` names the dotted
field (``cloth.elastic``) or the argument.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from typing import Any, TypedDict, cast

import numpy as np

from halffold import _core

__all__ = [
    "ClothConfig",
    "PoseConfig",
    "SimConfig",
    "TaskConfig",
    "JitterConfig",
    "RandomizeConfig",
    "EnvConfig",
    "PhysicsOverrides",
    "ResetOptions",
    "PerceptionConfig",
    "PRESETS",
    "GEOMETRY_FIELDS",
    "preset",
    "build_config",
    "default_perception",
    "to_json",
]


class ClothConfig(TypedDict, total=False):
    """The cloth (``cloth=`` of ``gymnasium.make``). Units: metres, kg, N/m."""

    width: float  #: extent along x, m (0.20)
    height: float  #: extent along y, m (0.20)
    resolution: int  #: particles along x (25)
    polygon: list[tuple[float, float]] | None  #: outline in the cloth frame (None: rectangle)
    mass: float  #: total mass, kg
    elastic: float  #: structural/shear stiffness, N/m (40)
    bending: float  #: bending stiffness, N/m (60)
    damping: float  #: spring damping, N s/m
    friction: float  #: cloth-cloth friction (1.5)
    table_friction: float  #: cloth-table friction (1.0)
    thickness: float  #: contact diameter / spacing (0.9)
    self_collision: bool  #: layers collide (True)
    prefold_x: float | None  #: start pre-folded: the part beyond this x lies mirrored on the rest (None: flat)


class PoseConfig(TypedDict, total=False):
    """Where the cloth lies at reset."""

    rotation: float  #: degrees about the table normal
    translation: tuple[float, float]  #: metres


class SimConfig(TypedDict, total=False):
    """Solver settings."""

    dt: float
    substeps: int
    gravity: float
    air_damping: float


class TaskConfig(TypedDict, total=False):
    """The half-fold task."""

    pick: tuple[float, float]
    place: tuple[float, float]
    action_norm: float  #: v, metres per action (0.03)
    action_time: float
    lift: float
    min_gripper_z: float
    workspace: list[tuple[float, float]]
    place_tolerance: float
    max_steps: int  #: the step limit (25)
    settle_time: float


class JitterConfig(TypedDict, total=False):
    """Small random perturbation of the initial pose (off by default)."""

    translation: float
    rotation: float


class RandomizeConfig(TypedDict, total=False):
    """The paper's per-reset variations (``randomize=True`` sets ``enabled``)."""

    enabled: bool
    elastic: tuple[float, float]
    bending: tuple[float, float]
    rotation: float


class EnvConfig(TypedDict, total=False):
    """The whole simulator config (``config=`` of ``gymnasium.make``)."""

    cloth: ClothConfig
    pose: PoseConfig
    sim: SimConfig
    task: TaskConfig
    jitter: JitterConfig
    randomize: RandomizeConfig


class PhysicsOverrides(TypedDict, total=False):
    """Physical parameters a reset may change (``options={"cloth": {...}}``)."""

    elastic: float
    bending: float
    mass: float
    damping: float
    friction: float
    table_friction: float


class ResetOptions(TypedDict, total=False):
    """``reset(options=...)``: overrides for one episode."""

    cloth: PhysicsOverrides
    pose: PoseConfig


class PerceptionConfig(TypedDict, total=False):
    """The camera observation (``perception=`` of ``gymnasium.make``, camera obs modes only).

    Missing fields take their defaults (:func:`default_perception`); the simulator checks every
    range and names the field on error (``perception.voxel_size``)."""

    cameras: list[dict[str, Any]]  #: 1 to 8 cameras: {intrinsics: {width, height, fx, fy, cx, cy}, eye, target, up}
    voxel_size: float  #: voxel side of the downsampling, m, [0, 0.1] (0.008; 0 keeps every pixel)
    depth_noise_std: float  #: Gaussian depth noise, m, [0, 0.05] (0)
    outlier_radius: float  #: neighbour radius of the outlier filter, m, (0, 0.1] (0.01)
    outlier_min_neighbours: int  #: fewer neighbours drop a point, 0..=64 (4; 0: no filter)
    max_points: int  #: M, size of the padded cloud, 1..=65536 (1024)
    label_noise: dict[str, float] | None  #: tracker errors {boundary_distance, flip_probability} (None)
    polygon_vertices: int | None  #: vertices of the t = 0 polygon fit (None: the cloth's)
    polygon_fit: dict[str, Any]  #: {cell, closing, refine}
    render: dict[str, Any]  #: {table_half_extent, gripper_radius}
    iou_cell: float  #: cell of the IoU estimate's grid, m, (0, 0.1] (0.01)


#: Names of the presets (``preset=`` of ``gymnasium.make``).
PRESETS: tuple[str, ...] = tuple(_core.PRESETS)

#: Cloth fields that fix the observation's shape: set them when making the env, not at reset.
GEOMETRY_FIELDS = frozenset(_core.GEOMETRY_FIELDS)


def preset(name: str = "default") -> EnvConfig:
    """The full config of a preset (every field filled in)."""
    config = cast(EnvConfig, _core.preset(name))
    return config


def default_perception() -> PerceptionConfig:
    """The default perception config (every field filled in)."""
    config = cast(PerceptionConfig, _core.perception_default())
    return config


def build_config(
    *,
    preset_name: str = "default",
    config: Mapping[str, Any] | None = None,
    cloth: Mapping[str, Any] | None = None,
    randomize: bool = False,
    max_steps: int | None = None,
) -> EnvConfig:
    """The full config an env of these arguments runs with (merged and validated by the
    simulator, as ``gymnasium.make`` does).

    Raises:
        ConfigError: an argument or field of the wrong type, unknown or out of range.
    """
    args = {"preset": preset_name, "config": config, "cloth": cloth, "randomize": randomize, "max_steps": max_steps}
    full = cast(EnvConfig, _core.Env(to_json(args)).config)
    return full


def to_json(value: Any) -> str:
    """``value`` as the simulator's JSON: numpy values become plain ones and non-finite floats
    the strings ``"NaN"``/``"Infinity"`` (JSON has no NaN), which the simulator reports as not
    finite, naming the field."""
    return json.dumps(_plain(value))


def _plain(value: Any) -> Any:
    if isinstance(value, Mapping):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple, np.ndarray)):
        return [_plain(v) for v in value]
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return "NaN" if math.isnan(value) else ("Infinity" if value > 0 else "-Infinity")
    return value
