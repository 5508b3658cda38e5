"""Each robot's stored tuning choices per task version (``train/tuned/<robot>.json`` for v3,
``train/tuned/<version>/<robot>.json`` for another; entries copied from ``train/tune.py``'s
``tuned.json``) and the PPO settings a learner of ``train.learners`` runs at in a tuned study:
its own choice or that of the learner whose tuning its record says it takes; ``train/ppo.py``
finds the tuned learner whose action space a run has."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from agents.ppo import ppo_settings
from envs import PegInHoleEnv
from envs.tasks.peg_in_hole.config import VERSIONS
from train.cli import RunError
from train.learners import LEARNERS, env_kwargs_on
from train.stored import ROOT, TOP_VERSION, stored_per_robot, version_folder

TUNED_DIR = Path(__file__).parent / "tuned"
"""Each robot's tuning choices, ``<robot>.json`` (entries copied from ``train/tune.py``'s
``tuned.json``): v3's at the top, another version's in ``<version>/``."""


def read_tuned(
    folder: Path = TUNED_DIR, version: str = TOP_VERSION
) -> dict[str, dict[str, dict[str, float]]]:
    """Each stored robot's tuned PPO settings per learner (over ``agents.ppo.ppo_settings``),
    each record checked to be a tuning on ``version``."""
    tuned = {}
    for path, record in stored_per_robot(folder, "stored tuning choices", version):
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


TUNED_BY_VERSION: dict[str, dict[str, dict[str, dict[str, float]]]] = {
    version: read_tuned(version_folder(TUNED_DIR, version), version) for version in VERSIONS
}
"""Each task version's tuned robots, their tuned learners and those learners' PPO settings."""


def tuned_on(robot: str, version: str = TOP_VERSION) -> dict[str, dict[str, float]]:
    """The tuned learners' PPO settings as the tuning on ``robot`` and task ``version`` chose
    them. A robot without a stored tuning there is refused: its study either tunes first or says
    whose choices it takes."""
    tuned = TUNED_BY_VERSION[version]
    if robot not in tuned:
        folder = version_folder(TUNED_DIR, version).relative_to(ROOT)
        raise RunError(
            f"robot {robot!r} has no stored tuning on {version} ({folder}/ holds "
            f"{sorted(tuned) or 'none'}); tune it with train/tune.py --robot {robot} --version "
            f"{version}, or run at another robot's choices (--tuned-on ROBOT)"
        )
    return tuned[robot]


def tuned_settings(learner: str, robot: str, version: str = TOP_VERSION) -> tuple:
    """The PPO settings ``learner`` runs at in a study tuned on ``robot`` and ``version``: its
    own tuning's choice, or that of the learner it is a control of (``Learner.tuned_as``) with
    the control's own PPO settings over it (what the control changes)."""
    if learner not in LEARNERS:
        raise RunError(f"learner must be one of {sorted(LEARNERS)}, got {learner!r}")
    tuned = tuned_on(robot, version)
    name = tuning_source(learner, tuned)
    if name not in tuned:
        raise RunError(
            f"learner {learner!r} has no tuned setting on {robot}, {version} (tuned: "
            f"{sorted(tuned)}); tune it with train/tune.py or run the study at equal settings "
            "(--no-tuned)"
        )
    own = {} if name == learner else dict(LEARNERS[learner].ppo)
    return tuple((tuned[name] | own).items())


def tuned_where_stored(learner: str, robot: str, version: str = TOP_VERSION) -> tuple | None:
    """:func:`tuned_settings` where ``robot``'s stored tuning on ``version`` gives ``learner``
    one (its own or its ``tuned_as`` partner's); ``None`` where it gives none or ``robot`` has
    none stored there (the learner then runs at the equal defaults): what ``--tuned``, on by
    default, runs."""
    tuned = TUNED_BY_VERSION[version].get(robot, {})
    if tuning_source(learner, tuned) not in tuned:
        return None
    return tuned_settings(learner, robot, version)


def tuning_source(learner: str, tuned: dict[str, Any]) -> str:
    """The learner whose choice in ``tuned`` ``learner`` takes: its own, else along its record's
    ``tuned_as`` (the last of the chain where none has one)."""
    name = learner
    while name not in tuned and LEARNERS[name].tuned_as:
        name = LEARNERS[name].tuned_as
    return name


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


def tuned_learner_of(
    env_kwargs: dict[str, Any], robot: str | None = None, version: str = TOP_VERSION
) -> str | None:
    """The learner tuned on ``robot`` (by default the env's own robot) and ``version`` whose
    action space an env of ``env_kwargs`` has (``train/ppo.py`` starts from its setting): a
    learner on the best constant is compared on that of the tuning's map. ``None`` when no
    learner tuned there has it, or when that robot has no stored tuning there."""
    robot = PegInHoleEnv.resolve_config(**env_kwargs).robot if robot is None else robot
    wanted = action_space_of(env_kwargs)
    for name in TUNED_BY_VERSION[version].get(robot, {}):
        if action_space_of(env_kwargs_on(name, robot, version)) == wanted:
            return name
    return None
