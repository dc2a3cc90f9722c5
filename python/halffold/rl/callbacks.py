"""The callbacks of ``halffold rl train``: SB3's ``EvalCallback`` on fixed seeds that records the
mean final IoU, and a safetensors checkpoint (for SB3's ``EveryNTimesteps``)."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import numpy as np
from stable_baselines3.common.callbacks import BaseCallback, EvalCallback
from stable_baselines3.common.evaluation import evaluate_policy

from halffold.rl import checkpoint
from halffold.stats import stats, success_rate

__all__ = ["FinalIouEval", "SaveCheckpoint"]


class FinalIouEval(EvalCallback):
    """SB3's ``EvalCallback`` whose evaluations all start from the same seeds (``seed + i`` for
    episode i: the eval batch is re-seeded before each one) and which records the mean final IoU
    (``info["final_iou"]``) as ``eval/mean_final_iou`` and in :attr:`curve`. Also evaluates
    before the first step, so the curve starts at 0 env steps."""

    def __init__(self, eval_env: Any, *, seed: int, n_eval_episodes: int, eval_freq: int) -> None:
        super().__init__(
            eval_env,
            n_eval_episodes=n_eval_episodes,
            eval_freq=eval_freq,
            deterministic=True,
            log_path=None,
            best_model_save_path=None,
            verbose=0,
            warn=False,
        )
        self.eval_seed = int(seed)
        #: One row per evaluation: env steps, mean and std of the final IoU, mean return.
        self.curve: list[dict[str, float]] = []
        self._final_ious: list[float] = []
        #: Seconds spent evaluating (within and after training).
        self.seconds = 0.0

    def _log_success_callback(self, locals_: dict[str, Any], globals_: dict[str, Any]) -> None:
        super()._log_success_callback(locals_, globals_)
        if locals_["done"]:
            self._final_ious.append(float(locals_["info"]["final_iou"]))
            if len(self._final_ious) == self.n_eval_episodes:
                self._record()

    def _record(self) -> None:
        summary = stats(self._final_ious)
        row = {
            "timesteps": int(self.num_timesteps),
            "mean_final_iou": summary["mean"],
            "std_final_iou": summary["std"],
            "success_rate": success_rate(self._final_ious),
        }
        self.curve.append(row)
        self.logger.record("eval/mean_final_iou", row["mean_final_iou"])

    def _due(self) -> bool:
        return self.eval_freq > 0 and self.n_calls % self.eval_freq == 0

    def _on_training_start(self) -> None:
        self.evaluate()

    def _on_step(self) -> bool:
        if not self._due():
            return super()._on_step()
        start = time.perf_counter()
        self.eval_env.seed(self.eval_seed)
        self._final_ious = []
        keep_going = super()._on_step()
        self.seconds += time.perf_counter() - start
        return keep_going

    def evaluate(self) -> dict[str, float]:
        """Evaluates now and returns the row. After training this scores the saved policy: SB3
        updates after the last rollout step, so an evaluation at that step (during the rollout)
        saw the policy before its last update; its row is replaced."""
        if self.curve and self.curve[-1]["timesteps"] == self.num_timesteps:
            self.curve.pop()
        start = time.perf_counter()
        self.eval_env.seed(self.eval_seed)
        self._final_ious = []
        rewards, _ = evaluate_policy(
            self.model,
            self.eval_env,
            n_eval_episodes=self.n_eval_episodes,
            deterministic=True,
            return_episode_rewards=True,
            warn=False,
            callback=self._log_success_callback,
        )
        self.logger.record("eval/mean_reward", float(np.mean(rewards)))
        self.logger.dump(self.num_timesteps)
        self.seconds += time.perf_counter() - start
        return self.curve[-1]


class SaveCheckpoint(BaseCallback):
    """Writes a safetensors checkpoint (:mod:`halffold.rl.checkpoint`) into
    ``directory/step_<env steps>`` each time it is called; use it under SB3's ``EveryNTimesteps``."""

    def __init__(self, directory: str | Path, config: dict[str, Any]) -> None:
        super().__init__()
        self.directory = Path(directory)
        self.config = config

    def _on_step(self) -> bool:
        checkpoint.save(self.model, self.directory / f"step_{self.num_timesteps}", self.config)
        return True
