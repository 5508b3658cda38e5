"""A run's configuration as one tree, modelled on the env's (``envs.config``): a frozen dataclass
per section (the env it trains on, PPO's settings, the evaluation, the budget, the tuning it
starts from) and the seed, one default per value, dotted overrides (``"ppo.learning_rate"``,
``"evaluation.final_episodes"``) and ``to_dict`` / ``from_dict`` for a run's ``config.json``
(its ``run_config``). A bad value is refused where the tree is built, the error naming its path
(``budget.total_timesteps must be a positive integer, got -5``).

``train/ppo.py``'s flags (``ARG_PATHS``), the study's ``RunSpec.run_config()`` and the tuning's
settings (dotted ``ppo.*`` overrides) are views of it, and read their defaults from it.

    config = override(DEFAULTS, {"ppo.learning_rate": 1e-4, "evaluation.final_episodes": 50})
    from_dict(to_dict(config)) == config
"""

from __future__ import annotations

import copy
import dataclasses
import functools
import json
import numbers
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field, fields
from typing import Any, ClassVar

from agents.evaluation import EPISODE_SETS, EVAL_SEED_OFFSET
from agents.ppo import N_ENVS, ppo_settings
from envs import config as env_tree
from envs.config import (
    FLAT_PATHS,
    EnvConfig,
    ModeConfig,
    PriorConfig,
    action_mode,
    check_choice,
    check_numbers,
    field_name,
    to_dict,
)
from envs.modes import MODES, RESIDUAL_FRAMES, RESIDUAL_PARAMETERIZATIONS
from envs.robots import ROBOTS
from envs.schedules import STIFFNESS_SOURCES
from envs.tasks.peg_in_hole.config import DEFAULT_VERSION, VERSIONS, version_overrides
from envs.tasks.peg_in_hole.env import DEFAULT, PegInHoleEnv
from train.cli import RunError

__all__ = ["DEFAULTS", "RunConfig", "from_dict", "override", "to_dict"]


CHOICES: dict[str, tuple[str, ...]] = {
    "mode": tuple(MODES),
    "robot": tuple(ROBOTS),
    "version": tuple(VERSIONS),
    "stiffness_source": tuple(STIFFNESS_SOURCES),
    "residual_parameterization": tuple(RESIDUAL_PARAMETERIZATIONS),
    "residual_frame": tuple(RESIDUAL_FRAMES),
    "tuned_on": tuple(ROBOTS),
}
"""The values each of ``train/ppo.py``'s choice flags takes, from the registries that define
them."""


def is_assignment(item: Any) -> bool:
    """An ``env_set`` item: ``PATH=VALUE``, a string with a path before its ``=``."""
    return isinstance(item, str) and "=" in item and bool(item.partition("=")[0])


def _check_integers(part: Any, names: tuple[str, ...], minimum: int = 1) -> None:
    """Each field in ``names`` an integer (not a bool) of at least ``minimum`` (1 or 0)."""
    for name in names:
        value = getattr(part, name)
        if isinstance(value, bool) or not isinstance(value, numbers.Integral) or value < minimum:
            kind = "a positive integer" if minimum == 1 else "a non-negative integer"
            raise ValueError(f"{field_name(part, name)} must be {kind}, got {value!r}")


@dataclass(frozen=True)
class EnvRunConfig:
    """The env a run trains on, as the run chooses it: the task version, the robot, the action
    mode, the schedules' source, the residual's options (each mode reads the ones it has) and
    ``env_set``, dotted overrides of the env's own tree (``PATH=VALUE``, the value read as JSON).
    The defaults are the env tree's (``envs.config``) and the task's default version."""

    config_path: ClassVar[str] = "env"
    version: str = DEFAULT_VERSION
    robot: str = EnvConfig.robot
    mode: str = ModeConfig.name
    stiffness_source: str = PriorConfig.stiffness_source
    residual_parameterization: str = ModeConfig.residual_parameterization
    residual_frame: str = ModeConfig.residual_frame
    residual_rotation: bool = ModeConfig.residual_rotation
    beta: float = ModeConfig.beta
    max_rotation: float = ModeConfig.max_rotation
    env_set: tuple[str, ...] = ()

    def __post_init__(self) -> None:  # each value alone; RunConfig.check_combination the env
        for name, choices in CHOICES.items():  # every choice flag but the tuning's
            if name != "tuned_on":
                check_choice(self, name, choices)
        check_choice(self, "residual_rotation", (True, False))
        check_numbers(self, ("beta", "max_rotation"), positive=True)
        items = self.env_set
        if not isinstance(items, tuple) or not all(map(is_assignment, items)):
            raise ValueError(f"env.env_set must be PATH=VALUE strings, got {items!r}")


