"""The exception hierarchy: one root, ValueError/RuntimeError where Python users expect them; and
the command line's errors: each bad input prints one line naming it (with the allowed values where
there is a list), exits with status 2 and leaves what was written (``--debug``: the traceback)."""

from __future__ import annotations

import json
from pathlib import Path

import halffold
import numpy as np
import pytest
from conftest import SMALL
from halffold import _core, exceptions


def test_hierarchy() -> None:
    assert issubclass(halffold.ConfigError, (halffold.HalfFoldError, ValueError))
    assert issubclass(halffold.ConfigError, ValueError)
    assert issubclass(halffold.ActionError, ValueError)
    assert issubclass(halffold.SnapshotError, ValueError)
    assert issubclass(halffold.EpisodeOverError, RuntimeError)
    assert issubclass(halffold.InternalError, RuntimeError)
    for name in exceptions.__all__:
        assert issubclass(getattr(halffold, name), halffold.HalfFoldError)


def test_core_config_errors_carry_their_field() -> None:
    with pytest.raises(halffold.ConfigError) as excinfo:
        _core.Env('{"cloth": {"elastic": -3}}')
    assert excinfo.value.field == "cloth.elastic"
    assert "must be in" in excinfo.value.reason
    assert "cloth.elastic" in str(excinfo.value)


def test_core_parse_errors_are_config_errors() -> None:
    with pytest.raises(halffold.ConfigError, match="elastik"):
        _core.Env('{"cloth": {"elastik": 3}}')
    with pytest.raises(halffold.ConfigError, match="parse"):
        _core.Env("{not json")
    with pytest.raises(halffold.ConfigError, match="preset"):
        _core.preset("nope")


def test_core_action_errors() -> None:
    env = _core.Env(json.dumps({"config": halffold.HalfFoldEnv(**SMALL).config}))
    with pytest.raises(halffold.ActionError) as excinfo:
        env.step(np.array([np.nan, 0, 0], np.float32))
    assert excinfo.value.index == 0
    with pytest.raises(ValueError, match="shape"):
        env.step(np.zeros(4, np.float32))
    with pytest.raises(TypeError):
        env.step(np.zeros(3, np.float64))  # the core takes float32 only; the Python env converts


def test_episode_over_in_batch_without_autoreset() -> None:
    batch = _core.Batch(json.dumps({"config": halffold.HalfFoldEnv(max_steps=1, **SMALL).config}), 2)
    z = np.zeros((2, 3), np.float32)
    _, reward, terminated, _, _ = batch.step(z, False)
    assert terminated.all()
    with pytest.raises(halffold.EpisodeOverError, match="env 0") as excinfo:
        batch.step(z, False)
    assert excinfo.value.env == 0
    _, reward, terminated, _, was_reset = batch.step(z, True)
    assert was_reset.all() and not terminated.any() and not reward.any()


def test_a_panic_becomes_an_internal_error() -> None:
    with pytest.raises(halffold.InternalError, match="boom") as excinfo:
        _core._panic_for_tests("boom")
    assert isinstance(excinfo.value, RuntimeError)
    assert isinstance(excinfo.value, Exception)  # pyo3's PanicException is a BaseException only


# -- the command line: a bad input is one line naming it, exit status 2, nothing written is lost ----


def _cli(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str]:
    from halffold.cli import main

    code = main(list(argv))
    err = capsys.readouterr().err.strip().splitlines()
    return code, err[-1] if err else ""


_BENCH = ("bench", "--folds", "train-00", "--quiet", "--no-plot")


