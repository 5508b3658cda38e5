"""The study's learners: each a PPO set-up (an action mode, env options, PPO options) and the
question it answers; the settings each runs at in a tuned study (``train/tune.py``'s choices); the
non-learned rows beside them, with each robot's best constant as its stiffness map stored it."""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from agents.ppo import ppo_settings
from agents.stiffness_choices import constant_entry, reference_entries
from envs import PegInHoleEnv
from train.cli import RunError, read_json

# The best constant of each robot's stiffness map (N/m), as the map stored it: CMA-ES's best on its
# search episodes ("best constant #1" of `python train/stiffness_map.py --episodes 200 --workers 2
# [--robot arm]`, whose `best_constant.json` is copied to `train/best_constants/<robot>.json`;
# README). The start of "scratch from the best constant" (a well-tuned engineer's starting point)
# and the study's best-constant row.
BEST_CONSTANTS_DIR = Path(__file__).parent / "best_constants"


def stored_per_robot(folder: Path, what: str) -> Iterator[tuple[Path, dict[str, Any]]]:
    """Each ``folder/<robot>.json`` with its record, checked to name the file's robot."""
    for path in sorted(folder.glob("*.json")):
        record = read_json(path, what)
        if record.get("robot") != path.stem:
            raise RunError(f"{path}: robot {record.get('robot')!r} is not the file's {path.stem!r}")
        yield path, record


def read_best_constants(folder: Path = BEST_CONSTANTS_DIR) -> dict[str, tuple]:
    """Each stored robot's best constant (3x3, N/m) from ``folder/<robot>.json``."""
    return {
        path.stem: tuple(tuple(float(v) for v in row) for row in record["stiffness"])
        for path, record in stored_per_robot(folder, "stored best constant")
    }


BEST_CONSTANTS = read_best_constants()
BEST_CONSTANT = BEST_CONSTANTS["floating_peg"]

NON_LEARNED_ROWS = (
    "pure model K_hat",
    "expert replay K_star",
    "expert replay, another episode's K_star",
    "expert replay, population-mean K_star",
    "scripted force-triggered switch",
)


def non_learned_entries(robot: str = "floating_peg") -> list:
    """The study's non-learned rows as stiffness-map entries: the pure model, the expert replay,
    its two controls, the scripted switch and the robot's best constant ("best constant"; none
    for a robot without a stiffness map)."""
    entries = [e for e in reference_entries() if e.name in NON_LEARNED_ROWS]
    if robot in BEST_CONSTANTS:
        entries.append(constant_entry("best constant", np.array(BEST_CONSTANTS[robot])))
    return entries


@dataclass(frozen=True)
class Learner:
    """A PPO set-up of the study: an action mode, env options and PPO options, and the question
    it answers."""

    name: str
    mode: str
    env: tuple = ()  # (key, value) pairs for the env
    ppo: tuple = ()  # (key, value) pairs for agents.ppo.ppo_settings
    role: str = ""
    tuned_as: str = ""  # the learner whose tuned setting this one runs at (a control's partner)

    def env_kwargs(self) -> dict[str, Any]:
        kwargs = {"mode": self.mode} | dict(self.env)
        for name in ("origin_stiffness", "constant_stiffness"):  # 3x3s, as JSON lists
            if name in kwargs:
                kwargs[name] = [list(row) for row in kwargs[name]]
        return kwargs


# The own K_hat's time course on the best constant's level (residual-recentred and its control).
RECENTRED_ON_BEST_CONSTANT = (
    ("stiffness_source", "recentred"),
    ("constant_stiffness", BEST_CONSTANT),
)

