"""The callbacks of a training run (SB3's ``BaseCallback``): the learning curve on fixed episodes
and checkpoints, each on a schedule anchored at step 0 (so a resumed run continues it), and the
stop at the next env step once a stop was requested."""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import asdict
from pathlib import Path
from typing import Any

import numpy as np
from stable_baselines3.common.callbacks import BaseCallback

from agents.evaluation import evaluate_model, evaluation_seeds
from train.checkpoints import save_checkpoint
from train.cli import RunError, read_json, write_json_atomic


def read_curve(path: Path) -> list[dict[str, Any]]:
    """A run's ``evaluations.json`` (the learning curve); ``[]`` when there is none yet."""
    if not path.is_file():
        return []
    curve = read_json(path, "learning curve")
    if not isinstance(curve, list) or not all(
        isinstance(entry, dict) and "timesteps" in entry for entry in curve
    ):
        raise RunError(f"corrupt learning curve {path}: not a list of evaluations")
    return curve


def next_multiple(step: int, every: int) -> int:
    """The first multiple of ``every`` after ``step``."""
    return (step // every + 1) * every


class EveryNSteps(BaseCallback):
    """Calls :meth:`on_due` at every multiple of ``every`` env steps. The schedule is anchored at
    step 0, not at the start of this ``learn()``: a run resumed at step 2048 with ``every=1024``
    continues at 3072, 4096, ..."""

    def __init__(self, every: int):
        super().__init__()
        if every < 1:
            raise ValueError(f"every must be >= 1, got {every}")
        self.every = every
        self._next = every

    def _on_training_start(self) -> None:
        self._next = next_multiple(self.num_timesteps, self.every)

    def _on_step(self) -> bool:
        if self.num_timesteps >= self._next:
            self._next = next_multiple(self.num_timesteps, self.every)
            self.on_due()
        return True

    def on_due(self) -> None:
        raise NotImplementedError


class CheckpointEveryN(EveryNSteps):
    """Saves ``checkpoints/step_<n>.zip`` and ``checkpoints/latest.zip`` every ``every`` steps."""

    def __init__(self, every: int, folder: Path, meta: dict[str, Any]):
        super().__init__(every)
        self.folder, self.meta = folder, meta

    def on_due(self) -> None:
        venv = self.model.get_vec_normalize_env()
        save_checkpoint(self.model, venv, self.folder / f"step_{self.num_timesteps}.zip", self.meta)
        save_checkpoint(self.model, venv, self.folder / "latest.zip", self.meta)


class FixedEpisodeEvaluation(EveryNSteps):
    """Every ``every`` steps, evaluates the current policy on the same fixed episodes (the first
    ``n_episodes`` of ``episode_set``: evaluation episodes, or calibration episodes for tuning
    runs); logs to TensorBoard (``eval/success_rate`` ...) and appends to ``evaluations.json``
    (the learning curve)."""

    def __init__(
        self,
        every: int,
        env_kwargs: dict[str, Any],
        n_episodes: int,
        path: Path,
        history: list[dict] | None = None,
        episode_set: str = "evaluation",
    ):
        super().__init__(every)
        self.env_kwargs, self.path = env_kwargs, path
        self.seeds = evaluation_seeds(n_episodes, episode_set)
        self.history = history if history is not None else []

    def evaluate_now(self) -> dict[str, Any]:
        summary = evaluate_model(self.model, self.env_kwargs, self.seeds, "learned")
        entry = {"timesteps": int(self.num_timesteps), "wall_time": time.time()} | asdict(summary)
        self.history.append(entry)
        write_json_atomic(self.path, self.history)
        if hasattr(self.model, "_logger"):  # not before learn() has set the logger up
            for key in ("success_rate", "peak_force", "stiffness_error", "mean_return"):
                self.logger.record(f"eval/{key}", entry[key])
        return entry

    def on_due(self) -> None:
        self.evaluate_now()


class StopOnRequest(BaseCallback):
    """Ends ``learn()`` at the next env step once ``requested()`` is true (a signal arrived, or
    the study's workers were told to stop)."""

    def __init__(self, requested: Callable[[], bool]):
        super().__init__()
        self.requested = requested

    def _on_step(self) -> bool:
        return not self.requested()


class ClippedSamples(BaseCallback):
    """The fraction of the policy's sampled action components outside the action space's bounds,
    per rollout (SB3 clips them before the env sees them): how much of the exploration noise the
    bounds cut off, which differs between action modes at the same noise. ``history`` holds
    ``(timesteps, fraction)`` per rollout; TensorBoard gets ``rollout/clipped_fraction``."""

    def __init__(self):
        super().__init__()
        self.history: list[tuple[int, float]] = []

    def _on_step(self) -> bool:
        return True

    def _on_rollout_end(self) -> None:
        actions = self.model.rollout_buffer.actions
        space = self.model.action_space
        fraction = float(np.mean((actions < space.low) | (actions > space.high)))
        self.history.append((int(self.num_timesteps), fraction))
        self.logger.record("rollout/clipped_fraction", fraction)
