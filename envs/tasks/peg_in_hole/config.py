"""The peg-in-hole task's config (the config tree's ``task`` part, an ``envs.tasks.base.Task``):
its constants, its randomisation ranges and the operator model, checked as they are set; and the
geometry they are checked against, read from the MJCF."""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from envs import mjcf
from envs.tasks.base import Task
from envs.tasks.peg_in_hole import episodes
from human_prior._validation import check_config_ranges
from human_prior.strategy import StrategyConfig

if TYPE_CHECKING:
    from envs.tasks.peg_in_hole.episodes import Episode

# The peg's half-width (both robots carry the same 20 x 20 mm peg; PegInHoleTask checks the
# compiled model's) and the hole's inner wall faces and depth, as the MJCF defines them.
PEG_HALF_WIDTH = mjcf.length(mjcf.numbers("robots/floating_peg.xml", "geom", "peg", "size")[0])
_WALL_POS = mjcf.numbers("tasks/peg_in_hole.xml", "geom", "wall_px", "pos")
_WALL_SIZE = mjcf.numbers("tasks/peg_in_hole.xml", "geom", "wall_px", "size")
NOMINAL_HALF_GAP = mjcf.length(_WALL_POS[0] - _WALL_SIZE[0])  # m, 10.25 (clearance 0.25 mm)
HOLE_DEPTH = mjcf.length(-(_WALL_POS[2] - _WALL_SIZE[2]))  # m, 35 mm
SIDES = {"px": (1.0, 0.0), "nx": (-1.0, 0.0), "py": (0.0, 1.0), "ny": (0.0, -1.0)}


@dataclass(frozen=True)
class TaskConfig(Task):
    """Task constants (SI units) and the per-episode randomisation ranges (uniform)."""

    success_depth: float = 0.020  # m: the peg tip this far inside the hole = inserted
    force_limit: float = 40.0  # N: a net contact force above it ends the episode (failure)
    lateral_force_limit: float = 10.0  # N: the side load the part tolerates
    episode_seconds: float = 2.5  # the one owner of the time limit
    # robot stiffness = gain x human stiffness (K_hat and K_star); None: the robot's own
    # teleimpedance gain (``Robot.stiffness_gain``: 1.9 floating peg, 2.6 arm)
    stiffness_gain: float | None = None
    part_height: tuple[float, float] = (-0.015, 0.015)  # m, top face above the nominal one
    registration_error: tuple[float, float] = (1.2e-3, 2.0e-3)  # m, hole offset, random direction
    hole_tilt: tuple[float, float] = (0.0, 0.01)  # rad, random direction, unknown to the reference
    tether_force: tuple[float, float] = (3.0, 6.0)  # N, horizontal, random direction
    clearance: tuple[float, float] = (0.1e-3, 0.4e-3)  # m, gap per side
    joint_friction: tuple[float, float] = (0.3, 1.0)  # N, robot's Coulomb friction per axis
    strategy: StrategyConfig = field(default_factory=StrategyConfig)

    def __post_init__(self) -> None:
        if not isinstance(self.strategy, StrategyConfig):
            raise ValueError(f"TaskConfig.strategy must be a StrategyConfig, got {self.strategy!r}")
        check_config_ranges(self, skip=("strategy", "stiffness_gain"), signed=("part_height",))
        gain = self.stiffness_gain
        number = isinstance(gain, numbers.Real) and not isinstance(gain, bool)
        valid = number and math.isfinite(gain) and gain > 0
        if gain is not None and not valid:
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

    def sample_episodes(
        self, rng: np.random.Generator, control_dt: float, n_steps: int, count: int
    ) -> list[Episode]:
        """``sample_episodes`` of this config: what the base draws episodes with (``Task``)."""
        return episodes.sample_episodes(rng, self, control_dt, n_steps, count)
