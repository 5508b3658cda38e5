"""The one training run, used by ``train/ppo.py`` and the study (``train.study_runs``): a run's env
kwargs from its arguments, a fresh or resumed model with its training envs, and ``learn`` ended
at the next env step by Ctrl-C, SIGTERM or the study's stop; ``train_with_checkpoints`` adds what
a single run keeps (``config.json``, checkpoints on a schedule, the checkpoint at a stop)."""

from __future__ import annotations

import json
import signal
from collections.abc import Callable
from pathlib import Path
from typing import Any

import torch
from stable_baselines3 import PPO
from stable_baselines3.common.callbacks import BaseCallback, CallbackList
from stable_baselines3.common.vec_env import VecNormalize

from agents.evaluation import EVAL_SEED_OFFSET
from agents.ppo import make_ppo, make_training_env
from envs.tasks.peg_in_hole.config import VERSIONS, version_overrides
from train.callbacks import (
    CheckpointEveryN,
    ClippedSamples,
    FixedEpisodeEvaluation,
    LearningCurve,
    StopOnRequest,
)
from train.checkpoints import attach_normalizer, save_checkpoint
from train.cli import RunError, StopRequest, flag, signal_name, write_json_atomic
from train.provenance import run_config
from train.run_config import DEFAULTS, ENV_DEFAULTS, env_kwargs_of


def env_choice(env_kwargs: dict[str, Any]) -> dict[str, Any]:
    """The robot, stiffness source and config overrides that ``env_kwargs`` choose, where not the
    defaults: what the reference rows of a run's table must share with it."""
    chosen = {
        k: env_kwargs[k] for k, default in ENV_DEFAULTS if env_kwargs.get(k, default) != default
    }
    if env_kwargs.get("overrides"):  # --env-set: the references run on the same task
        chosen["overrides"] = env_kwargs["overrides"]
    return chosen


def start_training(
    env_kwargs: dict[str, Any],
    n_envs: int,
    seed: int,
    ppo: dict[str, Any],
    subprocess: bool = False,
    tensorboard_log: Path | None = None,
) -> tuple[PPO, VecNormalize]:
    """A fresh run's model and its normalised training envs (``ppo``: settings for
    :func:`agents.ppo.make_ppo`)."""
    venv = make_training_env(env_kwargs, n_envs, seed, subprocess)
    return make_ppo(venv, seed, tensorboard_log=tensorboard_log, **ppo), venv


def learn(
    model: PPO,
    callbacks: list[BaseCallback],
    steps: int,
    requested: Callable[[], bool],
    progress_bar: bool = False,
    fresh: bool = True,
) -> None:
    """``model.learn(steps)`` with ``callbacks``, ended at the next env step once ``requested()``
    is true; ``fresh=False`` continues a resumed run's step count."""
    if steps:
        model.learn(
            steps,
            callback=CallbackList([*callbacks, StopOnRequest(requested)]),
            progress_bar=progress_bar,
            reset_num_timesteps=fresh,
            tb_log_name="ppo",
        )


def overrides_hint(trained: dict[str, Any]) -> str:
    """How to resume a checkpoint trained with ``trained`` overrides: the task version whose
    overrides it holds (``--version``; v3's are none, so one always holds), then ``--env-set`` for
    the rest."""
    known = {version: version_overrides(version) for version in VERSIONS}
    held = {v: o for v, o in known.items() if all(trained.get(k) == x for k, x in o.items())}
    version = max(held, key=lambda v: len(held[v]))
    rest = {k: v for k, v in trained.items() if k not in held[version]}
    sets = " ".join(f"{path}={json.dumps(value)}" for path, value in rest.items())
    return f"with --version {version}" + (f" --env-set {sets}" if sets else " and no --env-set")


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
            if name == "overrides":
                hint = overrides_hint(trained or {})
            else:
                hint = f"with {flag(name)} {trained}"
            raise RunError(
                f"checkpoint {resume['path']} was trained with {name} {trained!r}; resume it "
                f"{hint}, got {given!r}"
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


def resumed_curve(out: Path, done: int) -> LearningCurve:
    """The learning curve up to the checkpoint a run resumes from: later points came from the
    training being redone and would otherwise be counted twice."""
    return LearningCurve.read(out / "evaluations.json").up_to(done)


def learn_until_stopped(
    model: PPO, callbacks: list[BaseCallback], steps: int, progress_bar: bool, fresh: bool
) -> int | None:
    """``model.learn(steps)``, ended at the next env step by Ctrl-C (SIGINT) or SIGTERM (what a
    scheduler sends before pre-empting a job); returns that signal, or ``None``. Ctrl-C is polled
    too, not raised: a ``KeyboardInterrupt`` inside ``SubprocVecEnv.step_wait``, after one
    worker's result was read and before the next, left ``close()`` waiting for a result already
    read, and the run hung (seen once in a fresh clone's signal test)."""
    with StopRequest((signal.SIGTERM, signal.SIGINT)) as request:
        try:
            learn(model, callbacks, steps, lambda: request.requested, progress_bar, fresh)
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
        model, venv = start_training(
            env_kwargs, args.n_envs, args.seed, ppo, args.subprocess, out / "tb"
        )
        done, curve = 0, None
    else:
        done = int(resume["meta"]["num_timesteps"])
        curve = resumed_curve(out, done)  # a corrupt curve is refused before any work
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
            min(args.eval_episodes, DEFAULTS.evaluation.curve_episodes),
            out / "evaluations.json",
            curve,
        )
        callbacks = [
            CheckpointEveryN(args.checkpoint_freq, out / "checkpoints", meta),
            evaluation,
            ClippedSamples(),  # TensorBoard's rollout/clipped_fraction
        ]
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
