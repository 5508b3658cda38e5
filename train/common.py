"""The reusable pieces of a training run: checkpoints (model + VecNormalize + metadata, always
together), periodic evaluation and checkpoints on a schedule anchored at step 0 (so a resumed run
continues it), stopping on Ctrl-C or SIGTERM, what a run folder records to be repeated, and the
final comparison table."""

from __future__ import annotations

import importlib.metadata
import pickle
import platform
import signal
import subprocess
import time
from dataclasses import asdict
from pathlib import Path
from typing import Any

import numpy as np
import torch
from stable_baselines3 import PPO
from stable_baselines3.common.callbacks import BaseCallback, CallbackList
from stable_baselines3.common.vec_env import VecEnv, VecNormalize

from agents.evaluation import (
    EVAL_SEED_OFFSET,
    EvaluationSummary,
    evaluate,
    evaluate_model,
    evaluation_seeds,
    write_results,
)
from agents.policies import ExpertReplayPolicy, PureModelPolicy
from agents.ppo import make_ppo, make_training_env, observation_signature
from train.cli import RunError, StopRequest, flag, read_json, signal_name, write_json_atomic

__all__ = ["RunError"]  # re-exported: scripts and tests import it from here

PACKAGES = ("numpy", "torch", "gymnasium", "mujoco", "stable_baselines3")
"""The packages whose versions a run folder records (with Python's)."""


ENV_DEFAULTS = (("robot", "floating_peg"), ("stiffness_source", "own"))
"""The run arguments that choose the env's robot and schedules, with their defaults."""


def env_choice(env_kwargs: dict[str, Any]) -> dict[str, Any]:
    """The robot and stiffness source that ``env_kwargs`` choose, where not the defaults: what
    the reference rows of a run's table must share with it."""
    return {
        k: env_kwargs[k] for k, default in ENV_DEFAULTS if env_kwargs.get(k, default) != default
    }


def before_v3(recorded: dict[str, Any]) -> dict[str, Any]:
    """A run's recorded residual kwargs as v3 reads them: runs before v3 name no
    ``residual_parameterization`` and trained the eigen residual (v3's default is another)."""
    if recorded.get("mode") == "residual" and "residual_parameterization" not in recorded:
        return recorded | {"residual_parameterization": "eigen"}
    return recorded


def env_kwargs_of(args: Any) -> dict[str, Any]:
    """The env's kwargs of a run: its mode, its robot and stiffness source where they are not the
    defaults (a default run's kwargs stay those of earlier runs), and in residual mode its
    bounds."""
    kwargs: dict[str, Any] = {"mode": args.mode}
    for name, default in ENV_DEFAULTS:
        value = getattr(args, name, default)
        if value != default:
            kwargs[name] = value
    if args.mode == "residual" and args.residual_parameterization == "eigen":
        kwargs.update(
            residual_parameterization="eigen",
            residual_rotation=args.residual_rotation,
            beta=args.beta,
            max_rotation=args.max_rotation,
        )
    elif args.mode == "residual":
        kwargs.update(residual_parameterization="log_euclidean", residual_frame=args.residual_frame)
    return kwargs


# -- what a run folder records -------------------------------------------------------------------
def package_versions() -> dict[str, str]:
    """Python's and the numerical packages' versions: a repeat on other versions may differ."""
    versions = {"python": platform.python_version()}
    for name in PACKAGES:
        try:
            versions[name] = importlib.metadata.version(name)
        except importlib.metadata.PackageNotFoundError:
            versions[name] = "not installed"
    return versions


def git_state() -> dict[str, Any]:
    """The code's commit and whether the checkout had changes (``None`` outside a git checkout)."""
    root = Path(__file__).resolve().parents[1]

    def git(*command: str) -> str:
        done = subprocess.run(
            ["git", *command], cwd=root, capture_output=True, text=True, timeout=30, check=True
        )
        return done.stdout.strip()

    try:
        return {"git_commit": git("rev-parse", "HEAD"), "git_dirty": bool(git("status", "-s"))}
    except (OSError, subprocess.SubprocessError):
        return {"git_commit": None, "git_dirty": None}


def run_config(args: Any, env_kwargs: dict[str, Any], ppo: dict[str, Any] | None) -> dict[str, Any]:
    """``config.json``: everything needed to repeat the run (``train/ppo.py --config``)."""
    return {
        "args": asdict(args),
        "env_kwargs": env_kwargs,
        "ppo": ppo,
        "versions": package_versions(),
        **git_state(),
    }


# -- checkpoints ---------------------------------------------------------------------------------
META_KEYS = {"mode": str, "env_kwargs": dict, "num_timesteps": int, "observation_shape": list}
"""What a checkpoint's metadata must hold to be resumed or evaluated, and of which type."""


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
    write_json_atomic(meta_path(path), meta)


