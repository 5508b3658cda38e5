"""The peg-in-hole task's config (the config tree's ``task`` part, an ``envs.tasks.base.Task``):
its constants, its randomisation ranges and the operator model, checked as they are set; and the
geometry they are checked against, read from the MJCF."""

from __future__ import annotations

import dataclasses
import math
import numbers
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from envs import mjcf
from envs.tasks.base import Task
from envs.tasks.peg_in_hole import contact_memory, episodes
from envs.tasks.peg_in_hole.contact import add_friction
from human_prior._validation import check_config_ranges
from human_prior.strategy import StrategyConfig

if TYPE_CHECKING:
    import mujoco

    from envs.tasks.peg_in_hole.episodes import Episode

# The peg's half-width (both robots carry the same 20 x 20 mm peg; PegInHoleTask checks the
# compiled model's) and the hole's inner wall faces and depth, as the MJCF defines them.
PEG_HALF_WIDTH = mjcf.length(mjcf.numbers("robots/floating_peg.xml", "geom", "peg", "size")[0])
_WALL_POS = mjcf.numbers("tasks/peg_in_hole.xml", "geom", "wall_px", "pos")
_WALL_SIZE = mjcf.numbers("tasks/peg_in_hole.xml", "geom", "wall_px", "size")
NOMINAL_HALF_GAP = mjcf.length(_WALL_POS[0] - _WALL_SIZE[0])  # m, 10.25 (clearance 0.25 mm)
HOLE_DEPTH = mjcf.length(-(_WALL_POS[2] - _WALL_SIZE[2]))  # m, 35 mm
SIDES = {"px": (1.0, 0.0), "nx": (-1.0, 0.0), "py": (0.0, 1.0), "ny": (0.0, -1.0)}


def _number(value: object) -> bool:
    real = isinstance(value, numbers.Real) and not isinstance(value, bool)
    return real and math.isfinite(value)


def _positive_number(value: object) -> bool:
    return _number(value) and value > 0


