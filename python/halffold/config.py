"""Configuration as plain data: TypedDicts that cross into Rust once, as JSON.

An env's config is a preset's full config (from Rust), deep-merged with ``config={...}`` and then
with the convenience kwargs (``cloth=``, ``randomize=``, ``max_steps=``). Unknown keys are caught
here, by the argument that carries them; the values are validated by the simulator, whose
:class:`~halffold.ConfigError` names the dotted field (``cloth.elastic``).
"""

from __future__ import annotations

import copy
import json
import math
from collections.abc import Mapping
from typing import Any, TypedDict

from halffold import _core
from halffold.exceptions import ConfigError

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
    "reset_options_json",
    "default_perception",
    "perception_json",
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
GEOMETRY_FIELDS = frozenset({"width", "height", "resolution", "polygon", "thickness", "self_collision"})

_RESET_CLOTH_FIELDS = frozenset(PhysicsOverrides.__annotations__)
_POSE_FIELDS = frozenset(PoseConfig.__annotations__)


def preset(name: str = "default") -> EnvConfig:
    """The full config of a preset (every field filled in)."""
    if not isinstance(name, str) or name not in PRESETS:
        raise ConfigError(f"preset must be one of {list(PRESETS)}, got {name!r}", field="preset")
    config: EnvConfig = json.loads(_core.preset_json(name))
    return config


def _merge(base: dict[str, Any], override: Mapping[str, Any], path: str) -> None:
    if not isinstance(override, Mapping):
        raise ConfigError(f"{path} must be a dict, got {type(override).__name__}", field=path)
    for key, value in override.items():
        where = f"{path}.{key}" if path else str(key)
        if key not in base:
            raise ConfigError(
                f"{where}: unknown field {key!r}; expected one of {sorted(base)}", field=where
            )
        if isinstance(base[key], dict):
            _merge(base[key], value, where)
        else:
            _check_finite(value, where)
            base[key] = copy.deepcopy(value)


def _check_finite(value: Any, where: str) -> None:
    """JSON has no NaN or infinity: name the field here rather than fail to parse later."""
    if isinstance(value, float) and not math.isfinite(value):
        raise ConfigError(f"{where} must be finite, got {value}", field=where)
    if isinstance(value, (list, tuple)):
        for i, v in enumerate(value):
            _check_finite(v, f"{where}[{i}]")


def build_config(
    *,
    preset_name: str = "default",
    config: Mapping[str, Any] | None = None,
    cloth: Mapping[str, Any] | None = None,
    randomize: bool = False,
    max_steps: int | None = None,
) -> EnvConfig:
    """The env's full config: ``preset_name``'s, then ``config``, then the convenience kwargs.

    Raises:
        ConfigError: a kwarg of the wrong type or an unknown key (its ``field`` names it).
    """
    merged: dict[str, Any] = dict(preset(preset_name))
    if config is not None:
        _merge(merged, config, "config")
    if cloth is not None:
        _merge(merged["cloth"], cloth, "cloth")
    if not isinstance(randomize, bool):
        raise ConfigError(f"randomize must be a bool, got {randomize!r}", field="randomize")
    if randomize:
        merged["randomize"]["enabled"] = True
    if max_steps is not None:
        if isinstance(max_steps, bool) or not isinstance(max_steps, int):
            raise ConfigError(f"max_steps must be an int, got {max_steps!r}", field="max_steps")
        if max_steps < 1:
            raise ConfigError(f"max_steps must be >= 1, got {max_steps}", field="max_steps")
        merged["task"]["max_steps"] = max_steps
    # The simulator validates every value (and names the dotted field on error).
    validated: EnvConfig = json.loads(_core.validate_config(json.dumps(merged)))
    return validated


