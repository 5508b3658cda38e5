"""What ``train/`` stores per robot, ``<folder>/<robot>.json`` each (``stored_per_robot``): the best
constant of each robot's stiffness map, and the study's non-learned rows built on it. (Each
robot's tuning choices are ``train.tuned_choices``'.)"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np

from agents.stiffness_choices import constant_entry, reference_entries
from envs.config import EnvConfig
from envs.tasks.peg_in_hole.config import VERSIONS
from train.cli import RunError, read_json

DEFAULT_ROBOT: str = EnvConfig.robot
"""The robot a run has when none is named: the env config tree's default (written there once)."""

# The best constant of each robot's stiffness map (N/m), as the map stored it: CMA-ES's best on its
# search episodes ("best constant #1" of `python train/stiffness_map.py --episodes 200 --workers 2
# [--robot arm]`, whose `best_constant.json` is copied to `train/best_constants/<robot>.json`;
# README). The start of "scratch from the best constant" (a well-tuned engineer's starting point)
# and the study's best-constant row.
ROOT = Path(__file__).parents[1]
BEST_CONSTANTS_DIR = ROOT / "train" / "best_constants"

TOP_VERSION = "v3"
"""The task version whose stored files sit at the folders' top (``train/best_constants/``,
``train/tuned/``): the first maps' and tunings'. Another version's are in its own subfolder,
``<folder>/<version>/``."""


def stored_per_robot(
    folder: Path, what: str, version: str = TOP_VERSION
) -> Iterator[tuple[Path, dict[str, Any]]]:
    """Each ``folder/<robot>.json`` with its record, checked to name the file's robot and to be
    of ``version`` (a record without a version is the top version's, written before they had
    one)."""
    for path in sorted(folder.glob("*.json")):
        record = read_json(path, what)
        if record.get("robot") != path.stem:
            raise RunError(f"{path}: robot {record.get('robot')!r} is not the file's {path.stem!r}")
        if record.get("version", TOP_VERSION) != version:
            raise RunError(
                f"{path}: version {record.get('version', TOP_VERSION)!r} is not {version!r}, the "
                "folder's"
            )
        yield path, record


def version_folder(folder: Path, version: str) -> Path:
    """Where ``folder`` stores ``version``'s records: its top for the top version, else its
    ``<version>/``."""
    return folder if version == TOP_VERSION else folder / version


def stored_path(folder: Path, robot: str, version: str) -> Path:
    """Where ``folder`` stores ``robot``'s record of ``version``."""
    return version_folder(folder, version) / f"{robot}.json"


def read_best_constants(
    folder: Path = BEST_CONSTANTS_DIR, version: str = TOP_VERSION
) -> dict[str, tuple]:
    """Each stored robot's best constant (3x3, N/m) from ``folder/<robot>.json``, each checked to
    be a map of ``version``."""
    constants = {}
    for path, record in stored_per_robot(folder, "stored best constant", version):
        constants[path.stem] = tuple(tuple(float(v) for v in row) for row in record["stiffness"])
    return constants


BEST_CONSTANTS_BY_VERSION = {
    version: read_best_constants(version_folder(BEST_CONSTANTS_DIR, version), version)
    for version in VERSIONS
}
"""Each task version's stored best constants by robot (v3's at the folder's top, another
version's in ``train/best_constants/<version>/``)."""
BEST_CONSTANTS = BEST_CONSTANTS_BY_VERSION[TOP_VERSION]
BEST_CONSTANT = BEST_CONSTANTS[DEFAULT_ROBOT]
"""The default robot's best constant on v3, the one the study's learners build on by default."""


def best_constant(robot: str, version: str = TOP_VERSION) -> tuple:
    """The best constant of ``robot``'s stiffness map on ``version``: what a study on that task
    builds its best-constant learners and row on. A version's study never takes another
    version's constant: without a map of its own it is refused."""
    constants = BEST_CONSTANTS_BY_VERSION[version]
    if robot not in constants:
        raise RunError(
            f"robot {robot!r} has no stored best constant on {version} (stored: "
            f"{sorted(constants) or 'none'}); map it with train/stiffness_map.py --version "
            f"{version} --robot {robot} and copy its best_constant.json to "
            f"{stored_path(BEST_CONSTANTS_DIR, robot, version).relative_to(ROOT)}"
        )
    return constants[robot]


NON_LEARNED_ROWS = (
    "pure model K_hat",
    "expert replay K_star",
    "expert replay, another episode's K_star",
    "expert replay, population-mean K_star",
    "scripted force-triggered switch",
)


def non_learned_entries(robot: str = DEFAULT_ROBOT, version: str = TOP_VERSION) -> list:
    """The study's non-learned rows as stiffness-map entries: the pure model, the expert replay,
    its two controls, the scripted switch and the best constant of the robot's map on
    ``version`` ("best constant"; none for a robot without a map there)."""
    entries = [e for e in reference_entries() if e.name in NON_LEARNED_ROWS]
    constants = BEST_CONSTANTS_BY_VERSION[version]
    if robot in constants:
        entries.append(constant_entry("best constant", np.array(constants[robot])))
    return entries
