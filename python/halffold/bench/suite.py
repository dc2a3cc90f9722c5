"""The frozen evaluation suite: every fold of every track, fixed once and published as data.

On a deterministic simulator only two things vary between a method's folds: the initial jitter
(3 mm / 3 degrees of the cloth's pose, drawn from the reset seed) and the agent's own seed. A fold
fixes both, with its cloth (``elastic``, ``bending``) and its nominal pose; the data live in
``suite-<ENV_VERSION>.json`` next to this module and are versioned with
:data:`halffold._core.ENV_VERSION`: a change of physics bumps the version and the file.

Tracks (named configs of the env):

- ``sim``: the paper's Table I. 20 folds on the training cloth (elastic 40, bending 60: the
  simulator's default cloth), and 10 cloths drawn once from the paper's range (``[20, 100]``,
  ``_core.PAPER_VARIATIONS``) with numpy ``default_rng(CLOTH_SEED)``, rounded to 0.1 N/m, with 2
  folds each. They are published data: ``env/src/variation.rs``, the simulator's one sampler of
  random cloths, draws other values from the same range, so drawing them with it would change
  the suite.
- ``camera``: the same folds, the agents observing the labelled camera cloud
  (``obs_mode="camera"``) of both cameras of the default pair.
- The perception tracks (the paper's perception table: the IoU estimate's error per
  representation and camera set-up), the same folds again: ``camera-front`` and ``camera-back``
  (labelled cloud of camera 0, the place side, or camera 1, the pick side, of the default pair
  alone), and ``camera-nolabel``, ``camera-nolabel-front``, ``camera-nolabel-back``
  (``obs_mode="camera_nolabel"``: no semantics, the estimate splits the cloud at the fold line)
  with both cameras, Front and Back. :data:`PERCEPTION_TRACKS` names each one's cell. The camera
  tracks' records carry the estimate's error (``perception``, :mod:`halffold.bench.runner`).
- ``heldout``: the ``sim`` track's configuration on folds no row was chosen on: 20 folds of the
  training cloth with other reset seeds, and 10 other cloths from the same range (drawn with
  ``HELDOUT_CLOTH_SEED``), 2 folds each. A configuration picked by its score on ``sim`` (a
  covariance, a model among several) is run once here: a gain that holds on ``sim`` but not on
  ``heldout`` was the selection's, not the method's.
- ``generalization``: the paper's variations, on the training cloth: 10 poses with the cloth
  rotated by -45, -35, ..., 45 degrees (group ``pose``); the paper's three sizes, rectangles of
  20 x 30, 17 x 25 and 28 x 20 cm, 2 folds each (group ``size``); a pair of pants (the 7-vertex
  outline of ``pants_outline`` in the simulator, ``_core.PANTS_OUTLINE``, folded from the waist's
  corner to the hem of a leg), 2 folds (group ``pants``); one leg of those pants, folded along its length, 2 folds
  (group ``pants-leg``); and the pants pre-folded along their seam, the right leg lying on the
  left (``cloth.prefold_x = 0``: two layers, standing in for the paper's pants with both legs
  pre-folded), 2 folds (group ``pants-prefolded``). A fold whose cloth has another geometry
  carries it in ``env`` (``gym.make`` kwargs: the geometry fixes the observation space).

``python -m halffold.bench.suite`` rewrites the data file from :func:`build_suite`; the tests
check that the file and the generator agree.

History of suite version 1: the perception, generalization and heldout tracks were added later
(the ``sim`` and ``camera`` tracks and their folds unchanged, so the version was not bumped).
"""

from __future__ import annotations

import json
from functools import cache
from pathlib import Path
from typing import Any

import numpy as np

from halffold import _core

__all__ = [
    "SUITE_VERSION",
    "TRAINING_CLOTH",
    "CLOTH_SEED",
    "HELDOUT_CLOTH_SEED",
    "JITTER",
    "TRACKS",
    "TABLE1_TRACKS",
    "PERCEPTION_TRACKS",
    "GROUPS",
    "build_suite",
    "load_suite",
    "suite_path",
    "track",
    "folds",
    "env_kwargs",
]

