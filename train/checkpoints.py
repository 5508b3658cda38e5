"""Checkpoints: the model, its VecNormalize statistics and what it was trained on, always saved and
read together; every read checked, so that a missing or corrupt file is a ``RunError`` that names
it, before any work."""

from __future__ import annotations

import pickle
from pathlib import Path
from typing import Any

from stable_baselines3 import PPO
from stable_baselines3.common.vec_env import VecEnv, VecNormalize

from agents.ppo import observation_signature
from train.cli import RunError, read_json, write_json_atomic


def before_v3(recorded: dict[str, Any]) -> dict[str, Any]:
    """A run's recorded residual kwargs as v3 reads them: runs before v3 name no
    ``residual_parameterization`` and trained the eigen residual (v3's default is another)."""
    if recorded.get("mode") == "residual" and "residual_parameterization" not in recorded:
        return recorded | {"residual_parameterization": "eigen"}
    return recorded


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
