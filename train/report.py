"""A single run's report: the trained policy beside the pure model and the expert replay on the
same evaluation episodes, written as ``results.{md,csv,json}``."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from stable_baselines3 import PPO
from stable_baselines3.common.vec_env import VecNormalize

from agents.evaluation import (
    EvaluationSummary,
    evaluate_model,
    evaluation_seeds,
    write_results,
)
from agents.stiffness_choices import MapEntry, evaluate_entries
from train.cli import signal_name
from train.run import env_choice
from train.run_config import env_kwargs_of

RUN_REFERENCES = (
    MapEntry("pure model (K_hat)", "prior", mode="residual"),
    MapEntry("expert replay (K_star)", "expert"),
)
"""A run's reference rows, named as its table prints them."""


def reference_summaries(
    seeds: list[int], env_kwargs: dict[str, Any] | None = None
) -> list[EvaluationSummary]:
    """The pure model (residual mode, a = 0: exact) and the expert replay (scratch mode, which
    represents ``K_star`` exactly) on the given evaluation episodes, with a run's robot, stiffness
    source and task (``env_kwargs``; the defaults when absent): the stiffness map's rows
    (``agents.stiffness_choices``), computed the way the study's reference rows are."""
    return evaluate_entries(list(RUN_REFERENCES), seeds, 1, env_choice(env_kwargs or {}))


def evaluate_run(
    model: PPO,
    venv: VecNormalize,
    args: Any,
    out: Path,
    stopped_by: int | None,
    wall_time: float,
) -> list[EvaluationSummary]:
    venv.training = False
    seeds = evaluation_seeds(args.eval_episodes)
    learned = evaluate_model(model, env_kwargs_of(args), seeds, f"PPO {args.mode}")
    summaries = [learned, *reference_summaries(seeds, env_kwargs_of(args))]
    write_results(
        summaries,
        out,
        extra={
            "timesteps": int(model.num_timesteps),
            "interrupted": stopped_by is not None,
            "stopped_by": None if stopped_by is None else signal_name(stopped_by),
            "wall_time_s": wall_time,
            "eval_seeds": [seeds[0], seeds[-1]],
            "fps": float(model.num_timesteps / max(wall_time, 1e-9)),
            "success_rate_gain_over_pure": learned.success_rate - summaries[1].success_rate,
        },
    )
    np.save(out / "eval_seeds.npy", np.array(seeds))
    return summaries