#: Bumped when a published fold changes for the same env version (a new track is no change to
#: the others: their records stay comparable).
SUITE_VERSION = 1
#: The paper's training cloth (N/m): the simulator's default cloth.
TRAINING_CLOTH = {key: _core.preset("default")["cloth"][key] for key in ("elastic", "bending")}
#: The seed of the 10 random cloths (numpy ``default_rng``; the cloths of round 2's AdaFold evaluation).
CLOTH_SEED = 2024
#: The seed of the heldout track's 10 cloths.
HELDOUT_CLOTH_SEED = 2025
#: The initial jitter of every fold: metres and degrees, drawn from the reset seed.
JITTER = {"translation": 0.003, "rotation": 3.0}
#: Nominal pose of every fold of the sim and camera tracks.
POSE = {"rotation": 0.0, "translation": [0.0, 0.0]}
#: The cloth groups: the columns of Table I, then the generalization track's.
GROUPS = ("training", "random", "pose", "size", "pants", "pants-leg", "pants-prefolded")
#: Track name -> the env's kwargs besides the cloth (``gym.make("HalfFold-v0", **kwargs)``).
TRACKS: dict[str, dict[str, Any]] = {
    "sim": {"obs_mode": "particles", "config": {"jitter": JITTER}},
    "camera": {"obs_mode": "camera", "config": {"jitter": JITTER}},
    "heldout": {"obs_mode": "particles", "config": {"jitter": JITTER}},
    "generalization": {"obs_mode": "particles", "config": {"jitter": JITTER}},
}
#: The generalization track's variations (the paper's Section V, ``Variations::pose()`` and
#: ``Variations::size()`` of the simulator): 10 rotations across the pose set's +-45 degrees, and
#: the size set's rectangles (width x height, metres) by name (``"20x30"``: cm).
_POSE_MAX = _core.PAPER_VARIATIONS["pose"]["rotation"]
POSE_ROTATIONS = [-_POSE_MAX + 10.0 * k for k in range(10)]
SIZES = {f"{round(w * 100)}x{round(h * 100)}": (w, h) for w, h in _core.PAPER_VARIATIONS["size"]["sizes"]}
#: ``pants_outline()`` of the simulator (env/src/cloth.rs), metres, counter-clockwise.
PANTS_OUTLINE: list[list[float]] = _core.PANTS_OUTLINE
#: One leg of those pants, folded along its length: their left half (the vertices at x <= 0,
#: closed at the middle of the waist).
PANTS_LEG_OUTLINE = [v for v in PANTS_OUTLINE if v[0] <= 0.0] + [[0.0, PANTS_OUTLINE[0][1]]]
#: The range the random cloths' stiffnesses are drawn from (N/m, the paper's).
_STIFFNESS_LO, _STIFFNESS_HI = (float(x) for x in _core.PAPER_VARIATIONS["pose"]["elastic"])
#: The cameras of the perception tracks: camera 0 (Front) and camera 1 (Back) of the default pair.
_CAMERA_SETUPS = {"both": None, "front": [0], "back": [1]}
#: Perception track -> (representation, camera set-up): the cell of the perception table it fills.
PERCEPTION_TRACKS: dict[str, tuple[str, str]] = {}


def _perception_tracks() -> None:
    cameras = _core.perception_default()["cameras"]
    for mode, representation, prefix in (("camera", "labels", "camera"), ("camera_nolabel", "none", "camera-nolabel")):
        for setup, picks in _CAMERA_SETUPS.items():
            name = prefix if setup == "both" else f"{prefix}-{setup}"
            env: dict[str, Any] = {"obs_mode": mode, "config": {"jitter": JITTER}}
            if picks is not None:
                env["perception"] = {"cameras": [cameras[i] for i in picks]}
            if name in TRACKS:
                assert TRACKS[name] == env, name
            TRACKS[name] = env
            PERCEPTION_TRACKS[name] = (representation, setup)