def reset_options_json(options: Mapping[str, Any] | None) -> str | None:
    """Checks ``reset(options=...)`` and turns it into the simulator's JSON (``None``: no options).

    Only physical parameters and the pose may change per episode; geometry fixes the spaces.
    """
    if options is None:
        return None
    if not isinstance(options, Mapping):
        raise ConfigError(f"options must be a dict, got {type(options).__name__}", field="options")
    unknown = set(options) - {"cloth", "pose"}
    if unknown:
        raise ConfigError(
            f"options: unknown key(s) {sorted(unknown)}; expected 'cloth' and/or 'pose'", field="options"
        )
    out: dict[str, Any] = {}
    cloth = options.get("cloth")
    if cloth is not None:
        if not isinstance(cloth, Mapping):
            raise ConfigError("options['cloth'] must be a dict", field="options.cloth")
        geometry = sorted(set(cloth) & GEOMETRY_FIELDS)
        if geometry:
            raise ConfigError(
                f"options['cloth'] cannot change the geometry ({', '.join(geometry)}) at reset: it fixes "
                "the observation space. Pass cloth={...} to gymnasium.make() instead.",
                field=f"options.cloth.{geometry[0]}",
            )
        bad = sorted(set(cloth) - _RESET_CLOTH_FIELDS)
        if bad:
            raise ConfigError(
                f"options['cloth']: unknown field(s) {bad}; expected any of {sorted(_RESET_CLOTH_FIELDS)}",
                field=f"options.cloth.{bad[0]}",
            )
        out["cloth"] = {k: _number(v, f"options.cloth.{k}") for k, v in cloth.items()}
    pose = options.get("pose")
    if pose is not None:
        if not isinstance(pose, Mapping):
            raise ConfigError("options['pose'] must be a dict", field="options.pose")
        bad = sorted(set(pose) - _POSE_FIELDS)
        if bad:
            raise ConfigError(
                f"options['pose']: unknown field(s) {bad}; expected any of {sorted(_POSE_FIELDS)}",
                field=f"options.pose.{bad[0]}",
            )
        p: dict[str, Any] = {}
        if "rotation" in pose:
            p["rotation"] = _number(pose["rotation"], "options.pose.rotation")
        if "translation" in pose:
            t = pose["translation"]
            try:
                tx, ty = (_number(x, "options.pose.translation") for x in t)
            except (TypeError, ValueError):
                raise ConfigError(
                    f"options.pose.translation must be two numbers, got {t!r}", field="options.pose.translation"
                ) from None
            p["translation"] = [tx, ty]
        out["pose"] = p
    return json.dumps(out)


def _number(value: Any, field: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ConfigError(f"{field} must be a finite number, got {value!r}", field=field)
    return float(value)


def default_perception() -> PerceptionConfig:
    """The default perception config (every field filled in)."""
    config: PerceptionConfig = json.loads(_core.perception_default_json())
    return config


def perception_json(perception: Mapping[str, Any] | None) -> str | None:
    """Checks ``perception=`` (unknown keys are caught here, naming ``perception.<key>``) and
    merges it onto the defaults, as the simulator's JSON; ``None`` stays None (the defaults).
    The values are validated by the simulator."""
    if perception is None:
        return None
    defaults: dict[str, Any] = dict(default_perception())
    merged = copy.deepcopy(defaults)
    # ``render.rgb`` is set by the mode; the other sections merge field by field.
    _merge(merged, perception, "perception")
    _check_types(defaults, perception, "perception")
    return json.dumps(merged)


def _check_types(defaults: Mapping[str, Any], override: Mapping[str, Any], path: str) -> None:
    """Names the field of a scalar of the wrong type (the simulator's parser would not)."""
    for key, value in override.items():
        where, default = f"{path}.{key}", defaults[key]
        if isinstance(default, Mapping):
            _check_types(default, value, where)
        elif isinstance(default, bool):
            if not isinstance(value, bool):
                raise ConfigError(f"{where} must be a bool, got {value!r}", field=where)
        elif isinstance(default, int):
            if isinstance(value, bool) or not isinstance(value, int):
                raise ConfigError(f"{where} must be an int, got {value!r}", field=where)
        elif isinstance(default, float):
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise ConfigError(f"{where} must be a number, got {value!r}", field=where)
