"""The env's configuration as one tree: a frozen dataclass per part (the action mode, the
controller, the reward's scales, the prior's schedules, the task with its operator model), one
default per value, and dotted overrides (``"mode.beta"``, ``"task.stiffness_gain"``,
``"task.strategy.push_lean"``) that the env's ``overrides`` kwarg, ``train/ppo.py --env-set`` and a
run's ``config.json`` all take. The env's flat kwargs (``beta=2.0``) are aliases of the tree's
paths (``FLAT_PATHS``).

    config = override(EnvConfig(), {"mode.beta": 2.0, "task.strategy.push_lean": (0.08, 0.12)})
    gymnasium.make("envs:PegInHole-v3", config=config)  # or overrides={...}, or beta=2.0
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from envs import mjcf
from envs.modes import MODE_DEFAULTS
from envs.tasks.peg_in_hole import TaskConfig

XML_TIMESTEP = float(mjcf.numbers("scene.xml", "option", None, "timestep")[0])  # s (3.125 ms)


@dataclass(frozen=True)
class ModeConfig:
    """The action mode (``envs.modes``) and its options; each mode reads the ones it has."""

    name: str = "residual"  # residual, prior, scratch or diagonal
    residual_parameterization: str = MODE_DEFAULTS["residual_parameterization"]
    residual_frame: str = MODE_DEFAULTS["residual_frame"]
    residual_bounds: tuple[float, float] = MODE_DEFAULTS["residual_bounds"]
    residual_rotation: bool = MODE_DEFAULTS["residual_rotation"]
    beta: float = MODE_DEFAULTS["beta"]
    max_rotation: float = MODE_DEFAULTS["max_rotation"]
    stiffness_range: tuple[float, float] = MODE_DEFAULTS["stiffness_range"]
    origin_stiffness: tuple[tuple[float, ...], ...] | None = None  # 3x3 N/m: scratch's a = 0


@dataclass(frozen=True)
class ControllerConfig:
    """The impedance controller's damping and the control and physics steps (s)."""

    damping_ratio: float = 1.0
    control_dt: float = 0.05
    physics_timestep: float = XML_TIMESTEP


@dataclass(frozen=True)
class RewardConfig:
    """The reward's scales (the terms are ``info["reward_*"]``)."""

    progress_weight: float = 1.0
    success_bonus: float = 5.0
    force_weight: float = 0.5
    failure_penalty: float = 5.0
    prior_weight: float = 0.1


@dataclass(frozen=True)
class PriorConfig:
    """Whose ``K_hat`` / ``K_star`` schedules the episode uses, and whose ``K_hat`` it shows."""

    stiffness_source: str = "own"  # own, shuffled or mean
    observed_prior: str | None = None  # None: stiffness_source's; "none": the fields at zero


@dataclass(frozen=True)
class EnvConfig:
    """The whole env: ``robot`` and the parts' trees (``task.strategy`` is the operator model)."""

    robot: str = "floating_peg"
    mode: ModeConfig = field(default_factory=ModeConfig)
    controller: ControllerConfig = field(default_factory=ControllerConfig)
    reward: RewardConfig = field(default_factory=RewardConfig)
    prior: PriorConfig = field(default_factory=PriorConfig)
    task: TaskConfig = field(default_factory=TaskConfig)


FLAT_PATHS: dict[str, str] = {
    "mode": "mode.name",
    "robot": "robot",
    **{name: f"mode.{name}" for name in MODE_DEFAULTS},
    "origin_stiffness": "mode.origin_stiffness",
    "stiffness_source": "prior.stiffness_source",
    "observed_prior": "prior.observed_prior",
    **{f.name: f"controller.{f.name}" for f in dataclasses.fields(ControllerConfig)},
    **{f.name: f"reward.{f.name}" for f in dataclasses.fields(RewardConfig)},
    "task": "task",
}
"""Each flat env kwarg's path in the tree."""


def _as_field_value(current: Any, value: Any) -> Any:
    """JSON's lists as the tuples the tree holds (ranges, a 3x3 stiffness), NumPy arrays too."""
    if hasattr(value, "tolist") and not isinstance(value, (str, bytes)):
        value = value.tolist()
    if isinstance(value, list):
        return tuple(_as_field_value(None, item) for item in value)
    if isinstance(current, float) and isinstance(value, int) and not isinstance(value, bool):
        return float(value)
    return value


def override(config: Any, changes: Mapping[str, Any]) -> Any:
    """``config`` with each dotted path of ``changes`` set (``{"mode.beta": 2.0}``; a path to a
    part, ``"task"``, sets the whole part). ``ValueError`` names an unknown path and the fields
    there; the parts check their values as they are built."""
    for path, value in changes.items():
        config = _set(config, path.split("."), value, path)
    return config


def _set(node: Any, keys: list[str], value: Any, path: str) -> Any:
    names = [f.name for f in dataclasses.fields(node)]
    head = keys[0]
    if head not in names:
        raise ValueError(f"unknown config path {path!r}: {head!r} is not one of {names}")
    current = getattr(node, head)
    if len(keys) > 1:
        if not dataclasses.is_dataclass(current):
            raise ValueError(f"unknown config path {path!r}: {head!r} holds a value, not fields")
        new = _set(current, keys[1:], value, path)
    elif dataclasses.is_dataclass(current) and isinstance(value, Mapping):
        new = override(current, value)  # a part given as a dict of its fields
    else:
        new = _as_field_value(current, value)
    return dataclasses.replace(node, **{head: new})


def from_flat(base: EnvConfig, **kwargs: Any) -> EnvConfig:
    """``base`` with the env's flat kwargs set at their paths (``beta=2.0`` is ``mode.beta``)."""
    unknown = set(kwargs) - set(FLAT_PATHS)
    if unknown:
        raise ValueError(f"unknown env kwarg(s) {sorted(unknown)}; known: {sorted(FLAT_PATHS)}")
    return override(base, {FLAT_PATHS[name]: value for name, value in kwargs.items()})


def to_dict(config: Any) -> dict[str, Any]:
    """The tree as JSON types (tuples as lists): what a run's ``config.json`` records; ``override(
    EnvConfig(), to_dict(config))`` gives ``config`` back."""
    return _jsonable(dataclasses.asdict(config))


def _jsonable(value: Any) -> Any:
    if isinstance(value, dict):
        return {key: _jsonable(item) for key, item in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(item) for item in value]
    return value


def resolve(
    config: EnvConfig | None = None, overrides: Mapping[str, Any] | None = None, **flat: Any
) -> EnvConfig:
    """The tree an env of these kwargs runs (``env.config``): ``config`` (``None``: the
    defaults), then the flat kwargs that differ from their defaults, then ``overrides``."""
    if config is not None and not isinstance(config, EnvConfig):
        raise ValueError(f"config must be an EnvConfig, got {type(config).__name__}")
    given = {name: value for name, value in flat.items() if _differs(name, value)}
    return override(from_flat(config or DEFAULT, **given), overrides or {})


DEFAULT = EnvConfig()
"""Every value's one default (the env's flat kwargs read theirs here)."""


def _differs(name: str, value: Any) -> bool:
    if name not in FLAT_PATHS:
        raise ValueError(f"unknown env kwarg {name!r}; known: {sorted(FLAT_PATHS)}")
    if name == "task":  # the whole part; None: not given
        return value is not None
    default = DEFAULT
    for key in FLAT_PATHS[name].split("."):
        default = getattr(default, key)
    if value is None or default is None:
        return value is not default
    return not np.array_equal(np.asarray(value), np.asarray(default))