_perception_tracks()
#: Table I's tracks: those on the sim folds (the generalization track has folds of its own).
TABLE1_TRACKS = tuple(name for name in TRACKS if name != "generalization")
_TRAINING_FOLDS = 20
_RANDOM_CLOTHS = 10
_FOLDS_PER_CLOTH = 2
_RANDOM_SEED0 = 1000  # reset seeds of the random-cloth folds: disjoint from the training folds'
_GENERALIZATION_SEED0 = 2000  # and those of the generalization folds
_HELDOUT_SEED0 = 3000  # and those of the heldout folds (the ranking benchmark's are 9000 and up)
_FOLDS_PER_SHAPE = 2


def _fold(
    fold_id: str,
    group: str,
    cloth_id: str,
    cloth: dict[str, float],
    seed: int,
    *,
    rotation: float = 0.0,
    env: dict[str, Any] | None = None,
) -> dict[str, Any]:
    fold = {
        "id": fold_id,
        "group": group,
        "cloth_id": cloth_id,
        "cloth": dict(cloth),
        "pose": dict(json.loads(json.dumps(POSE)), rotation=rotation),
        "jitter": dict(JITTER),
        "reset_seed": seed,
        "agent_seed": seed,
    }
    if env:
        fold["env"] = env
    return fold


def _generalization_folds() -> list[dict[str, Any]]:
    seeds = iter(range(_GENERALIZATION_SEED0, _GENERALIZATION_SEED0 + 100))
    folds = [
        _fold(f"pose-{k:02d}", "pose", "training", TRAINING_CLOTH, next(seeds), rotation=rot)
        for k, rot in enumerate(POSE_ROTATIONS)
    ]
    shapes: dict[str, dict[str, Any]] = {name: {"width": w, "height": h} for name, (w, h) in SIZES.items()}
    shapes["pants"] = {"polygon": PANTS_OUTLINE}
    # One leg, at the lattice spacing of the other cloths (13 particles across its 0.10 m).
    shapes["pants-leg"] = {"polygon": PANTS_LEG_OUTLINE, "resolution": 13}
    # Several layers: the pants start folded along their seam, the right leg over the left.
    shapes["pants-prefolded"] = {"polygon": PANTS_OUTLINE, "prefold_x": 0.0}
    for name, geometry in shapes.items():
        group = name if name.startswith("pants") else "size"
        for j in range(_FOLDS_PER_SHAPE):
            cloth_id = name if group != "size" else f"size-{name}"
            folds.append(
                _fold(f"{cloth_id}-{j}", group, cloth_id, TRAINING_CLOTH, next(seeds), env={"cloth": geometry})
            )
    return folds


def _table1_folds(train_seed0: int, random_seed0: int, cloth_seed: int, prefix: str = "") -> list[dict[str, Any]]:
    """Table I's shape: folds of the training cloth (reset seeds from ``train_seed0``), then
    random cloths of the paper's range drawn with ``cloth_seed``, 2 folds each (reset seeds from
    ``random_seed0``)."""
    folds = [
        _fold(f"{prefix}train-{i:02d}", "training", "training", TRAINING_CLOTH, train_seed0 + i)
        for i in range(_TRAINING_FOLDS)
    ]
    draws = np.random.default_rng(cloth_seed).uniform(_STIFFNESS_LO, _STIFFNESS_HI, (_RANDOM_CLOTHS, 2))
    for k, (e, b) in enumerate(draws):
        cloth = {"elastic": round(float(e), 1), "bending": round(float(b), 1)}
        for j in range(_FOLDS_PER_CLOTH):
            seed = random_seed0 + _FOLDS_PER_CLOTH * k + j
            folds.append(_fold(f"{prefix}cloth-{k:02d}-{j}", "random", f"{prefix}cloth-{k:02d}", cloth, seed))
    return folds


