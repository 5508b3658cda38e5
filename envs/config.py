"""The env's configuration as one tree: a frozen dataclass per part (the action mode, the
controller, the reward's scales, the prior's schedules, and the task's own config, with its
operator model), one default per value, and dotted overrides (``"mode.beta"``,
``"task.stiffness_gain"``, ``"task.strategy.push_lean"``) that the env's ``overrides`` kwarg,
``train/ppo.py --env-set`` and a run's ``config.json`` all take. The env's flat kwargs
(``residual_frame="task"``) are aliases of the tree's paths (``FLAT_PATHS``).

The task is a parameter of the tree: ``EnvConfig.task`` holds a task's config (whose type the
task's folder gives, an ``envs.tasks.base.Task``), so nothing here imports a task; a task's env
holds its tree at every default (``PegInHoleEnv.default_config``) and resolves its kwargs against
it (``resolve_config``).

    config = override(
        PegInHoleEnv.default_config,
        {"mode.residual_bounds": (2.0, 1.5), "task.stiffness_gain": 2.2},
    )
    gymnasium.make("envs:PegInHole-v3", config=config)  # or overrides={...}
"""

from __future__ import annotations

import dataclasses
import math
import numbers
from collections.abc import Mapping
from dataclasses import dataclass, field
from functools import cache
from typing import Any

import numpy as np

from envs import mjcf
from envs.modes import (
    MODE_DEFAULTS,
    MODES,
    RESIDUAL_FRAMES,
    RESIDUAL_PARAMETERIZATIONS,
    ActionMode,
    make_mode,
)
from envs.robots import ROBOTS
from envs.schedules import CONSTANT_SOURCES, STIFFNESS_SOURCES
from envs.tasks.base import Task

XML_TIMESTEP = float(mjcf.numbers("scene.xml", "option", None, "timestep")[0])  # s (3.125 ms)


def _is_number(value: Any, positive: bool) -> bool:
    """A finite real number, not a bool (``positive``: above zero)."""
    number = isinstance(value, numbers.Real) and not isinstance(value, bool)
    return number and math.isfinite(value) and (not positive or value > 0)


def field_name(part: Any, name: str) -> str:
    """How an error names a part's field: ``Part.field`` (``ModeConfig.beta``), or its path where
    the part's class says where it sits in its tree (``config_path = "budget"``:
    ``budget.total_timesteps``; ``""``: the tree's top)."""
    prefix = getattr(type(part), "config_path", type(part).__name__)
    return f"{prefix}.{name}" if prefix else name


def check_numbers(part: Any, names: tuple[str, ...], positive: bool = False) -> None:
    """Each field in ``names`` a finite real number (``positive``: above zero), by name."""
    for name in names:
        value = getattr(part, name)
        if not _is_number(value, positive):
            kind = "a positive number" if positive else "a finite number"
            raise ValueError(f"{field_name(part, name)} must be {kind}, got {value!r}")


def _check_pair(part: Any, name: str) -> None:
    """A ``(first, second)`` pair of positive numbers, by name."""
    value = getattr(part, name)
    pair = isinstance(value, tuple) and len(value) == 2
    if not pair or not all(_is_number(v, positive=True) for v in value):
        raise ValueError(f"{field_name(part, name)} must be two positive numbers, got {value!r}")


def check_choice(part: Any, name: str, choices: tuple) -> None:
    value = getattr(part, name)
    if value not in choices:
        raise ValueError(f"{field_name(part, name)} must be one of {choices}, got {value!r}")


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

    def __post_init__(self) -> None:  # each value alone; make_mode checks how they combine
        check_choice(self, "name", tuple(MODES))
        check_choice(self, "residual_parameterization", RESIDUAL_PARAMETERIZATIONS)
        check_choice(self, "residual_frame", RESIDUAL_FRAMES)
        check_choice(self, "residual_rotation", (True, False))
        check_numbers(self, ("beta", "max_rotation"), positive=True)
        _check_pair(self, "residual_bounds")
        _check_pair(self, "stiffness_range")
        low, high = self.stiffness_range
        if not low < high:  # every mode: the full-authority modes' range, the residual's clip
            raise ValueError(
                f"ModeConfig.stiffness_range must be (low, high) with low < high, got "
                f"{self.stiffness_range!r}"
            )


def action_mode(mode: ModeConfig) -> ActionMode:
    """The action mode a ``ModeConfig`` describes (``make_mode`` checks how its values combine)."""
    origin = mode.origin_stiffness
    return make_mode(
        mode.name,
        residual_rotation=mode.residual_rotation,
        beta=mode.beta,
        max_rotation=mode.max_rotation,
        stiffness_range=tuple(mode.stiffness_range),
        origin_stiffness=None if origin is None else np.asarray(origin),
        residual_parameterization=mode.residual_parameterization,
        residual_frame=mode.residual_frame,
        residual_bounds=tuple(mode.residual_bounds),
    )


