"""The reusable pieces of a training run: checkpoints (model + VecNormalize + metadata, always
together), periodic evaluation, Ctrl-C handling and the final comparison table."""

from __future__ import annotations

import json
import time
from dataclasses import asdict
from pathlib import Path
from typing import Any

import numpy as np
from stable_baselines3 import PPO
from stable_baselines3.common.callbacks import BaseCallback, CallbackList
from stable_baselines3.common.vec_env import VecNormalize

from agents.evaluation import (
    EVAL_SEED_OFFSET,
    EvaluationSummary,
    evaluate,
    evaluation_seeds,
    write_results,
)
from agents.policies import ExpertReplayPolicy, LearnedPolicy, PureModelPolicy
from agents.ppo import make_ppo, make_training_env, observation_signature


class RunError(Exception):
    """A bad input to a run: reported as one line, exit code 2, nothing overwritten."""


def env_kwargs_of(args: Any) -> dict[str, Any]:
    kwargs: dict[str, Any] = {"mode": args.mode}
    if args.mode == "residual":
        kwargs.update(
            residual_rotation=args.residual_rotation, beta=args.beta, max_rotation=args.max_rotation
        )
    return kwargs


# -- checkpoints ---------------------------------------------------------------------------------
def normalizer_path(model_path: Path) -> Path:
    return model_path.with_suffix(".vecnormalize.pkl")


def meta_path(model_path: Path) -> Path:
    return model_path.with_suffix(".json")


def save_checkpoint(model: PPO, venv: VecNormalize, path: Path, meta: dict[str, Any]) -> None:
    """A checkpoint is the model, its VecNormalize statistics and what it was trained on."""
    path.parent.mkdir(parents=True, exist_ok=True)
    model.save(path)
    venv.save(str(normalizer_path(path)))
    meta = meta | {"num_timesteps": int(model.num_timesteps)} | observation_signature(venv)
    meta_path(path).write_text(json.dumps(meta, indent=2))


def load_checkpoint(path_text: str, mode: str) -> dict[str, Any]:
    """Read and check a checkpoint; ``RunError`` for a missing, corrupt or mismatched one."""
    path = Path(path_text)
    if path.suffix != ".zip":
        path = path.with_suffix(".zip")
    for needed in (path, normalizer_path(path), meta_path(path)):
        if not needed.is_file():
            raise RunError(f"checkpoint file not found: {needed}")
    try:
        meta = json.loads(meta_path(path).read_text())
    except (OSError, json.JSONDecodeError) as error:
        raise RunError(f"corrupt checkpoint metadata {meta_path(path)}: {error}") from error
    if meta.get("mode") != mode:
        raise RunError(
            f"checkpoint {path} was trained in mode {meta.get('mode')!r}, not {mode!r} "
            f"(pass --mode {meta.get('mode')})"
        )
    try:
        model = PPO.load(path, device="cpu")
    except Exception as error:  # zipfile, pickle and torch errors alike
        raise RunError(f"corrupt checkpoint {path}: {type(error).__name__}: {error}") from error
    return {"path": path, "meta": meta, "model": model}


# -- callbacks -------------------------------------------------------------------------------------
class CheckpointEveryN(BaseCallback):
    """Saves ``checkpoints/step_<n>.zip`` and ``checkpoints/latest.zip`` every ``every`` steps."""

    def __init__(self, every: int, folder: Path, meta: dict[str, Any]):
        super().__init__()
        self.every, self.folder, self.meta = every, folder, meta
        self._next = every

    def _on_step(self) -> bool:
        if self.num_timesteps >= self._next:
            self._next += self.every
            venv = self.model.get_vec_normalize_env()
            save_checkpoint(
                self.model, venv, self.folder / f"step_{self.num_timesteps}.zip", self.meta
            )
            save_checkpoint(self.model, venv, self.folder / "latest.zip", self.meta)
        return True


class FixedEpisodeEvaluation(BaseCallback):
    """Every ``every`` steps, evaluates the current policy on the same fixed evaluation episodes;
    logs to TensorBoard (``eval/success_rate`` ...) and appends to ``evaluations.json`` (the
    learning curve)."""

    def __init__(
        self,
        every: int,
        env_kwargs: dict[str, Any],
        n_episodes: int,
        path: Path,
        history: list[dict] | None = None,
    ):
        super().__init__()
        self.every, self.env_kwargs, self.path = every, env_kwargs, path
        self.seeds = evaluation_seeds(n_episodes)
        self.history = history if history is not None else []
        self._next = every

    def evaluate_now(self) -> dict[str, Any]:
        venv = self.model.get_vec_normalize_env()
        summary, _ = evaluate(
            lambda env: LearnedPolicy(self.model, venv), self.env_kwargs, self.seeds, "learned"
        )
        entry = {"timesteps": int(self.num_timesteps), "wall_time": time.time()} | asdict(summary)
        self.history.append(entry)
        self.path.write_text(json.dumps(self.history, indent=2))
        if hasattr(self.model, "_logger"):  # not before learn() has set the logger up
            for key in ("success_rate", "peak_force", "stiffness_error", "mean_return"):
                self.logger.record(f"eval/{key}", entry[key])
        return entry

    def _on_step(self) -> bool:
        if self.num_timesteps >= self._next:
            self._next += self.every
            self.evaluate_now()
        return True