class _PPOChecks:
    """What ``PPOConfig`` adds to its fields: each value checked by ``agents.ppo``'s own checks
    (``SETTING_CHECKS``, whose errors name ``ppo.<setting>``), and the settings as the dict that
    ``make_ppo`` takes."""

    config_path: ClassVar[str] = "ppo"

    def __post_init__(self) -> None:
        ppo_settings(**self.settings())

    def settings(self) -> dict[str, Any]:
        """Every PPO setting, as ``agents.ppo.ppo_settings`` gives them (a fresh copy)."""
        return {item.name: copy.deepcopy(getattr(self, item.name)) for item in fields(self)}


PPO_DOC = """PPO's settings: a field per ``agents.ppo.ppo_settings()`` entry, with its default there
(the equal defaults; a tuned setting goes over them)."""

PPOConfig = dataclasses.make_dataclass(
    "PPOConfig",
    [
        (name, type(value), field(default_factory=functools.partial(copy.deepcopy, value)))
        for name, value in ppo_settings().items()
    ],
    bases=(_PPOChecks,),
    frozen=True,
    namespace={"__module__": __name__, "__doc__": PPO_DOC},
)


@dataclass(frozen=True)
class EvaluationConfig:
    """How a run is evaluated: the learning curve (every ``curve_interval`` env steps on
    ``curve_episodes`` episodes of ``episode_set``), the study's final evaluation
    (``final_episodes`` fixed evaluation episodes; 0: none, as in tuning runs) and
    ``train/ppo.py``'s results table (``eval_episodes``, its curve on at most ``curve_episodes``
    of them)."""

    config_path: ClassVar[str] = "evaluation"
    eval_episodes: int = 100
    curve_interval: int = 25_000
    curve_episodes: int = 50
    final_episodes: int = 200
    episode_set: str = "evaluation"  # tuning runs: "calibration"

    def __post_init__(self) -> None:
        _check_integers(self, ("eval_episodes", "curve_interval", "curve_episodes"))
        _check_integers(self, ("final_episodes",), minimum=0)
        check_choice(self, "episode_set", tuple(EPISODE_SETS))


@dataclass(frozen=True)
class BudgetConfig:
    """What a run spends: env steps (all envs together), training envs, and how often a single
    run (``train/ppo.py``) saves a checkpoint."""

    config_path: ClassVar[str] = "budget"
    total_timesteps: int = 300_000
    n_envs: int = N_ENVS
    checkpoint_freq: int = 50_000

    def __post_init__(self) -> None:
        _check_integers(self, ("total_timesteps", "n_envs", "checkpoint_freq"))


@dataclass(frozen=True)
class TuningConfig:
    """Where the PPO settings start: on (``tuned``), each learner at its tuned setting where
    ``tuned_on``'s (``""``: the run's own robot's) stored tuning has one; off, the equal defaults.
    (The ``ppo`` section holds the settings the run ends up with.)"""

    config_path: ClassVar[str] = "tuning"
    tuned: bool = True
    tuned_on: str = ""

    def __post_init__(self) -> None:
        check_choice(self, "tuned", (True, False))
        check_choice(self, "tuned_on", ("", *CHOICES["tuned_on"]))


@dataclass(frozen=True)
class RunConfig:
    """A whole run: its env, PPO, evaluation, budget, seed and tuning source."""

    config_path: ClassVar[str] = ""
    env: EnvRunConfig = field(default_factory=EnvRunConfig)
    ppo: PPOConfig = field(default_factory=PPOConfig)  # type: ignore[valid-type]
    evaluation: EvaluationConfig = field(default_factory=EvaluationConfig)
    budget: BudgetConfig = field(default_factory=BudgetConfig)
    seed: int = 0  # of the training episodes, the network's initialisation and PPO's sampling
    tuning: TuningConfig = field(default_factory=TuningConfig)

    def __post_init__(self) -> None:
        _check_integers(self, ("seed",), minimum=0)

    def check_combination(self) -> None:
        """What holds of values together (checked on the whole tree, as dotted overrides set one
        value at a time): the env section makes an env (its ``env_set`` paths and values, a
        constant source's stiffness, the mode's options: the env's own checks, under ``env``),
        and the training episodes (seeds ``seed x n_envs + i``) stay below the evaluation
        seeds."""
        try:
            action_mode(PegInHoleEnv.resolve_config(**env_kwargs_of(self.env)).mode)
        except (ValueError, RunError) as error:
            raise ValueError(f"env: {error}") from None
        limit = EVAL_SEED_OFFSET // self.budget.n_envs
        if self.seed >= limit:
            raise ValueError(
                f"seed must lie in [0, {limit}) with budget.n_envs {self.budget.n_envs} (training "
                f"seeds seed x n_envs + i below the evaluation seeds), got {self.seed}"
            )


DEFAULTS = RunConfig()
"""The tree at every default: where ``train/``'s flags and specs take theirs."""


