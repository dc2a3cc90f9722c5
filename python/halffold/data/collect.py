"""The AdaFold dataset: trajectories of the constrained random sampler, in HDF5.

:func:`collect` runs the paper's sampler (T = 12 random moves of norm v with cosine >= 0 to the
pick -> place direction, redrawn while they would leave the workspace, then straight steps to
the place until the episode ends) on the native vector env and writes every frame: the tracked
particle positions, their labels, the gripper, the actions, the per-step IoU and the cloth's
parameters (optionally the labelled camera clouds). The sampler is the simulator's Random
baseline (``halffold-baselines``' ``RandomPolicy``, through ``env/src/fold.rs``'s
``constrained_action`` and ``straight_step``): trajectory i is reset with seed ``seed + i`` and is
that policy's episode i for ``seed`` (its ChaCha8 stream i), so a file depends on the seed and the
options only (not on the number of envs), and the same seed writes the same bytes. The schema is documented in ``docs/DATA.md``.

:class:`halffold.data.schema.Trajectories` reads a file back; :class:`halffold.data.windows.Windows`
cuts it into the (history, M future steps) samples of training.
"""

from __future__ import annotations

import functools
import json
import time
from collections.abc import Mapping
from pathlib import Path
from typing import Any, cast

import numpy as np

from halffold import _core
from halffold.data.schema import FORMAT, VERSION, group, write

__all__ = ["collect"]


