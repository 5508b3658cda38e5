"""What a run folder records so that the run can be repeated: the arguments, the env's and PPO's
settings, the package versions and the code's commit (``config.json``)."""

from __future__ import annotations

import importlib.metadata
import json
import platform
import subprocess
from dataclasses import asdict
from pathlib import Path
from typing import Any

from envs import PegInHoleEnv, env_id
from envs.config import to_dict
from train.run_config import from_args
from train.stored import DEFAULT_ROBOT

PACKAGES = ("numpy", "torch", "gymnasium", "mujoco", "stable_baselines3")
"""The packages whose versions a run folder records (with Python's)."""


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
    """``config.json``: everything needed to repeat the run (``train/ppo.py --config``): its
    config tree (``train.run_config``; none where the PPO settings are unknown, a checkpoint's of
    before they were recorded), and the env's config tree it ran (``envs.config``)."""
    return {
        "args": json.loads(json.dumps(asdict(args))),  # as JSON reads it back (lists)
        "run_config": None if ppo is None else to_dict(from_args(args, ppo)),
        # the registered id of the run's task version and robot (its env_kwargs hold the version's
        # overrides, so that an evaluation of the run builds the same task)
        "env_id": env_id(args.version, env_kwargs.get("robot", DEFAULT_ROBOT)),
        "env_kwargs": env_kwargs,
        "env_config": to_dict(PegInHoleEnv.resolve_config(**env_kwargs)),  # the env's whole tree
        "ppo": ppo,
        "versions": package_versions(),
        **git_state(),
    }