@dataclass(frozen=True)
class ControllerConfig:
    """The impedance controller's damping and the control and physics steps (s)."""

    damping_ratio: float = 1.0
    control_dt: float = 0.05
    physics_timestep: float = XML_TIMESTEP

    def __post_init__(self) -> None:
        check_numbers(self, ("damping_ratio", "control_dt", "physics_timestep"), positive=True)

    @property
    def frame_skip(self) -> int:
        """Physics steps per control step."""
        return int(round(self.control_dt / self.physics_timestep))

    def check_combination(self) -> None:
        """A control step is a whole number of physics steps (checked on the whole tree, as
        dotted overrides set one value at a time)."""
        skip = self.frame_skip
        if skip < 1 or abs(skip * self.physics_timestep - self.control_dt) > 1e-9:
            raise ValueError(
                f"control_dt ({self.control_dt}) must be a whole number of physics_timestep "
                f"({self.physics_timestep})"
            )


@dataclass(frozen=True)
class RewardConfig:
    """The reward's scales (the terms are ``info["reward_*"]``)."""

    progress_weight: float = 1.0
    success_bonus: float = 5.0
    force_weight: float = 0.5
    failure_penalty: float = 5.0
    prior_weight: float = 0.1

    def __post_init__(self) -> None:
        check_numbers(self, tuple(f.name for f in dataclasses.fields(self)))


@dataclass(frozen=True)
class PriorConfig:
    """Whose ``K_hat`` / ``K_star`` schedules the episode uses, and whose ``K_hat`` it shows."""

    stiffness_source: str = "own"  # one of STIFFNESS_SOURCES (envs.schedules)
    observed_prior: str | None = None  # None: stiffness_source's; "none": the fields at zero
    constant_stiffness: tuple[tuple[float, ...], ...] | None = None  # 3x3 N/m: "constant"'s

    def __post_init__(self) -> None:  # the values' kinds; check_combination how they combine
        check_choice(self, "stiffness_source", STIFFNESS_SOURCES)
        check_choice(self, "observed_prior", (None, "none", *STIFFNESS_SOURCES))
        if self.constant_stiffness is not None:  # held as a symmetric 3x3 of float tuples
            constant = _spd(self, "constant_stiffness")
            object.__setattr__(self, "constant_stiffness", tuple(map(tuple, constant.tolist())))

    def check_combination(self) -> None:
        """The constant is given exactly when a source in use needs it (``"constant"``,
        ``"recentred"``, ``"recentred-mean"``; checked on the whole tree, as dotted overrides set
        one value at a time)."""
        uses_constant = bool({self.stiffness_source, self.observed_prior} & set(CONSTANT_SOURCES))
        if uses_constant != (self.constant_stiffness is not None):
            raise ValueError(
                "prior.constant_stiffness must be given exactly when the source or the observed "
                f"prior is one of {CONSTANT_SOURCES}, got {self.constant_stiffness!r} with "
                f"stiffness_source={self.stiffness_source!r}, "
                f"observed_prior={self.observed_prior!r}"
            )


def _spd(part: Any, name: str) -> np.ndarray:
    """The field as a finite, symmetric (to 1e-9 relative, then symmetrised), positive definite
    3x3 (N/m); ``ValueError`` names the field and the value."""
    value = getattr(part, name)
    try:
        matrix = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        matrix = np.empty(0)
    if matrix.shape != (3, 3) or not np.all(np.isfinite(matrix)):
        raise ValueError(f"{type(part).__name__}.{name} must be a finite 3x3, got {value!r}")
    scale = np.abs(matrix).max()
    if np.abs(matrix - matrix.T).max() > 1e-9 * scale:
        raise ValueError(f"{type(part).__name__}.{name} must be symmetric, got {value!r}")
    matrix = 0.5 * (matrix + matrix.T)
    if np.linalg.eigvalsh(matrix).min() <= 0.0:
        raise ValueError(
            f"{type(part).__name__}.{name} must be symmetric positive definite, got {value!r}"
        )
    return matrix


@dataclass(frozen=True)
class EnvConfig:
    """The whole env: ``robot`` and the parts' trees; ``task``, given by keyword and without a
    default here, is the task's config (peg-in-hole's ``TaskConfig``, whose ``strategy`` is the
    operator model)."""

    robot: str = "floating_peg"
    mode: ModeConfig = field(default_factory=ModeConfig)
    controller: ControllerConfig = field(default_factory=ControllerConfig)
    reward: RewardConfig = field(default_factory=RewardConfig)
    prior: PriorConfig = field(default_factory=PriorConfig)
    task: Task = field(kw_only=True)

    def __post_init__(self) -> None:
        if not isinstance(self.robot, str):
            raise ValueError(f"EnvConfig.robot must be a robot's name, got {self.robot!r}")
        if not isinstance(self.task, Task):
            raise ValueError(
                f"EnvConfig.task must be a task's config (an envs.tasks.base.Task), got "
                f"{self.task!r}"
            )

    def check_combination(self) -> None:
        """How the parts' values combine, once the whole tree is set: a known robot, a
        control step of whole physics steps, the prior's constant where a source needs it, and an
        observed prior only in a mode that observes one."""
        self.prior.check_combination()
        if self.robot not in ROBOTS:
            raise ValueError(f"robot must be one of {sorted(ROBOTS)}, got {self.robot!r}")
        if self.prior.observed_prior is not None and not action_mode(self.mode).observes_prior:
            raise ValueError(
                f"observed_prior needs a mode that observes the prior, not {self.mode.name!r}"
            )
        self.controller.check_combination()