@dataclass(frozen=True)
class TaskConfig(Task):
    """Task constants (SI units) and the per-episode randomisation ranges (uniform)."""

    success_depth: float = 0.020  # m: the peg tip this far inside the hole = inserted
    force_limit: float = 40.0  # N: a net contact force above it ends the episode (failure)
    lateral_force_limit: float = 10.0  # N: the side load the part tolerates
    episode_seconds: float = 2.5  # the one owner of the time limit
    # robot stiffness = gain x human stiffness (K_hat and K_star); None: the robot's own
    # teleimpedance gain (``Robot.stiffness_gain``: 1.9 floating peg, 2.6 arm), or the version's
    # own for it (robot_gains; v4: the arm 3.4)
    stiffness_gain: float | None = None
    # (robot, gain) pairs: a version's own teleimpedance gain for a robot, where its calibration
    # moved it from the robot's (v4: the arm 3.4, docs/friction.md "Calibration"); a stiffness_gain
    # given wins over it
    robot_gains: tuple[tuple[str, float], ...] = ()
    part_height: tuple[float, float] = (-0.015, 0.015)  # m, top face above the nominal one
    registration_error: tuple[float, float] = (1.2e-3, 2.0e-3)  # m, hole offset, random direction
    hole_tilt: tuple[float, float] = (0.0, 0.01)  # rad, random direction, unknown to the reference
    tether_force: tuple[float, float] = (3.0, 6.0)  # N, horizontal, random direction
    clearance: tuple[float, float] = (0.1e-3, 0.4e-3)  # m, gap per side
    joint_friction: tuple[float, float] = (0.3, 1.0)  # N, robot's Coulomb friction per axis
    strategy: StrategyConfig = field(default_factory=StrategyConfig)
    # v4: Coulomb friction between the peg and the part, the coefficient drawn per episode
    # (None: the frictionless part of v0-v3). (0.1, 0.6): lubricated to dry steel on steel, from
    # greased static 0.11-0.23 to dry kinetic 0.42-0.57 (CRC Handbook of Chemistry and Physics,
    # "Coefficient of friction"); MuJoCo has one coefficient for sticking and sliding.
    friction: tuple[float, float] | None = None
    # v4: N, the summed normal force of the peg's contacts with the part (what squeezes it; a
    # wedge's pair of opposite forces cancels in the net force) above it ends the episode
    # (failure "normal_force"); None: not checked
    normal_force_limit: float | None = None
    # v4: s, an insertion that makes less than stall_progress (m) of depth over this long while
    # it pushes against the part's friction with the peg held (stall.py: the reference 1 mm
    # deeper than the tip, summed normal force above 1 N, friction above 0.8 mu N, the tip slower
    # than 5 mm/s) has stalled: failure "stall"; None: not checked
    stall_seconds: float | None = None
    stall_progress: float = 1e-4
    # a diagnostic of v4's friction, off in v4: True re-solves each contact's rows after MuJoCo's
    # solver (its normal row on its own, its friction on that normal's cone) so that a slip stops
    # as Coulomb's friction stops it, instead of MuJoCo's no-slip pass, which brakes it at the
    # rows' damping, and a slide does not push the contact open (coulomb_pass.py; docs/friction.md
    # "Coulomb's contact"); compiled (coulomb_compiled.py), 1.2-1.3x v4's time
    coulomb_stop: bool = False

    def __post_init__(self) -> None:
        if not isinstance(self.strategy, StrategyConfig):
            raise ValueError(f"TaskConfig.strategy must be a StrategyConfig, got {self.strategy!r}")
        optional = ("friction", "normal_force_limit", "stall_seconds")
        check_config_ranges(
            self,
            skip=("strategy", "stiffness_gain", "robot_gains", "coulomb_stop", *optional),
            signed=("part_height",),
        )
        self._check_robot_gains()
        self._check_v4()
        gain = self.stiffness_gain
        if gain is not None and not _positive_number(gain):
            raise ValueError(f"TaskConfig.stiffness_gain must be None or > 0, got {gain!r}")
        for name in ("success_depth", "force_limit", "lateral_force_limit", "episode_seconds"):
            if getattr(self, name) <= 0:
                raise ValueError(f"TaskConfig.{name} must be > 0, got {getattr(self, name)}")
        if self.success_depth >= HOLE_DEPTH:
            raise ValueError(f"TaskConfig.success_depth must be < the hole depth {HOLE_DEPTH} m")
        if self.strategy.duration < self.episode_seconds:
            raise ValueError(
                f"TaskConfig.strategy.duration ({self.strategy.duration} s) must cover "
                f"episode_seconds ({self.episode_seconds} s)"
            )
        if self.clearance[0] <= 0 or self.clearance[1] >= PEG_HALF_WIDTH:
            raise ValueError(f"TaskConfig.clearance must lie in (0, 10 mm), got {self.clearance}")

    def _check_robot_gains(self) -> None:
        """``robot_gains``: (robot, gain > 0) pairs, each robot once; JSON's lists made tuples."""
        from envs.robots import ROBOTS

        pairs = self.robot_gains
        valid = isinstance(pairs, (list, tuple)) and all(
            isinstance(pair, (list, tuple))
            and len(pair) == 2
            and pair[0] in ROBOTS
            and _positive_number(pair[1])
            for pair in pairs
        )
        if not valid or len({pair[0] for pair in pairs}) != len(pairs):
            raise ValueError(
                f"TaskConfig.robot_gains must be (robot, gain > 0) pairs, each robot once, robots "
                f"from {sorted(ROBOTS)}, got {pairs!r}"
            )
        object.__setattr__(self, "robot_gains", tuple((name, float(g)) for name, g in pairs))

    def robot_gain(self, robot: str, own_gain: float) -> float:
        """This version's teleimpedance gain for ``robot`` (``robot_gains``), else its own."""
        return dict(self.robot_gains).get(robot, own_gain)

    def _check_v4(self) -> None:
        """The friction range and the v4 limits: each None (v3) or valid."""
        friction = self.friction  # a JSON list is a tuple by now (check_config_ranges)
        if friction is not None:
            valid = (
                isinstance(friction, tuple)
                and len(friction) == 2
                and all(_number(value) and value >= 0 for value in friction)
                and friction[0] <= friction[1]
            )
            if not valid:
                raise ValueError(
                    f"TaskConfig.friction must be None or a (low, high) range of coefficients >= 0 "
                    f"(0: v4's contacts without friction), got {friction!r}"
                )
        for name in ("normal_force_limit", "stall_seconds"):
            value = getattr(self, name)
            if value is not None and not _positive_number(value):
                raise ValueError(f"TaskConfig.{name} must be None or > 0, got {value!r}")
        for name in ("normal_force_limit", "stall_seconds"):  # both read v4's contact sensor
            if getattr(self, name) is not None and friction is None:
                raise ValueError(
                    f"TaskConfig.{name} needs friction (v4's contacts): give TaskConfig.friction, "
                    f"or {name}=None"
                )
        if not isinstance(self.coulomb_stop, bool):
            raise ValueError(
                f"TaskConfig.coulomb_stop must be True or False, got {self.coulomb_stop!r}"
            )
        if self.coulomb_stop and friction is None:
            raise ValueError(
                "TaskConfig.coulomb_stop needs friction (v4's contacts): give TaskConfig.friction, "
                "or coulomb_stop=False"
            )
        if not _positive_number(self.stall_progress):
            raise ValueError(f"TaskConfig.stall_progress must be > 0, got {self.stall_progress!r}")
        if self.stall_seconds is not None and self.stall_seconds >= self.episode_seconds:
            raise ValueError(
                f"TaskConfig.stall_seconds ({self.stall_seconds}) must be shorter than "
                f"episode_seconds ({self.episode_seconds})"
            )

    def model_edit(self) -> Callable[[mujoco.MjSpec], None] | None:
        """v4: the frictional contact pairs (``contact.add_friction``; with ``coulomb_stop``
        MuJoCo's no-slip pass off, which ``coulomb_pass`` replaces); v3: none."""
        if self.friction is None:
            return None
        return _coulomb_contact if self.coulomb_stop else add_friction

    def sample_episodes(
        self, rng: np.random.Generator, control_dt: float, n_steps: int, count: int
    ) -> list[Episode]:
        """``sample_episodes`` of this config: what the base draws episodes with (``Task``)."""
        return episodes.sample_episodes(rng, self, control_dt, n_steps, count)