@pytest.mark.parametrize(
    ("argv", "line"),
    [
        (
            ("--agents", "nope"),
            "halffold bench: agent spec 'nope': unknown agent 'nope'; known: adafold, adafold-nl, adafold-ol, "
            "ddpg-critic, oracle, random, rl, triangular, tuned-shape",
        ),
        (
            ("--agents", "random", "--folds", "train-99"),
            "halffold bench: unknown fold id(s) ['train-99'] in track 'sim'; its folds: train-00 .. train-19, "
            "cloth-00-0 .. cloth-09-1",
        ),
        (
            ("--agents", "oracle,candidates"),
            "halffold bench: agent spec 'oracle,candidates': setting 'candidates' is not key=value "
            "(e.g. oracle,candidates=10)",
        ),
        (
            ("--agents", "oracle,nonsense=3"),
            "halffold bench: agent 'oracle,nonsense=3': unknown MPPI settings: ['nonsense']; MPPI's settings: beta, "
            "candidates, cell, covariance, horizon, hull_margin, init, max_tries, open_loop, planned_steps, "
            "reach_tolerance, temperature, w1, w2",
        ),
        (
            ("--agents", "this:s"),
            "halffold bench: agent spec 'this:s': unknown agent 'this:s' (a module:function is imported only when "
            "given with --agent-entry); known: adafold, adafold-nl, adafold-ol, ddpg-critic, oracle, random, rl, "
            "triangular, tuned-shape",
        ),
    ],
)
def test_bench_bad_agent_or_fold(
    argv: tuple[str, ...], line: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    code, last = _cli(capsys, *_BENCH, "--out", str(tmp_path / "out"), *argv)
    assert (code, last) == (2, line)
    assert not (tmp_path / "out" / "bench.json").exists()


def _two_records(tmp_path: Path) -> Path:
    """A results directory with the Triangular records of train-00 and train-01, the second truncated."""
    from halffold.bench import runner

    out = tmp_path / "res"
    runner.run(out, runner.tasks([runner.parse_agent("triangular")], ["sim"], ["train-00", "train-01"]), quiet=True)
    bad = out / "records" / "sim" / "triangular" / "train-01.json"
    bad.write_text(bad.read_text()[:150])
    return out


def _snapshot(out: Path) -> dict[str, bytes]:
    return {str(p.relative_to(out)): p.read_bytes() for p in sorted(out.rglob("*")) if p.is_file()}


def test_a_truncated_record_is_named_by_its_file(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = _two_records(tmp_path)
    before = _snapshot(out)
    bad = out / "records" / "sim" / "triangular" / "train-01.json"
    code, last = _cli(capsys, "bench", "--agents", "triangular", "--folds", "train-00", "train-01", "--out", str(out))
    assert code == 2 and last.startswith(f"halffold bench: {bad}: not a JSON record, damaged or truncated (")
    assert last.endswith("; delete it to run that fold again")
    code, last = _cli(capsys, "bench", "--check", str(out))
    assert code == 2 and last.startswith(f"halffold bench: {bad}: not a JSON record, damaged or truncated (")
    code, last = _cli(capsys, "leaderboard", str(out), "--out", str(tmp_path / "LB.md"))
    assert code == 2 and last.startswith(f"halffold leaderboard: {bad}: not a JSON record")
    assert _snapshot(out) == before and not (tmp_path / "LB.md").exists()


def test_debug_gives_the_traceback(tmp_path: Path) -> None:
    from halffold.bench.records import RecordError
    from halffold.cli import main

    out = _two_records(tmp_path)
    with pytest.raises(RecordError, match="train-01.json"):
        main(["bench", "--check", str(out), "--debug"])
    with pytest.raises(RecordError, match="train-01.json"):
        main(["--debug", "bench", "--check", str(out)])


def test_leaderboard_missing_dir_and_out_folder(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    code, last = _cli(capsys, "leaderboard", str(tmp_path / "nowhere"), "--out", str(tmp_path / "LB.md"))
    assert (code, last) == (2, f"halffold leaderboard: {tmp_path / 'nowhere'}: no such results directory")
    out = _two_records(tmp_path)
    (out / "records" / "sim" / "triangular" / "train-01.json").unlink()
    target = tmp_path / "no" / "such" / "LB.md"
    code, last = _cli(capsys, "leaderboard", str(out), "--out", str(target))
    assert (code, last) == (
        2,
        f"halffold leaderboard: {target.parent}: the folder of --out does not exist (it is not created)",
    )
    assert not target.parent.exists()


def test_bench_says_it_creates_out(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from halffold.cli import main

    out = tmp_path / "a" / "b"
    assert main([*_BENCH, "--agents", "triangular", "--out", str(out)]) == 0
    assert f"{out} does not exist: creating it (and its missing parents)" in capsys.readouterr().err
    assert (out / "bench.json").exists()


def _bad_files(tmp_path: Path) -> dict[str, Path]:
    (tmp_path / "text.h5").write_text("not an HDF5 file\n")
    (tmp_path / "noise.h5").write_bytes(bytes(range(256)) * 4)
    return {"missing": tmp_path / "missing.h5", "text": tmp_path / "text.h5", "noise": tmp_path / "noise.h5"}


@pytest.mark.parametrize("kind", ["missing", "text", "noise"])
@pytest.mark.parametrize("command", [("train",), ("rl", "offline")])
def test_training_on_a_bad_dataset(
    command: tuple[str, ...], kind: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    pytest.importorskip("torch")
    pytest.importorskip("h5py")
    if command[0] == "rl":
        pytest.importorskip("stable_baselines3")
    path = _bad_files(tmp_path)[kind]
    out = tmp_path / "out"
    code, last = _cli(capsys, *command, "--data", str(path), "--out", str(out))
    what = "no such dataset file" if kind == "missing" else "not an HDF5 file ("
    assert code == 2 and last.startswith(f"halffold {' '.join(command)}: {path}: {what}"), last
    assert not out.exists()


def test_rl_eval_bad_checkpoints(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    pytest.importorskip("stable_baselines3")
    pytest.importorskip("safetensors")
    missing = tmp_path / "missing"
    code, last = _cli(capsys, "rl", "eval", "--checkpoint", str(missing))
    assert (code, last) == (
        2,
        f"halffold rl eval: {missing}: not a halffold rl checkpoint (it needs policy.json and policy.safetensors)",
    )
    broken = tmp_path / "broken"
    broken.mkdir()
    (broken / "policy.json").write_text('{"format": "halffold-rl-policy/1", "algo": ')
    (broken / "policy.safetensors").write_bytes(b"")
    code, last = _cli(capsys, "rl", "eval", "--checkpoint", str(broken))
    assert code == 2 and last.startswith(f"halffold rl eval: {broken / 'policy.json'}: not a JSON checkpoint record")
    (broken / "policy.json").write_text('{"format": "halffold-rl-policy/1"}')
    code, last = _cli(capsys, "rl", "eval", "--checkpoint", str(broken))
    assert code == 2 and last.startswith(
        f"halffold rl eval: {broken / 'policy.json'}: not a policy of `halffold rl train`"
    )


def test_rl_env_that_is_not_json(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    code, last = _cli(capsys, "rl", "offline", "--data", str(tmp_path / "x.h5"), "--env", "{cloth")
    assert code == 2 and last.startswith("halffold rl offline: --env '{cloth': not JSON (")


def test_collect_no_trajectories(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    code, last = _cli(capsys, "collect", "--out", str(tmp_path / "x.h5"), "--trajectories", "0")
    assert code == 2 and last == "halffold collect: trajectories must be >= 1, got 0", last
    assert not (tmp_path / "x.h5").exists()


@pytest.mark.parametrize("flag", ["--horizon", "--trajectories"])
def test_probe_counts_below_one(flag: str, capsys: pytest.CaptureFixture[str]) -> None:
    code, last = _cli(capsys, "probe", flag, "0")
    assert code == 2 and last == f"halffold probe: {flag} must be at least 1, got 0", last


@pytest.mark.parametrize("flag", ["--config", "--policy-config"])
def test_collect_settings_that_are_not_a_json_object(
    flag: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    for text, says in (("{x", "not JSON ("), ("[1]", "a JSON object of")):
        code, last = _cli(capsys, "collect", "--out", str(tmp_path / "x.h5"), "--trajectories", "1", flag, text)
        assert code == 2 and last.startswith(f"halffold collect: {flag} {text!r}: {says}"), last
    assert not (tmp_path / "x.h5").exists()


@pytest.mark.parametrize(
    ("action", "got"), [(np.zeros(2), "(2,)"), (np.zeros((1, 3)), "(1, 3)"), (np.float32(0.5), "()")]
)
def test_an_action_shape_is_checked_once_and_named(action: np.ndarray, got: str) -> None:
    env = halffold.HalfFoldEnv(**SMALL)
    env.reset(seed=0)
    with pytest.raises(halffold.ActionError) as excinfo:
        env.step(action)
    assert str(excinfo.value) == f"invalid action: action must have shape (3,), got {got}"


def test_batch_action_shapes_are_named() -> None:
    envs = halffold.HalfFoldVectorEnv(2, **SMALL)
    envs.reset(seed=0)
    for actions, got in ((np.zeros((3, 3)), "(3, 3)"), (np.zeros(6), "(6,)"), (np.zeros((2, 4)), "(2, 4)")):
        with pytest.raises(halffold.ActionError) as excinfo:
            envs.step(actions)
        assert str(excinfo.value) == f"invalid action: actions must have shape (2, 3), got {got}"
    with pytest.raises(halffold.ActionError, match=r"\(K, 3\), got \(3,\)"):
        halffold.HalfFoldEnv(**SMALL).rollout(np.zeros(3))


def test_mppi_config_errors_name_the_field() -> None:
    env = _core.Env(json.dumps({"config": halffold.HalfFoldEnv(**SMALL).config}))
    with pytest.raises(halffold.ConfigError) as excinfo:
        _core.Agent.oracle(env, '{"candidates": -3}')
    assert (excinfo.value.field, excinfo.value.reason) == ("candidates", "must be an integer >= 1, got -3")
    with pytest.raises(halffold.ConfigError) as excinfo:
        _core.Mppi.from_env(env, config_json='{"cost": {"beta": 2}}')
    assert excinfo.value.field == "cost.beta"
    with pytest.raises(halffold.ConfigError) as excinfo:
        _core.mppi_batch_cost(
            np.zeros((1, 1, 1, 3), np.float32),
            np.zeros((1, 1, 3), np.float32),
            np.ones(1, np.int64),
            1,
            np.zeros((1, 3), np.float32),
            np.zeros((3, 2), np.float32),
            '{"w1": "x"}',
        )
    assert excinfo.value.field == "cost.w1"


def test_an_unknown_gif_fold(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "out"
    code, last = _cli(capsys, *_BENCH, "--agents", "triangular", "--out", str(out), "--gif", "nope")
    assert (code, last) == (
        2,
        "halffold bench: unknown fold id(s) ['nope'] in track 'sim'; its folds: train-00 .. train-19, "
        "cloth-00-0 .. cloth-09-1",
    )
    assert (out / "records" / "sim" / "triangular" / "train-00.json").exists()  # the run's record stays


def test_rl_train_bad_hyperparameters(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    pytest.importorskip("stable_baselines3")
    out = tmp_path / "rl"
    code, last = _cli(capsys, "rl", "train", "--steps", "10", "--out", str(out), "--hp", "nope=3")
    assert (code, last) == (2, "halffold rl train: --hp nope=3: not SAC hyperparameters: nope")
    assert not out.exists()