LEARNERS = {
    learner.name: learner
    for learner in (
        Learner(
            "residual",
            "residual",
            role="fine-tunes the human prior K_hat(t): the log-Euclidean correction in the "
            "prior's axes (the frame the tuning chose)",
            tuned_as="residual-prior-axes",
        ),
        Learner(
            "residual-prior-axes",
            "residual",
            env=(("residual_parameterization", "log_euclidean"), ("residual_frame", "prior")),
            role="log-Euclidean correction of K_hat written in the prior's own axes",
        ),
        Learner(
            "residual-task-frame",
            "residual",
            env=(("residual_parameterization", "log_euclidean"), ("residual_frame", "task")),
            role="log-Euclidean correction of K_hat written in the task frame (the wrist sensor's)",
        ),
        Learner(
            "residual-eigen",
            "residual",
            env=(("residual_parameterization", "eigen"),),
            role="v2's residual: eigenvalue factors e^(beta a) and a turn of the prior's axes",
        ),
        Learner("prior", "prior", role="full authority, observes and is pulled towards K_hat"),
        Learner("scratch", "scratch", role="full authority, no prior"),
        Learner("diagonal", "diagonal", role="task-frame diagonal gains (robosuite variable_kp)"),
        Learner(
            "scratch-best-constant",
            "scratch",
            env=(("origin_stiffness", BEST_CONSTANT),),
            role="control: scratch started at the best constant (an engineer's start)",
        ),
        Learner(
            "residual-best-constant",
            "residual",
            env=(("stiffness_source", "constant"), ("constant_stiffness", BEST_CONSTANT)),
            role="control: the same residual on the best constant instead of K_hat(t) (a base "
            "that is not the human's; it observes the constant)",
        ),
        Learner(
            "residual-best-constant-observes-own",
            "residual",
            env=(
                ("stiffness_source", "constant"),
                ("constant_stiffness", BEST_CONSTANT),
                ("observed_prior", "own"),
            ),
            role="control: the residual on the best constant, observing the episode's own K_hat "
            "(the human schedule as information, not as the base)",
            tuned_as="residual-best-constant",
        ),
        Learner(
            "residual-flattened",
            "residual",
            env=(("stiffness_source", "flattened"),),
            role="control: the same residual on the time-average of the episode's own K_hat (the "
            "human's level without its time course; it observes that constant)",
        ),
        Learner(
            "residual-recentred",
            "residual",
            env=RECENTRED_ON_BEST_CONSTANT,
            role="control: the same residual on the episode's K_hat time course moved onto the "
            "best constant's level (the human's shape without its level)",
        ),
        Learner(
            "residual-recentred-task-frame",
            "residual",
            env=(*RECENTRED_ON_BEST_CONSTANT, ("residual_frame", "task")),
            role="control: residual-recentred with its correction written in the task frame "
            "(the human time course's axes turn over the episode; the task frame does not)",
        ),
        Learner(
            "residual-recentred-task-frame-mean",
            "residual",
            env=(
                ("stiffness_source", "recentred-mean"),
                ("constant_stiffness", BEST_CONSTANT),
                ("residual_frame", "task"),
            ),
            role="control: residual-recentred-task-frame on the population mean's K_hat time "
            "course instead of the episode's own (information on the best constant's level)",
            tuned_as="residual-recentred-task-frame",
        ),
        Learner(
            "residual-recentred-constant-setting",
            "residual",
            env=RECENTRED_ON_BEST_CONSTANT,
            role="control: residual-recentred at the constant-base residual's tuned setting (the "
            "two then differ only in the base)",
            tuned_as="residual-best-constant",
        ),
        Learner(
            "residual-shuffled",
            "residual",
            env=(("stiffness_source", "shuffled"),),
            role="control: residual on another episode's prior (same quality, no information)",
            tuned_as="residual",
        ),
        Learner(
            "residual-mean",
            "residual",
            env=(("stiffness_source", "mean"),),
            role="control: residual on the population-mean prior",
            tuned_as="residual",
        ),
        Learner(
            "residual-observes-mean",
            "residual",
            env=(("observed_prior", "mean"),),
            role="control: residual on its own prior, observing the population mean's",
            tuned_as="residual",
        ),
        Learner(
            "residual-observes-none",
            "residual",
            env=(("observed_prior", "none"),),
            role="control: residual on its own prior, its prior fields held at zero",
            tuned_as="residual",
        ),
        Learner(
            "scratch-action-noise",
            "scratch",
            ppo=(("noise_units", "action"),),
            role="exploration: scratch with the same noise per action unit as the residual "
            "(2.8x more in stiffness units)",
        ),
        Learner(
            "scratch-low-lr",
            "scratch",
            ppo=(("learning_rate", 3e-4),),
            role="control (long budgets): scratch at its tuning's runner-up learning rate, 3e-4 "
            "(the tuning chose 1e-3 at 150k steps; a faster rate may not hold to 1M)",
            tuned_as="scratch",
        ),
        Learner(
            "residual-beta2",
            "residual",
            env=(("residual_parameterization", "eigen"), ("beta", 2.0)),
            role="plateau (bounds): v2's residual with eigenvalue factors up to e^2",
            tuned_as="residual-eigen",
        ),
        Learner(
            "residual-noise2",
            "residual",
            ppo=(("noise_log_stiffness", 0.6), ("noise_rotation", 0.36)),
            role="plateau (exploration): the residual with twice the initial noise",
        ),
        Learner(
            "scratch-noise2",
            "scratch",
            ppo=(("noise_log_stiffness", 0.6), ("noise_rotation", 0.36)),
            role="exploration: scratch with twice the initial noise (the fair partner of "
            "residual-noise2)",
        ),
        Learner(
            "residual-no-rotation",
            "residual",
            env=(("residual_parameterization", "eigen"), ("residual_rotation", False)),
            role="plateau (time-varying axes): v2's eigenvalue factors only, on the prior's axes",
            tuned_as="residual-eigen",
        ),
    )
}
TUNED_DIR = Path(__file__).parent / "tuned"
"""Each robot's tuning choices, ``<robot>.json`` (entries copied from ``train/tune.py``'s
``tuned.json``)."""