def collect(
    path: str | Path,
    trajectories: int = 1000,
    *,
    steps: int = 12,
    seed: int = 0,
    num_envs: int = 8,
    cloth: Mapping[str, Any] | None = None,
    randomize: bool = False,
    config: Mapping[str, Any] | None = None,
    preset: str = "default",
    camera: bool = False,
    perception: Mapping[str, Any] | None = None,
    progress: bool = True,
    ray: str | None = None,
    chunk: int = 50,
    policy: str = "random",
    noise: float = 0.0,
    policy_config: Mapping[str, Any] | None = None,
    jobs: int = 1,
    branches: int = 0,
    cloth_groups: int = 0,
) -> dict[str, Any]:
    """Collects ``trajectories`` episodes of the constrained random sampler (``steps`` random
    moves, then straight to the place) into the HDF5 file ``path``. ``cloth``, ``randomize``,
    ``config`` and ``preset`` are the env's arguments (e.g. ``randomize=True`` for the paper's
    random cloths, ``config={"jitter": {...}}`` or ``{"randomize": {"rotation": 45}}`` for poses,
    ``cloth={"width": 0.3}`` for another size); ``camera=True`` also stores the labelled camera
    clouds (a second, camera-mode batch stepped in lockstep). ``ray`` spreads the trajectories over
    Ray tasks of ``chunk`` trajectories each (:mod:`halffold.parallel`; ``""``: a local Ray
    instance, else the cluster at that address), gathered in order: the same file as without Ray.

    ``policy`` other than ``"random"`` collects on-policy data instead (data aggregation for the
    model): any agent of the registry (``"oracle"``, ``"tuned-shape"``, ``"adafold"``, ...; its
    settings in ``policy_config``) acts on one env per trajectory, with Gaussian exploration noise
    of std ``noise`` (in [-1, 1] action units, clipped) added to every action it takes, drawn from
    ``default_rng([seed, i])``; ``jobs`` runs trajectories in a process pool.

    ``branches`` B > 0 (with a policy planning with a Python model: ``adafold``, ``adafold-ol``,
    ``adafold-nl``) also records what the model is asked at every planned control step: B of the
    planner's N candidates, drawn from ``default_rng([seed, i, t])``, each run on a copy of the
    true state and then straight to the place until the episode ends. Each is a trajectory of
    its own after its parent's: the parent's frames 0 .. t (its history), then the candidate's,
    with ``first_window = t`` (training windows start where it branches off).

    ``cloth_groups`` K >= 2 (the random sampler) replays each episode on K cloths: trajectory k
    is reset with seed ``seed + k // K`` and takes the sampler's moves of episode ``k // K``, on a
    cloth whose elastic and bending are drawn uniformly from the env's randomisation range by
    ``default_rng([seed, k])``. The K trajectories of a group differ by their cloth alone (the
    same reset pose, the same moves), which is what teaches a model the cloth's effect (``train
    --group-loss``: :meth:`~halffold.data.windows.Windows.groups`). Returns a summary dict."""
    import h5py

    # ConfigError (a ValueError): `halffold collect` and `halffold probe` print it in one line.
    if trajectories < 1:
        raise _core.ConfigError(f"trajectories must be >= 1, got {trajectories}", field="trajectories")
    if chunk < 1:
        raise _core.ConfigError(f"chunk must be >= 1, got {chunk}", field="chunk")
    kwargs: dict[str, Any] = dict(
        cloth=dict(cloth or {}), randomize=randomize, config=dict(config or {}), preset=preset
    )
    if branches and policy == "random":
        raise ValueError("branches needs a planning policy (e.g. policy='adafold'); the random sampler plans nothing")
    if cloth_groups:
        if int(cloth_groups) != cloth_groups or cloth_groups < 2:
            raise ValueError(f"cloth_groups must be an integer >= 2 (cloths per episode), got {cloth_groups}")
        if policy != "random":
            raise ValueError(f"cloth_groups replays the random sampler's moves; policy {policy!r} reacts to its cloth")
        if randomize:
            raise ValueError("cloth_groups draws each trajectory's cloth itself: leave randomize off")
    if policy == "random":
        sample: Any = functools.partial(
            _sample,
            steps=steps,
            seed=seed,
            num_envs=num_envs,
            kwargs=kwargs,
            camera=camera,
            perception=perception,
            cloth_groups=int(cloth_groups),
        )
    else:
        if camera:
            raise ValueError("camera=True is for the random sampler only; on-policy data stores the particles")
        if not (np.isfinite(noise) and noise >= 0.0):
            raise ValueError(f"noise must be a finite number >= 0, got {noise}")
        from halffold.agents.registry import resolve

        resolve(policy)  # an unknown policy fails here, naming the known ones
        if int(branches) != branches or branches < 0:
            raise ValueError(f"branches must be an integer >= 0, got {branches}")
        sample = functools.partial(
            _sample_policy,
            seed=seed,
            kwargs=kwargs,
            policy=policy,
            noise=float(noise),
            config=dict(policy_config or {}),
            branches=int(branches),
        )
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=trajectories, unit="traj", desc="collect")
    t0 = time.perf_counter()
    order: list[dict[str, Any]]
    if ray is None and (policy == "random" or jobs <= 1):
        env_config, v, order = sample((0, trajectories), bar=bar)
    else:
        from halffold import parallel

        if ray is None:
            # a local pool: one trajectory a task (seconds to minutes each), so that the pool
            # stays balanced and the bar moves with every trajectory
            chunk = 1
        spans = [(first, min(chunk, trajectories - first)) for first in range(0, trajectories, chunk)]
        order = []
        for (_, count), result in zip(spans, parallel.imap(sample, spans, ray=ray, jobs=jobs)):
            env_config, v, part = result  # the same config and norm in every chunk
            order += part  # the span's trajectories, each followed by its branches
            if bar is not None:
                bar.update(count)
    if bar is not None:
        bar.close()
    elapsed = time.perf_counter() - t0

    lengths = np.array([len(b["actions"]) for b in order], np.int64)
    starts = np.concatenate([[0], np.cumsum(lengths + 1)[:-1]]).astype(np.int64)
    points = np.concatenate([np.stack(b["points"]) for b in order]).astype(np.float32)
    gripper = np.concatenate([np.stack(b["gripper"]) for b in order]).astype(np.float32)
    action = np.concatenate(
        [np.concatenate([np.stack(b["actions"]), np.zeros((1, 3), np.float32)]) for b in order]
    ).astype(np.float32)
    iou = np.concatenate([np.asarray(b["iou"], np.float32) for b in order])
    step = np.concatenate([np.arange(n + 1, dtype=np.int16) for n in lengths])
    cloths = [json.loads(b["cloth"]) for b in order]

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    import halffold

    with h5py.File(path, "w", track_order=False) as f:
        f.attrs["format"] = FORMAT
        f.attrs["version"] = VERSION
        f.attrs["halffold_version"] = str(halffold.__version__)
        f.attrs["env_config"] = json.dumps(env_config, sort_keys=True)
        f.attrs["collect"] = json.dumps(
            {
                "trajectories": trajectories,
                "steps": steps,
                "seed": seed,
                "cloth": dict(cloth or {}),
                "randomize": randomize,
                "config": dict(config or {}),
                "preset": preset,
                "camera": camera,
                "perception": dict(perception or {}),
                **({"cloth_groups": int(cloth_groups)} if cloth_groups else {}),
                **(
                    {"policy": policy, "noise": noise, "policy_config": dict(policy_config or {}), "branches": branches}
                    if policy != "random"
                    else {"sampler": "RandomPolicy (halffold-baselines)"}
                ),
            },
            sort_keys=True,
        )
        f.attrs["action_norm"] = v
        fr = group(f, "frames")
        write(fr, "points", points)
        write(fr, "gripper", gripper)
        write(fr, "action", action)
        write(fr, "iou", iou)
        write(fr, "step", step)
        tr = group(f, "traj")
        write(tr, "start", starts)
        write(tr, "length", lengths)
        write(tr, "labels", np.stack([b["labels"] for b in order]).astype(np.int8))
        write(tr, "place", np.stack([b["place"] for b in order]).astype(np.float32))
        write(tr, "seed", np.array([b["reset_seed"] for b in order], np.int64))
        write(tr, "final_iou", np.array([b["final_iou"] for b in order], np.float32))
        write(tr, "first_window", np.array([b.get("first_window", 0) for b in order], np.int32))
        for key in ("elastic", "bending", "mass", "damping", "friction", "table_friction"):
            if key in cloths[0]:
                write(tr, key, np.array([c[key] for c in cloths], np.float32))
        tr.create_dataset(
            "cloth_json",
            data=np.array([json.dumps(c, sort_keys=True) for c in cloths], dtype=object),
            dtype=h5py.string_dtype(),
            track_times=False,
        )
        if camera:
            cg = group(f, "camera")
            cam = [c for b in order for c in b["cam"]]
            write(cg, "points", np.stack([c["points"] for c in cam]).astype(np.float32))
            write(cg, "labels", np.stack([c["labels"] for c in cam]).astype(np.int8))
            write(cg, "valid", np.stack([c["valid"] for c in cam]).astype(np.int8))
    return {
        "path": str(path),
        "trajectories": len(order),
        "frames": int(len(points)),
        "transitions": int(lengths.sum()),
        "seconds": elapsed,
        "mean_final_iou": float(np.nanmean([b["final_iou"] for b in order])),
    }