FLAT_PATHS: dict[str, str] = {
    "mode": "mode.name",
    "robot": "robot",
    **{name: f"mode.{name}" for name in MODE_DEFAULTS},
    "origin_stiffness": "mode.origin_stiffness",
    "stiffness_source": "prior.stiffness_source",
    "observed_prior": "prior.observed_prior",
    "constant_stiffness": "prior.constant_stiffness",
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


def override(
    config: Any, changes: Mapping[str, Any], names: Mapping[str, str] | None = None
) -> Any:
    """``config`` with each dotted path of ``changes`` set (``{"mode.residual_frame": "task"}``;
    a path to a part, ``"task"``, sets the whole part). ``ValueError`` names an unknown path and
    the fields there; the parts check their values as they are built, and their errors name the
    path (or ``names[path]``, the caller's name for it) unless they start with it already (a part
    that names its fields by path, ``field_name``)."""
    if not isinstance(changes, Mapping):
        raise ValueError(f"overrides must be a dict of dotted paths, got {changes!r}")
    for path, value in changes.items():
        try:
            config = _set(config, path.split("."), value, path)
        except ValueError as error:  # a part's check: say which value, as the caller named it
            if str(error).startswith(("unknown config path", "config path")):
                raise
            shown = (names or {}).get(path, path)
            if str(error).startswith(f"{shown} "):
                raise
            raise ValueError(f"{shown}: {error}") from None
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
    elif dataclasses.is_dataclass(current):
        if not isinstance(value, type(current)):
            raise ValueError(
                f"config path {path!r} is a {type(current).__name__}: give one, or a dict of its "
                f"fields, got {value!r}"
            )
        new = value
    else:
        new = _as_field_value(current, value)
    return dataclasses.replace(node, **{head: new})


def from_flat(base: EnvConfig, **kwargs: Any) -> EnvConfig:
    """``base`` with the env's flat kwargs set at their paths (``beta=2.0`` is ``mode.beta``)."""
    unknown = set(kwargs) - set(FLAT_PATHS)
    if unknown:
        raise ValueError(f"unknown env kwarg(s) {sorted(unknown)}; known: {sorted(FLAT_PATHS)}")
    paths = {FLAT_PATHS[name]: name for name in kwargs}
    return override(base, {FLAT_PATHS[name]: value for name, value in kwargs.items()}, paths)


def to_dict(config: Any) -> dict[str, Any]:
    """The tree as JSON types (tuples as lists): what a run's ``config.json`` records;
    ``override(default, to_dict(config))`` gives ``config`` back (``default``: its env's
    ``default_config``, of the same task)."""
    return _jsonable(dataclasses.asdict(config))


def _jsonable(value: Any) -> Any:
    if isinstance(value, dict):
        return {key: _jsonable(item) for key, item in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(item) for item in value]
    return value


def resolve(
    config: EnvConfig, overrides: Mapping[str, Any] | None = None, **flat: Any
) -> EnvConfig:
    """The tree an env of these kwargs runs (``env.config``): ``config`` (a task's env passes its
    ``default_config`` where none is given), then the flat kwargs that differ from their defaults,
    then ``overrides``; checked whole."""
    if not isinstance(config, EnvConfig):
        raise ValueError(f"config must be an EnvConfig, got {type(config).__name__}")
    given = {name: value for name, value in flat.items() if _differs(name, value)}
    resolved = override(from_flat(config, **given), overrides or {})
    resolved.check_combination()
    return resolved


@cache
def _flat_default(name: str) -> Any:
    """A flat kwarg's one default: its path's field default in ``EnvConfig`` (not ``task``'s,
    which has none here: a task's env gives its own)."""
    head, *rest = FLAT_PATHS[name].split(".")
    part = next(f for f in dataclasses.fields(EnvConfig) if f.name == head)
    factory = part.default_factory
    default = part.default if factory is dataclasses.MISSING else factory()
    for key in rest:
        default = getattr(default, key)
    return default


def _differs(name: str, value: Any) -> bool:
    if name not in FLAT_PATHS:
        raise ValueError(f"unknown env kwarg {name!r}; known: {sorted(FLAT_PATHS)}")
    if name == "task":  # the whole part; None: not given
        return value is not None
    default = _flat_default(name)
    if value is None or default is None:
        return value is not default
    return not np.array_equal(np.asarray(value), np.asarray(default))
