"""A run's ``config.json``: the keys it holds and its reader for ``train/ppo.py --config`` (the
run config tree, ``train.run_config``, where the run recorded one; the ``args`` and ``ppo``
sections of older runs), each value checked, an error naming it."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from agents.ppo import ppo_settings
from envs.tasks.peg_in_hole.config import VERSIONS
from train.cli import RunError, checked_ppo, read_json
from train.run_config import (
    ARG_PATHS,
    DEFAULTS,
    arg_values,
    dotted_paths,
    from_dict,
    to_dict,
    value_at,
)

CONFIG_KEYS = (
    "args",
    "run_config",
    "env_id",
    "env_kwargs",
    "env_config",
    "ppo",
    "versions",
    "git_commit",
    "git_dirty",
    "resumed_from",
)
"""The keys of a run's ``config.json``: ``run_config`` (the tree; absent in runs before it),
``args`` (the flags) and ``ppo`` are read back by ``--config``, the others record what the run
was (they follow from the tree or describe the machine and code)."""


def check_section(path: Path, name: str, values: Any, defaults: dict[str, Any]) -> dict[str, Any]:
    """``values`` must be an object whose keys are among ``defaults`` and whose values have the
    defaults' types (an int may stand for a float)."""
    if not isinstance(values, dict):
        raise RunError(f"config {path}: {name} must be an object, got {values!r}")
    for key, value in values.items():
        if key not in defaults:
            raise RunError(
                f"config {path}: unknown key {name}.{key} (known: {', '.join(sorted(defaults))})"
            )
        expected = type(defaults[key])
        number = isinstance(value, (int, float)) and not isinstance(value, bool)
        if expected is tuple:  # JSON's list
            ok = isinstance(value, list) and all(isinstance(item, str) for item in value)
        else:
            ok = number if expected is float else type(value) is expected
        if not ok:
            raise RunError(
                f"config {path}: {name}.{key} must be of type {expected.__name__}, got {value!r}"
            )
    return values


def read_config(path: Path, defaults: dict[str, Any]) -> tuple[dict[str, Any], dict[str, Any]]:
    """The flags (``defaults``: every flag's) and PPO settings of a run's ``config.json``: its
    tree where it records one (its ``args`` and ``ppo`` must agree with it), else its ``args``
    and ``ppo`` sections as older runs wrote them, checked key by key. A config never grants
    ``--force``: repeating a run into a finished run's folder takes the flag on the command
    line."""
    config = read_json(path, "config")
    if not isinstance(config, dict):
        raise RunError(f"corrupt config {path}: not a JSON object")
    for key in config:
        if key not in CONFIG_KEYS:
            raise RunError(f"config {path}: unknown key {key} (known: {', '.join(CONFIG_KEYS)})")
    args = check_section(path, "args", config.get("args", {}), defaults)
    ppo = checked_ppo(path, check_section(path, "ppo", config.get("ppo") or {}, ppo_settings()))
    if config.get("run_config") is not None:
        return _with_tree(path, config["run_config"], args, ppo)
    if args.get("mode", "residual") == "residual" and "residual_parameterization" not in args:
        args["residual_parameterization"] = "eigen"  # a run before v3: the eigen residual
    if "version" not in args and "git_commit" in config:  # a run's own config, before versions
        env_id = str(config.get("env_id", ""))
        args["version"] = next((v for v in VERSIONS if env_id.endswith(f"-{v}")), "v3")
    return {key: value for key, value in args.items() if key != "force"}, ppo


def _with_tree(
    path: Path, data: Any, args: dict[str, Any], ppo: dict[str, Any]
) -> tuple[dict[str, Any], dict[str, Any]]:
    """A config's flags and PPO settings from its tree; ``RunError`` where the tree is bad or its
    ``args`` or ``ppo`` section says otherwise (an edit of one but not the other), or where it
    sets a value that no flag of ``train/ppo.py`` sets (a run of it would not keep it)."""
    if not isinstance(data, dict):
        raise RunError(f"config {path}: run_config must be an object, got {data!r}")
    try:
        tree = from_dict(data)
    except ValueError as error:
        raise RunError(f"config {path}: run_config: {error}") from None
    flagged = set(ARG_PATHS.values())
    for where in dotted_paths(DEFAULTS, to_dict(DEFAULTS)):
        held, default = value_at(tree, where), value_at(DEFAULTS, where)
        if where not in flagged and not where.startswith("ppo.") and held != default:
            raise RunError(
                f"config {path}: run_config's {where} is {held!r}, but a train/ppo.py run has "
                f"{default!r} there (no flag sets it; the study's runs do: train/benchmark.py)"
            )
    values, settings = arg_values(tree), tree.ppo.settings()
    recorded = {f"args.{k}": v for k, v in args.items()} | {f"ppo.{k}": v for k, v in ppo.items()}
    for key, value in recorded.items():
        name = key.partition(".")[2]
        held = (values if key.startswith("args.") else settings).get(name, value)
        if (list(held) if isinstance(held, tuple) else held) != value:
            where = ARG_PATHS[name] if key.startswith("args.") else key
            raise RunError(
                f"config {path}: {key} is {value!r} but run_config's {where} is {held!r}; "
                "edit both, or only run_config"
            )
    rest = {key: value for key, value in args.items() if key not in values and key != "force"}
    return values | rest, settings