def _sample(
    span: tuple[int, int],
    *,
    steps: int,
    seed: int,
    num_envs: int,
    kwargs: dict[str, Any],
    camera: bool,
    perception: Mapping[str, Any] | None,
    cloth_groups: int = 0,
    bar: Any = None,
) -> tuple[dict[str, Any], float, list[dict[str, Any]]]:
    """Trajectories ``first .. first + count`` (``span``) of :func:`collect`, in order, on a batch of
    ``num_envs`` envs: the env's config, the action norm and one buffer per trajectory. Trajectory
    k depends on ``seed`` and k only, so chunks of any size give the same trajectories."""
    from halffold.vector import HalfFoldVectorEnv

    first, count = span
    end = first + count
    n_envs = max(1, min(int(num_envs), int(count)))
    envs = HalfFoldVectorEnv(n_envs, **kwargs)
    cams = HalfFoldVectorEnv(n_envs, obs_mode="camera", perception=perception, **kwargs) if camera else None
    v = float(envs.action_norm)
    max_steps = envs.max_steps

    # Per-trajectory buffers, filled as episodes end.
    done_traj: dict[int, dict[str, Any]] = {}
    slot_traj = [-1] * n_envs
    slot_buf: list[dict[str, Any]] = [{} for _ in range(n_envs)]
    next_traj = first

    group = max(1, cloth_groups)  # trajectories per episode (its cloths)
    lo_hi = {key: envs._config["randomize"][key] for key in ("elastic", "bending")}

    def group_cloth(k: int) -> dict[str, float]:
        rng = np.random.default_rng([seed, k])
        return {key: float(rng.uniform(*lo_hi[key])) for key in ("elastic", "bending")}

    def begin(i: int, obs: Any, info: Any, cobs: Any) -> None:
        k = slot_traj[i]
        # Trajectory k is episode k of the Random baseline seeded `seed` (its stream k); with
        # cloth groups, episode k // K on each of its K cloths.
        sampler = _core.Agent.random(envs.core, seed, steps, episode=k // group)
        sampler.reset(envs.core, i)
        buf = {
            "sampler": sampler,
            "points": [obs["points"][i].copy()],
            "gripper": [obs["gripper"][i].copy()],
            "iou": [float(info["iou"][i])],
            "actions": [],
            "labels": obs["labels"][i].copy(),
            "place": obs["place"][i].copy(),
            "cloth": json.dumps(_env_cloth(info, i)),
            "reset_seed": seed + k // group,
            "final_iou": float("nan"),
        }
        if cobs is not None:
            buf["cam"] = [{key: cobs[key][i].copy() for key in ("points", "labels", "valid")}]
        slot_buf[i] = buf

    def start(mask: list[bool]) -> None:
        nonlocal next_traj
        seeds: list[int | None] = [None] * n_envs
        for i in range(n_envs):
            if mask[i]:
                seeds[i] = seed + next_traj // group
                slot_traj[i] = next_traj
                next_traj += 1
        m = np.array(mask)
        if cloth_groups:  # one reset per env, each with its own cloth
            for j in np.flatnonzero(m).tolist():
                one = {"reset_mask": np.arange(n_envs) == j, "cloth": group_cloth(slot_traj[j])}
                obs, info = envs.reset(seed=seeds, options=one)
                cobs = cams.reset(seed=seeds, options=one)[0] if cams is not None else None
                begin(j, obs, info, cobs)
            return
        obs, info = envs.reset(seed=seeds, options={"reset_mask": m})
        cobs = cams.reset(seed=seeds, options={"reset_mask": m})[0] if cams is not None else None
        for j in np.flatnonzero(m).tolist():
            begin(j, obs, info, cobs)

    start([True] * n_envs)
    while any(t >= 0 for t in slot_traj):
        actions = np.zeros((n_envs, 3), np.float32)
        for i in range(n_envs):
            if slot_traj[i] < 0:
                continue
            b = slot_buf[i]
            a = b["sampler"].act(envs.core, i, metres=True)
            b["actions"].append(a)
            actions[i] = a / v  # the stored move, in the env's units (a replay steps the same)
        # Idle slots repeat a zero action on an episode nobody records (they end after the last trajectory).
        obs, _r, terminated, _tr, info = envs.step(actions)
        cobs = cams.step(actions)[0] if cams is not None else None
        ended = [False] * n_envs
        for i in range(n_envs):
            if slot_traj[i] < 0:
                continue
            b = slot_buf[i]
            b["points"].append(obs["points"][i].copy())
            b["gripper"].append(obs["gripper"][i].copy())
            b["iou"].append(float(info["final_iou"][i]) if terminated[i] else float(info["iou"][i]))
            if cobs is not None:
                b["cam"].append({key: cobs[key][i].copy() for key in ("points", "labels", "valid")})
            if terminated[i] or len(b["actions"]) >= max_steps:
                b["final_iou"] = float(info["final_iou"][i]) if terminated[i] else float("nan")
                done_traj[slot_traj[i]] = b
                if bar is not None:
                    bar.update(1)
                ended[i] = True
        restart = [False] * n_envs
        for i in range(n_envs):
            if ended[i]:
                if next_traj < end:
                    restart[i] = True
                else:
                    slot_traj[i] = -1
        if any(restart):
            start(restart)
        elif any(ended):
            # Clear NEXT_STEP autoreset of finished slots so they do not step into new episodes unseen.
            pass
    env_config = dict(envs._config)
    envs.close()
    if cams is not None:
        cams.close()
    order = [done_traj[k] for k in range(first, end)]
    for b in order:  # the sampler's state, not data
        del b["sampler"]
    return env_config, v, order


def _sample_policy(
    span: tuple[int, int],
    *,
    seed: int,
    kwargs: dict[str, Any],
    policy: str,
    noise: float,
    config: dict[str, Any],
    branches: int = 0,
    bar: Any = None,
) -> tuple[dict[str, Any], float, list[dict[str, Any]]]:
    """Trajectories ``first .. first + count`` of an on-policy :func:`collect`: the registry's
    ``policy`` on one env, trajectory k reset with ``seed + k``, its noise drawn from
    ``default_rng([seed, k])``; the same buffers as :func:`_sample`, each trajectory followed
    by its ``branches``."""
    import gymnasium as gym

    import halffold  # noqa: F401  (registers HalfFold-v0)
    from halffold.agents.registry import resolve
    from halffold.env import HalfFoldEnv

    first, count = span
    env = gym.make("HalfFold-v0", **kwargs)
    scratch = gym.make("HalfFold-v0", **kwargs) if branches else None
    base = cast(HalfFoldEnv, env.unwrapped)
    v = float(base.action_norm)
    order = []
    for k in range(first, first + count):
        agent = resolve(policy).factory(env, k, **dict(config))
        rng = np.random.default_rng([seed, k])
        obs, info = env.reset(seed=seed + k)
        agent.reset(obs, info)
        branched: list[dict[str, Any]] = []
        buf: dict[str, Any] = {
            "points": [obs["points"].copy()],
            "gripper": [obs["gripper"].copy()],
            "iou": [float(info["iou"])],
            "actions": [],
            "labels": obs["labels"].copy(),
            "place": obs["place"].copy(),
            "cloth": json.dumps({k_: v_ for k_, v_ in info["cloth"].items() if not k_.startswith("_")}),
            "reset_seed": seed + k,
            "final_iou": float("nan"),
        }
        if scratch is not None:
            scratch.reset(seed=seed + k)
            _branch_every_plan(agent, policy, env, scratch, buf, branched, branches, [seed, k])
        terminated = truncated = False
        while not (terminated or truncated):
            a = np.asarray(agent.act(obs, info), np.float32)
            if noise > 0.0:
                a = np.clip(a + rng.normal(0.0, noise, 3), -1.0, 1.0).astype(np.float32)
            before = obs["gripper"]
            obs, _r, terminated, truncated, info = env.step(a)
            _record(buf, before, obs, terminated, info)
        buf["final_iou"] = float(info["final_iou"]) if terminated else float("nan")
        order.append(buf)
        order += branched
        if bar is not None:
            bar.update(1)
    env_config = dict(base._config)
    env.close()
    return env_config, v, order


def _record(buf: dict[str, Any], before: Any, obs: Any, terminated: bool, info: dict[str, Any]) -> None:
    """Appends one step to an on-policy buffer: the move the gripper made from ``before``, in
    metres (the env caps the norm at v), and the frame it led to."""
    buf["actions"].append((np.asarray(obs["gripper"], np.float64) - np.asarray(before, np.float64)).astype(np.float32))
    buf["points"].append(obs["points"].copy())
    buf["gripper"].append(obs["gripper"].copy())
    buf["iou"].append(float(info["final_iou"]) if terminated else float(info["iou"]))


def _branch_every_plan(
    agent: Any,
    policy: str,
    env: Any,
    scratch: Any,
    buf: dict[str, Any],
    out: list[dict[str, Any]],
    branches: int,
    seed: list[int],
) -> None:
    """Hooks ``agent``'s planner so that each planned control step also runs ``branches`` of
    the candidates it is about to score on ``scratch`` from ``env``'s state, appending each as a
    trajectory to ``out`` (see :func:`collect`)."""
    planner = getattr(agent, "mppi", None)
    if planner is None or not hasattr(planner, "on_plan"):
        raise ValueError(
            f"branches needs a policy that plans with a Python model (adafold, adafold-ol, adafold-nl); "
            f"{policy!r} does not"
        )
    core, v = env.unwrapped.core, float(env.unwrapped.action_norm)

    def run_branches(obs: Any, info: dict[str, Any], actions: np.ndarray, lengths: np.ndarray) -> None:
        t = len(buf["actions"])
        state = bytes(core.snapshot())
        pick = np.random.default_rng([*seed, t]).choice(len(actions), min(branches, len(actions)), replace=False)
        for n in np.sort(pick):
            out.append(_branch(scratch, state, buf, actions[n, : lengths[n]], planner, v))

    planner.on_plan = run_branches


def _branch(
    scratch: Any, state: bytes, parent: dict[str, Any], moves: np.ndarray, planner: Any, v: float
) -> dict[str, Any]:
    """One candidate (its moves in metres) from ``state``, then straight to the place, as a
    trajectory whose first frames are ``parent``'s so far."""
    core = scratch.unwrapped.core  # stepped directly: the gym wrappers would count steps across restores
    core.restore(state)
    t = len(parent["actions"])
    buf = {key: list(parent[key]) if isinstance(parent[key], list) else parent[key] for key in parent}
    buf["first_window"] = t
    info: dict[str, Any] = {}
    terminated = truncated = False
    i = 0
    while not (terminated or truncated):
        gripper = np.asarray(buf["gripper"][-1], np.float32)
        move = moves[i] if i < len(moves) else planner.planner.straight_step(gripper)
        i += 1
        obs, _r, terminated, truncated, info = core.step((np.asarray(move, np.float32) / v).astype(np.float32))
        _record(buf, gripper, obs, terminated, info)
    buf["final_iou"] = float(info["final_iou"]) if terminated else float("nan")
    return buf


def _env_cloth(info: dict[str, Any], i: int) -> dict[str, Any]:
    """Env i's cloth parameters from a vector env's reset info (a dict of arrays)."""
    cloth = info["cloth"]
    return {
        k: (v[i].item() if isinstance(v[i], np.generic) else v[i]) for k, v in cloth.items() if not k.startswith("_")
    }