def checkpoint_path(path_text: str) -> Path:
    path = Path(path_text)
    return path if path.suffix == ".zip" else path.with_suffix(".zip")


def read_meta(path: Path) -> dict[str, Any]:
    """A checkpoint's metadata (``<name>.json`` beside ``<name>.zip``), checked for its keys."""
    meta = read_json(meta_path(path), "checkpoint metadata")
    if not isinstance(meta, dict):
        raise RunError(f"corrupt checkpoint metadata {meta_path(path)}: not a JSON object")
    for key, kind in META_KEYS.items():
        if not isinstance(meta.get(key), kind):
            raise RunError(
                f"corrupt checkpoint metadata {meta_path(path)}: {key} must be a "
                f"{kind.__name__}, got {meta.get(key)!r}"
            )
    return meta


def load_checkpoint(path_text: str, mode: str | None = None) -> dict[str, Any]:
    """Read and check a checkpoint (of ``mode`` if given): its path, metadata, model and the
    VecNormalize statistics (not yet attached to envs: :func:`attach_normalizer`). ``RunError``
    for a missing, corrupt or mismatched one."""
    path = checkpoint_path(path_text)
    for needed in (path, normalizer_path(path), meta_path(path)):
        if not needed.is_file():
            raise RunError(f"checkpoint file not found: {needed}")
    meta = read_meta(path)
    meta["env_kwargs"] = before_v3(meta["env_kwargs"])
    if mode is not None and meta["mode"] != mode:
        raise RunError(
            f"checkpoint {path} was trained in mode {meta['mode']!r}, not {mode!r} "
            f"(pass --mode {meta['mode']})"
        )
    try:
        model = PPO.load(path, device="cpu")
    except Exception as error:  # zipfile, pickle and torch errors alike
        raise RunError(f"corrupt checkpoint {path}: {type(error).__name__}: {error}") from error
    normalizer = load_normalizer(normalizer_path(path))
    return {"path": path, "meta": meta, "model": model, "normalizer": normalizer}


def load_normalizer(path: Path) -> VecNormalize:
    """Unpickle VecNormalize statistics (what ``VecNormalize.load`` does before attaching envs)."""
    try:
        with open(path, "rb") as file:
            normalizer = pickle.load(file)
    except Exception as error:  # any unpickling error: truncated, garbage, missing classes
        raise RunError(f"corrupt normalizer {path}: {type(error).__name__}: {error}") from error
    if not isinstance(normalizer, VecNormalize):
        raise RunError(f"corrupt normalizer {path}: holds a {type(normalizer).__name__}")
    return normalizer


def attach_normalizer(checkpoint: dict[str, Any], venv: VecEnv) -> VecNormalize:
    """The checkpoint's VecNormalize statistics around ``venv``, whose observations must have
    the shape the checkpoint was trained on."""
    expected = list(checkpoint["meta"]["observation_shape"])
    if list(venv.observation_space.shape) != expected:
        raise RunError(
            f"checkpoint {checkpoint['path']} has observations of shape {expected}, the env's "
            f"are {list(venv.observation_space.shape)}"
        )
    normalizer = checkpoint["normalizer"]
    normalizer.set_venv(venv)
    return normalizer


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


# -- callbacks -------------------------------------------------------------------------------------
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
    """Ends ``learn()`` at the next env step once ``requested()`` is true (a signal arrived)."""

    def __init__(self, requested):
        super().__init__()
        self.requested = requested

    def _on_step(self) -> bool:
        return not self.requested()


# -- the run ---------------------------------------------------------------------------------------
def _fresh(args: Any, env_kwargs: dict[str, Any], ppo: dict[str, Any], out: Path):
    venv = make_training_env(env_kwargs, args.n_envs, args.seed, args.subprocess)
    return make_ppo(venv, args.seed, tensorboard_log=out / "tb", **ppo), venv


def _resumed(args: Any, env_kwargs: dict[str, Any], resume: dict[str, Any], out: Path):
    # Fresh episodes after resuming: the training seed moves on by the steps already done
    # (and its envs' seeds, seed x n_envs + i, stay below the evaluation seeds).
    trained_with = resume["model"].n_envs
    if trained_with != args.n_envs:
        raise RunError(
            f"checkpoint {resume['path']} was trained with {trained_with} envs (a rollout of "
            f"{trained_with} x {resume['model'].n_steps} steps); resume it with --n-envs "
            f"{trained_with}, got {args.n_envs}"
        )
    recorded, defaults = resume["meta"]["env_kwargs"], dict(ENV_DEFAULTS)
    for name in dict.fromkeys([*defaults, *recorded, *env_kwargs]):
        trained = recorded.get(name, defaults.get(name))
        given = env_kwargs.get(name, defaults.get(name))
        if trained != given:
            raise RunError(
                f"checkpoint {resume['path']} was trained with {name} {trained!r}; resume it "
                f"with {flag(name)} {trained}, got {given!r}"
            )
    resumed_seed = (args.seed + int(resume["meta"]["num_timesteps"])) % (
        EVAL_SEED_OFFSET // args.n_envs
    )
    raw = make_training_env(env_kwargs, args.n_envs, resumed_seed, args.subprocess)
    try:
        venv = attach_normalizer(resume, raw.venv)
    except RunError:
        raw.close()
        raise
    model = resume["model"]
    model.set_env(venv)
    model.tensorboard_log = str(out / "tb")
    return model, venv