def read_tuned(folder: Path = TUNED_DIR) -> dict[str, dict[str, dict[str, float]]]:
    """Each stored robot's tuned PPO settings per learner (over ``agents.ppo.ppo_settings``)."""
    tuned = {}
    for path, record in stored_per_robot(folder, "stored tuning choices"):
        tuned[path.stem] = {}
        for learner, entry in record.get("learners", {}).items():
            if learner not in LEARNERS:
                raise RunError(f"{path}: learner {learner!r} is not one of {sorted(LEARNERS)}")
            if not isinstance(entry, dict) or not isinstance(entry.get("ppo"), dict):
                raise RunError(f"{path}: {learner} needs a 'ppo' object of settings, got {entry!r}")
            unknown = set(entry["ppo"]) - set(ppo_settings())
            if unknown:
                raise RunError(f"{path}: {learner}'s ppo has unknown setting(s) {sorted(unknown)}")
            tuned[path.stem][learner] = dict(entry["ppo"])
    return tuned


TUNED_BY_ROBOT: dict[str, dict[str, dict[str, float]]] = read_tuned()
"""Each robot's tuned learners and their PPO settings (``train/tuned/<robot>.json``)."""


def tuned_on(robot: str) -> dict[str, dict[str, float]]:
    """The tuned learners' PPO settings as the tuning on ``robot`` chose them. A robot without
    a stored tuning is refused: its study either tunes first or says whose choices it takes."""
    if robot not in TUNED_BY_ROBOT:
        raise RunError(
            f"robot {robot!r} has no stored tuning (train/tuned/ holds "
            f"{sorted(TUNED_BY_ROBOT) or 'none'}); tune it with train/tune.py --robot {robot}, "
            "or run at another robot's choices (--tuned-on ROBOT)"
        )
    return TUNED_BY_ROBOT[robot]


def tuned_settings(learner: str, robot: str) -> tuple:
    """The PPO settings ``learner`` runs at in a study tuned on ``robot``: its own tuning's
    choice, or that of the learner it is a control of (``Learner.tuned_as``) with the control's
    own PPO settings over it (what the control changes)."""
    if learner not in LEARNERS:
        raise RunError(f"learner must be one of {sorted(LEARNERS)}, got {learner!r}")
    tuned = tuned_on(robot)
    name = learner
    while name not in tuned and LEARNERS[name].tuned_as:
        name = LEARNERS[name].tuned_as
    if name not in tuned:
        raise RunError(
            f"learner {learner!r} has no tuned setting on {robot} (tuned: {sorted(tuned)}); tune "
            "it with train/tune.py or run the study at equal settings (without --tuned)"
        )
    own = {} if name == learner else dict(LEARNERS[learner].ppo)
    return tuple((tuned[name] | own).items())


def action_space_of(env_kwargs: dict[str, Any]) -> tuple:
    """What an env's action means (the mode, and the residual's parameterisation and frame, or
    the full-authority modes' ``a = 0``, and a residual's base where it is not a human schedule
    as drawn: constant, flattened, recentred): the part of a run that its tuned PPO setting
    belongs to. The human schedules' source (own, shuffled, mean), the bounds, the robot and the
    task do not change which learner's tuning a run takes."""
    config = PegInHoleEnv.resolve_config(**env_kwargs)
    mode, prior = config.mode, config.prior
    if mode.name != "residual":
        return (mode.name, mode.origin_stiffness)
    frame = mode.residual_frame if mode.residual_parameterization == "log_euclidean" else None
    drawn = prior.stiffness_source in ("own", "shuffled", "mean")
    base = None if drawn else (prior.stiffness_source, prior.constant_stiffness)
    return (mode.name, mode.residual_parameterization, frame, base)


def tuned_learner_of(env_kwargs: dict[str, Any], robot: str | None = None) -> str | None:
    """The learner tuned on ``robot`` (by default the env's own robot) whose action space an
    env of ``env_kwargs`` has (``train/ppo.py`` starts from its setting); ``None`` when no
    learner tuned there has it, or when that robot has no stored tuning."""
    robot = PegInHoleEnv.resolve_config(**env_kwargs).robot if robot is None else robot
    wanted = action_space_of(env_kwargs)
    for name in TUNED_BY_ROBOT.get(robot, {}):
        if action_space_of(LEARNERS[name].env_kwargs()) == wanted:
            return name
    return None