def override(
    config: RunConfig, changes: Mapping[str, Any], names: Mapping[str, str] | None = None
) -> RunConfig:
    """``config`` with each dotted path of ``changes`` set (``envs.config.override``: a path to a
    section takes the section or a dict of its fields; an error names the path, or
    ``names[path]``, the caller's name for it, before it), checked whole."""
    changed = env_tree.override(config, changes, names)
    changed.check_combination()
    return changed


def from_dict(data: Mapping[str, Any]) -> RunConfig:
    """The tree ``to_dict`` wrote (JSON's lists as the tree's tuples); a value it lacks (a
    field added since) at its default. Set value by value, so that an error names its path."""
    return override(DEFAULTS, dotted_paths(DEFAULTS, data))


def dotted_paths(node: Any, data: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    """A nested dict of the tree's sections as dotted paths (a dict-valued field stays whole)."""
    paths: dict[str, Any] = {}
    for key, value in data.items():
        part = getattr(node, key, None) if isinstance(key, str) else None
        if dataclasses.is_dataclass(part) and isinstance(value, Mapping):
            paths |= dotted_paths(part, value, f"{prefix}{key}.")
        else:
            paths[f"{prefix}{key}"] = value
    return paths


def value_at(config: Any, path: str) -> Any:
    """The value at a dotted path of the tree."""
    return functools.reduce(getattr, path.split("."), config)


ARG_PATHS: dict[str, str] = {
    **{item.name: f"env.{item.name}" for item in fields(EnvRunConfig)},
    "total_timesteps": "budget.total_timesteps",
    "n_envs": "budget.n_envs",
    "checkpoint_freq": "budget.checkpoint_freq",
    "eval_episodes": "evaluation.eval_episodes",
    "eval_freq": "evaluation.curve_interval",
    "seed": "seed",
    "tuned": "tuning.tuned",
    "tuned_on": "tuning.tuned_on",
}
"""Each of ``train/ppo.py``'s flags (its ``Args`` fields) that the tree holds, and its path; the
others (``--out``, ``--resume``, ``--subprocess`` ...) say how the run is carried out."""


def arg_default(name: str) -> Any:
    """A flag's default: its path's in the tree."""
    return value_at(DEFAULTS, ARG_PATHS[name])


def from_args(args: Any, ppo: Mapping[str, Any] | None = None) -> RunConfig:
    """The tree of a run's ``Args`` and its PPO settings (``None``: the defaults)."""
    changes = {path: getattr(args, name) for name, path in ARG_PATHS.items()}
    return override(DEFAULTS, changes | ({} if ppo is None else {"ppo": dict(ppo)}))


def arg_values(config: RunConfig) -> dict[str, Any]:
    """The flags' values of a tree (``from_args``'s inverse, for the flags the tree holds)."""
    return {name: value_at(config, path) for name, path in ARG_PATHS.items()}


def env_of(env_kwargs: Mapping[str, Any], version: str) -> EnvRunConfig:
    """The env section of an env's flat kwargs on a task version (a study learner's): the
    section's own fields, the other kwargs as ``env_set`` overrides at their paths."""
    own = {item.name for item in fields(EnvRunConfig)}
    sets = tuple(
        f"{FLAT_PATHS[name]}={json.dumps(value)}"
        for name, value in env_kwargs.items()
        if name not in own
    )
    given = {name: value for name, value in env_kwargs.items() if name in own}
    return EnvRunConfig(version=version, env_set=sets, **given)


STUDY_VERSION = next(version for version, task in VERSIONS.items() if task == DEFAULT.task)
"""The task version the study and the tuning run: the env class's own default task (v3's)."""


ENV_DEFAULTS = tuple((name, getattr(DEFAULTS.env, name)) for name in ("robot", "stiffness_source"))
"""The run arguments that choose the env's robot and schedules, with their defaults (the run
config tree's)."""


def env_kwargs_of(args: Any) -> dict[str, Any]:
    """The env's kwargs of a run: its mode, its robot and stiffness source where they are not the
    defaults (a default run's kwargs stay those of earlier runs), and in residual mode its
    bounds."""
    kwargs: dict[str, Any] = {"mode": args.mode}
    for name, default in ENV_DEFAULTS:
        value = getattr(args, name)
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
    overrides = version_overrides(args.version)  # the task version's own
    overrides |= env_overrides(args.env_set)
    if overrides:
        kwargs["overrides"] = overrides
    return kwargs


def env_overrides(assignments: Iterable[str]) -> dict[str, Any]:
    """``--env-set``'s ``PATH=VALUE`` items as the env's ``overrides`` (a value that parses as JSON
    is read as JSON: ``2`` a number, ``[50,5000]`` a list; otherwise it is the string)."""
    overrides: dict[str, Any] = {}
    for item in assignments:
        if not is_assignment(item):
            raise RunError(f"--env-set items must be PATH=VALUE, got {item!r}")
        path, _, text = item.partition("=")
        try:
            overrides[path] = json.loads(text)
        except json.JSONDecodeError:
            overrides[path] = text
    return overrides