def resumed_history(out: Path, done: int) -> list[dict[str, Any]]:
    """The learning curve up to the checkpoint a run resumes from: later points came from the
    training being redone and would otherwise be counted twice."""
    return [entry for entry in read_curve(out / "evaluations.json") if entry["timesteps"] <= done]


def learn_until_stopped(
    model: PPO, callbacks: list[BaseCallback], steps: int, progress_bar: bool, fresh: bool
) -> int | None:
    """``model.learn(steps)``, ended early by Ctrl-C or, at the next env step, by SIGTERM (what a
    scheduler sends before pre-empting a job); returns that signal, or ``None``."""
    with StopRequest() as request:
        stop = StopOnRequest(lambda: request.requested)
        try:
            if steps:
                model.learn(
                    steps,
                    callback=CallbackList([*callbacks, stop]),
                    progress_bar=progress_bar,
                    reset_num_timesteps=fresh,
                    tb_log_name="ppo",
                )
        except KeyboardInterrupt:
            return signal.SIGINT
    return request.signum


def train_with_checkpoints(
    args: Any, out: Path, resume: dict[str, Any] | None, ppo: dict[str, Any]
) -> tuple[PPO, VecNormalize, int | None]:
    """Train (or continue) PPO; returns ``(model, venv, stopped_by)``: the signal (SIGINT for
    Ctrl-C, SIGTERM) that stopped training early, after a checkpoint was saved, or ``None``."""
    torch.set_num_threads(1)  # PPO's 64-unit networks: more threads only contend with the envs
    env_kwargs = env_kwargs_of(args)
    out.mkdir(parents=True, exist_ok=True)
    if resume is None:
        model, venv = _fresh(args, env_kwargs, ppo, out)
        done, history = 0, []
    else:
        done = int(resume["meta"]["num_timesteps"])
        history = resumed_history(out, done)  # a corrupt curve is refused before any work
        model, venv = _resumed(args, env_kwargs, resume, out)
        ppo = resume["meta"].get("ppo")  # the checkpoint's model, not the command line, has them
    try:  # --subprocess: the workers ignore the stop signals; they end when the envs close
        config = run_config(args, env_kwargs, ppo)
        if resume is not None:
            config["resumed_from"] = str(resume["path"])
        write_json_atomic(out / "config.json", config)
        meta = {"mode": args.mode, "env_kwargs": env_kwargs, "seed": args.seed, "ppo": ppo}
        evaluation = FixedEpisodeEvaluation(
            args.eval_freq,
            env_kwargs,
            min(args.eval_episodes, 50),
            out / "evaluations.json",
            history,
        )
        callbacks = [CheckpointEveryN(args.checkpoint_freq, out / "checkpoints", meta), evaluation]
        steps = max(args.total_timesteps - done, 0)
        stopped_by = learn_until_stopped(model, callbacks, steps, args.progress_bar, resume is None)
        if stopped_by is not None:
            print(
                f"\n{signal_name(stopped_by)} at {model.num_timesteps} steps: saving a checkpoint",
                flush=True,
            )
            save_checkpoint(model, venv, out / "checkpoints" / "interrupted.zip", meta)
        save_checkpoint(model, venv, out / "checkpoints" / "latest.zip", meta)
        save_checkpoint(model, venv, out / "model.zip", meta)
    except BaseException:
        venv.close()
        raise
    return model, venv, stopped_by


def reference_summaries(
    seeds: list[int], env_kwargs: dict[str, Any] | None = None
) -> list[EvaluationSummary]:
    """The pure model (residual mode, a = 0: exact) and the expert replay (scratch mode, which
    represents ``K_star`` exactly) on the given evaluation episodes, with a run's robot and
    stiffness source (``env_kwargs``; the defaults when absent)."""
    same = env_choice(env_kwargs or {})
    pure, _ = evaluate(PureModelPolicy, {"mode": "residual"} | same, seeds, "pure model (K_hat)")
    expert, _ = evaluate(
        ExpertReplayPolicy, {"mode": "scratch"} | same, seeds, "expert replay (K_star)"
    )
    return [pure, expert]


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
