"""The callbacks of a training run (SB3's ``BaseCallback``): the learning curve on fixed episodes
and checkpoints, each on a schedule anchored at step 0 (so a resumed run continues it), and the
stop at the next env step once a stop was requested."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from stable_baselines3.common.callbacks import BaseCallback

from agents.evaluation import EvaluationSummary, evaluate_model, evaluation_seeds
from train.checkpoints import save_checkpoint
from train.cli import RunError, read_json, write_json_atomic
from train.run_config import DEFAULTS

CURVE_COLUMNS = ("timesteps", "success_rate", "stiffness_error", "peak_force", "mean_return")
"""What each point of a learning curve holds: its step and its evaluation's scores."""
ADDED_COLUMNS = ("mean_return",)  # absent from curves written before it: read as NaN


@dataclass
class LearningCurve:
    """A run's learning curve in its one shape, wherever it is stored (a run's
    ``evaluations.json``, a study run's ``curve.json``, whose record holds these keys beside its
    spec and final evaluation): the first and last of its fixed episodes' seeds, and one column
    per ``CURVE_COLUMNS``, a value per evaluation."""

    eval_seeds: list[int] = field(default_factory=list)
    timesteps: list[int] = field(default_factory=list)
    success_rate: list[float] = field(default_factory=list)
    stiffness_error: list[float] = field(default_factory=list)
    peak_force: list[float] = field(default_factory=list)
    mean_return: list[float] = field(default_factory=list)

    def __len__(self) -> int:
        return len(self.timesteps)

    def add(self, timesteps: int, summary: EvaluationSummary) -> None:
        """The point of an evaluation at ``timesteps``."""
        self.timesteps.append(int(timesteps))
        for name in CURVE_COLUMNS[1:]:
            getattr(self, name).append(getattr(summary, name))

    def up_to(self, step: int) -> LearningCurve:
        """The points at ``step`` and before (those of a checkpoint a run resumes from)."""
        kept = sum(1 for t in self.timesteps if t <= step)
        columns = {name: getattr(self, name)[:kept] for name in CURVE_COLUMNS}
        return LearningCurve(list(self.eval_seeds), **columns)

    def to_json(self) -> dict[str, list]:
        return asdict(self)

    @classmethod
    def from_json(cls, record: Any, where: Path | str) -> LearningCurve:
        """The curve in ``record`` (a run's ``evaluations.json``, or a study run's record); the
        list of evaluations that ``evaluations.json`` held before is read too."""
        if isinstance(record, list) and all(isinstance(e, dict) for e in record):
            record = {name: [entry.get(name) for entry in record] for name in CURVE_COLUMNS}
        columns = (
            {name: record.get(name) for name in CURVE_COLUMNS} if isinstance(record, dict) else {}
        )
        steps = columns.get("timesteps")
        for name in ADDED_COLUMNS:  # a curve written before the column: NaN at each point
            if isinstance(steps, list) and columns.get(name) is None:
                columns[name] = [None] * len(steps)
            if isinstance(columns.get(name), list):
                columns[name] = [float("nan") if v is None else v for v in columns[name]]
        lengths = {len(c) if isinstance(c, list) else -1 for c in columns.values()}
        if not columns or len(lengths) != 1 or -1 in lengths or None in columns["timesteps"]:
            raise RunError(f"corrupt learning curve {where}: not a column per {CURVE_COLUMNS}")
        return cls(list(record.get("eval_seeds") or []), **columns)

    @classmethod
    def read(cls, path: Path) -> LearningCurve:
        """A run's ``evaluations.json``; an empty curve when there is none yet."""
        if not path.is_file():
            return cls()
        return cls.from_json(read_json(path, "learning curve"), path)

    def write(self, path: Path) -> None:
        write_json_atomic(path, self.to_json())  # whole or absent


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
    runs); logs to TensorBoard (``eval/success_rate`` ...) and writes its ``curve`` (a
    :class:`LearningCurve`) to ``path`` after each point."""

    def __init__(
        self,
        every: int,
        env_kwargs: dict[str, Any],
        n_episodes: int,
        path: Path,
        curve: LearningCurve | None = None,
        episode_set: str = DEFAULTS.evaluation.episode_set,
    ):
        super().__init__(every)
        self.env_kwargs, self.path = env_kwargs, path
        self.seeds = evaluation_seeds(n_episodes, episode_set)
        self.curve = curve if curve is not None else LearningCurve()
        self.curve.eval_seeds = [self.seeds[0], self.seeds[-1]]

    def evaluate_now(self) -> EvaluationSummary:
        summary = evaluate_model(self.model, self.env_kwargs, self.seeds, "learned")
        self.curve.add(self.num_timesteps, summary)
        self.curve.write(self.path)
        if hasattr(self.model, "_logger"):  # not before learn() has set the logger up
            for key in ("success_rate", "peak_force", "stiffness_error", "mean_return"):
                self.logger.record(f"eval/{key}", getattr(summary, key))
        return summary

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