# -- the run ---------------------------------------------------------------------------------------
def train_with_checkpoints(args: Any, out: Path, resume: dict[str, Any] | None):
    """Train (or continue) PPO; returns ``(model, venv, interrupted)``. Ctrl-C saves a checkpoint
    and lets the caller evaluate what was learned so far."""
    env_kwargs = env_kwargs_of(args)
    out.mkdir(parents=True, exist_ok=True)
    config = {"args": asdict(args), "env_kwargs": env_kwargs}
    meta = {"mode": args.mode, "env_kwargs": env_kwargs, "seed": args.seed}
    history: list[dict] = []
    if resume is None:
        venv = make_training_env(env_kwargs, args.n_envs, args.seed, args.subprocess)
        model = make_ppo(venv, args.seed, tensorboard_log=out / "tb")
        done = 0
    else:
        # Fresh episodes after resuming: the training seed moves on by the steps already done
        # (and stays below the evaluation seeds).
        done = int(resume["meta"]["num_timesteps"])
        resumed_seed = (args.seed + done) % (EVAL_SEED_OFFSET - args.n_envs)
        raw = make_training_env(env_kwargs, args.n_envs, resumed_seed, args.subprocess)
        expected = list(resume["meta"]["observation_shape"])
        if list(raw.observation_space.shape) != expected:
            raw.close()
            raise RunError(
                f"checkpoint {resume['path']} has observations of shape {expected}, the env's "
                f"are {list(raw.observation_space.shape)}"
            )
        venv = VecNormalize.load(str(normalizer_path(resume["path"])), raw.venv)
        model = resume["model"]
        model.set_env(venv)
        model.tensorboard_log = str(out / "tb")
        config["resumed_from"] = str(resume["path"])
        evaluations = out / "evaluations.json"
        if evaluations.exists():
            history = json.loads(evaluations.read_text())
    (out / "config.json").write_text(json.dumps(config, indent=2))
    evaluation = FixedEpisodeEvaluation(
        args.eval_freq, env_kwargs, min(args.eval_episodes, 50), out / "evaluations.json", history
    )
    callbacks = CallbackList(
        [CheckpointEveryN(args.checkpoint_freq, out / "checkpoints", meta), evaluation]
    )
    interrupted = False
    try:
        remaining = max(args.total_timesteps - done, 0)
        if remaining:
            model.learn(
                remaining,
                callback=callbacks,
                progress_bar=args.progress_bar,
                reset_num_timesteps=resume is None,
                tb_log_name="ppo",
            )
    except KeyboardInterrupt:
        interrupted = True
        print(f"\ninterrupted at {model.num_timesteps} steps: saving a checkpoint")
        save_checkpoint(model, venv, out / "checkpoints" / "interrupted.zip", meta)
    save_checkpoint(model, venv, out / "checkpoints" / "latest.zip", meta)
    save_checkpoint(model, venv, out / "model.zip", meta)
    return model, venv, interrupted


def reference_summaries(seeds: list[int]) -> list[EvaluationSummary]:
    """The pure model (residual mode, a = 0: exact) and the expert replay (scratch mode, which
    represents ``K_star`` exactly) on the given evaluation episodes."""
    pure, _ = evaluate(
        PureModelPolicy,
        {"mode": "residual"},
        seeds,
        "pure model (K_hat)",
    )
    expert, _ = evaluate(ExpertReplayPolicy, {"mode": "scratch"}, seeds, "expert replay (K_star)")
    return [pure, expert]


def evaluate_run(
    model: PPO, venv: VecNormalize, args: Any, out: Path, interrupted: bool, wall_time: float
) -> list[EvaluationSummary]:
    venv.training = False
    seeds = evaluation_seeds(args.eval_episodes)
    learned, _ = evaluate(
        lambda env: LearnedPolicy(model, venv), env_kwargs_of(args), seeds, f"PPO {args.mode}"
    )
    summaries = [learned, *reference_summaries(seeds)]
    write_results(
        summaries,
        out,
        extra={
            "timesteps": int(model.num_timesteps),
            "interrupted": interrupted,
            "wall_time_s": wall_time,
            "eval_seeds": [seeds[0], seeds[-1]],
            "fps": float(model.num_timesteps / max(wall_time, 1e-9)),
            "success_rate_gain_over_pure": learned.success_rate - summaries[1].success_rate,
        },
    )
    np.save(out / "eval_seeds.npy", np.array(seeds))
    return summaries