def build_suite() -> dict[str, Any]:
    """The suite as the generator defines it (what the data file holds)."""
    folds = _table1_folds(0, _RANDOM_SEED0, CLOTH_SEED)
    held = _table1_folds(_HELDOUT_SEED0, _HELDOUT_SEED0 + _TRAINING_FOLDS, HELDOUT_CLOTH_SEED, prefix="heldout-")
    own = {"generalization": _generalization_folds(), "heldout": held}
    return {
        "env_version": _core.ENV_VERSION,
        "suite_version": SUITE_VERSION,
        "cloth_seed": CLOTH_SEED,
        "tracks": {name: {"env": env, "folds": own.get(name, folds)} for name, env in TRACKS.items()},
    }


def suite_path(env_version: str | None = None) -> Path:
    """The data file of ``env_version`` (default: this build's)."""
    return Path(__file__).resolve().parent / f"suite-{env_version or _core.ENV_VERSION}.json"


@cache
def _load(path: str) -> str:
    return Path(path).read_text()


def load_suite() -> dict[str, Any]:
    """The published suite of this build's ``ENV_VERSION``; raises if there is none."""
    path = suite_path()
    if not path.exists():
        raise FileNotFoundError(
            f"no frozen suite for {_core.ENV_VERSION} ({path.name} is missing): results of this physics "
            "are not comparable with a published suite; write one with `python -m halffold.bench.suite`"
        )
    suite: dict[str, Any] = json.loads(_load(str(path)))
    if suite["env_version"] != _core.ENV_VERSION:
        raise ValueError(f"{path.name} holds {suite['env_version']}, this build is {_core.ENV_VERSION}")
    return suite


@cache
def _tracks(path: str) -> dict[str, Any]:
    """The tracks of the suite file, parsed once (reading a results directory asks per record)."""
    tracks: dict[str, Any] = load_suite()["tracks"]
    return tracks


def track(name: str) -> dict[str, Any]:
    """One track of the published suite: ``{"env": kwargs, "folds": [...]}`` (a copy)."""
    tracks = _tracks(str(suite_path()))
    if name not in tracks:
        raise KeyError(f"unknown track {name!r}; expected one of {sorted(tracks)}")
    return dict(tracks[name], name=name, folds=[dict(f) for f in tracks[name]["folds"]])


def folds(track_name: str, ids: list[str] | None = None) -> list[dict[str, Any]]:
    """The folds of a track, all of them or those of ``ids`` (in the suite's order)."""
    all_folds: list[dict[str, Any]] = track(track_name)["folds"]
    if ids is None:
        return all_folds
    unknown = set(ids) - {f["id"] for f in all_folds}
    if unknown:
        raise KeyError(f"unknown fold id(s) {sorted(unknown)} in track {track_name!r}")
    return [f for f in all_folds if f["id"] in set(ids)]


def env_kwargs(track_name: str, fold: dict[str, Any]) -> dict[str, Any]:
    """``gym.make`` kwargs for a fold of a track (the cloth itself goes in through the reset)."""
    kwargs = json.loads(json.dumps(track(track_name)["env"]))
    kwargs.setdefault("config", {})["jitter"] = dict(fold["jitter"])
    for key, value in fold.get("env", {}).items():  # the fold's own geometry
        kwargs[key] = dict(kwargs.get(key, {}), **value)
    return kwargs


def reset_options(fold: dict[str, Any]) -> dict[str, Any]:
    """The reset options of a fold: its cloth and its nominal pose."""
    return {
        "cloth": dict(fold["cloth"]),
        "pose": {"rotation": fold["pose"]["rotation"], "translation": list(fold["pose"]["translation"])},
    }


if __name__ == "__main__":
    out = suite_path()
    out.write_text(json.dumps(build_suite(), indent=1) + "\n")
    print(f"wrote {out}")