def _coulomb_contact(spec: mujoco.MjSpec) -> None:
    """``coulomb_stop``'s model: the frictional pairs with MuJoCo's no-slip pass off, which
    ``coulomb_pass`` replaces, and room for its warm start (``contact_memory``)."""
    add_friction(spec, noslip_iterations=0)
    contact_memory.reserve(spec)


FRICTION_RANGE = (0.1, 0.6)  # lubricated to dry steel on steel (TaskConfig.friction's source)
# v4's teleimpedance gain on the arm, recalibrated on calibration episodes (docs/friction.md,
# "Calibration"): at v3's 2.6 its expert replay inserted 87% of them under friction; 3.0 gave 89%,
# 3.4 91%, the smallest gain at 90% or more (the floating peg's 1.9 kept: 90%)
V4_ROBOT_GAINS = (("arm", 3.4),)
VERSIONS = {
    "v3": TaskConfig(),
    "v4": TaskConfig(
        friction=FRICTION_RANGE,
        normal_force_limit=60.0,
        stall_seconds=0.5,
        robot_gains=V4_ROBOT_GAINS,
    ),
}
"""Each registered version's task (``envs.ENV_IDS``): v4 adds the part's friction, the summed
normal force's limit and the stall, and its own gain for the arm (recalibrated)."""


DEFAULT_VERSION = "v4"
"""The version a run, a map or a calibration takes unless told (``--version``); the env class's own
default task is v3's (``TaskConfig()``), so that v3 stays as it was."""


def _json_value(value: object) -> object:
    """``value`` as JSON gives it back (tuples as lists, nested too): a run's recorded overrides
    compare equal to the ones it is resumed or evaluated with."""
    return [_json_value(v) for v in value] if isinstance(value, tuple) else value


def version_overrides(version: str) -> dict[str, object]:
    """The env overrides (dotted paths, JSON values) that make a version's task of the default
    one: what a run of ``train/ppo.py --version`` records in its env kwargs."""
    if version not in VERSIONS:
        raise ValueError(f"version must be one of {sorted(VERSIONS)}, got {version!r}")
    task, default = VERSIONS[version], VERSIONS["v3"]
    return {
        f"task.{item.name}": _json_value(value)
        for item in dataclasses.fields(TaskConfig)
        if (value := getattr(task, item.name)) != getattr(default, item.name)
    }
