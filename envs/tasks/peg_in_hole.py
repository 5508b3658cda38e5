"""The peg-in-hole task: what is randomised per episode, the demonstration made on it, and the
rules that end an episode (``envs/assets/tasks/peg_in_hole.xml``).

Per episode, from ``reset(seed=...)``:

* the part: its height (when contact comes), the registration error between the fixture the
  demonstration was made on and this one (a lateral offset of the hole and a small tilt that no
  one knows), the clearance;
* a cable that pulls the peg sideways with a constant force (magnitude and direction per episode),
  felt by the operator and by the wrist sensor: it must be held against until the part takes it;
* the robot's joint friction (what resists the push once the peg is in: the part is frictionless);
* the operator (``human_prior.strategy``): a person, their style, and their demonstration on this
  very part: the reference path, ``K_hat(t)`` (the arm model from their posture and EMG) and
  ``K_star(t)`` (their true stiffness). Human stiffness reaches the robot multiplied by
  ``stiffness_gain`` (teleimpedance usually scales it).

The physics decides the outcome, at every physics step and identically in every action mode:
success when the peg tip is ``success_depth`` inside the hole; failure when the net contact force
on the peg exceeds ``force_limit`` or its side load (the part across the hole's axis) exceeds
``lateral_force_limit``.
"""

from __future__ import annotations

import dataclasses
import math
import numbers
from dataclasses import dataclass, field
from functools import lru_cache

import mujoco
import numpy as np

from envs import mjcf, physics_loop
from envs.schedules import Schedule
from envs.tasks.base import Task
from human_prior._validation import check_config_ranges
from human_prior.strategy import (
    StrategyConfig,
    StrategyDemonstration,
    TaskConditions,
    demonstrate_many,
    sample_operator,
)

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
        return sample_episodes(rng, self, control_dt, n_steps, count)


@dataclass(frozen=True)
class Episode:
    """Everything drawn at reset; arrays at the control steps ``k = 0..n_steps``."""

    part_height: float
    hole_position: np.ndarray  # (3,) the hole's top centre in the task frame (with the error)
    hole_tilt: np.ndarray  # (2,) rad about x and y
    tether_force: np.ndarray  # (3,) N
    clearance: float
    joint_friction: float
    strategy: StrategyDemonstration
    reference: np.ndarray  # (n+1, 3) peg tip reference, task frame
    reference_velocity: np.ndarray  # (n+1, 3)
    reference_acceleration: np.ndarray  # (n+1, 3) the velocity's derivative at the control steps
    prior: Schedule  # K_hat(t), robot units (born in the eigen form)
    expert: Schedule  # K_star(t), robot units (born as matrices)
    partner_seed: int  # seeds the episode whose schedules a "shuffled" control uses

    @property
    def subject(self) -> str:
        return self.strategy.operator.subject

    @property
    def nominal_hole(self) -> np.ndarray:
        """Where the demonstration says the hole is: above the nominal centre, at the part's
        height (the registration error is unknown)."""
        return np.array([0.0, 0.0, self.part_height])


def _schedules(
    demos: list[StrategyDemonstration], gain: float, control_dt: float, n_steps: int
) -> tuple[list[Schedule], np.ndarray, np.ndarray, np.ndarray]:
    """K_hat, K_star, reference and its velocity at the control steps for demonstrations on one
    time base (nearest demonstration sample for the stiffness: interpolating eigenvectors breaks
    orthonormality), with a leading demonstration axis."""
    time = demos[0].demonstration.time
    query = np.minimum(np.arange(n_steps + 1) * control_dt, time[-1])
    nearest = np.clip(np.round(query * (len(time) - 1) / time[-1]).astype(int), 0, len(time) - 1)
    path = np.array([d.demonstration.peg_tip for d in demos])
    velocity = np.gradient(path, time, axis=1)
    if np.allclose(time[nearest], query):  # recorded at the control rate: no interpolation
        reference, reference_velocity = path[:, nearest], velocity[:, nearest]
    else:

        def resample(values: np.ndarray) -> np.ndarray:
            return np.array(
                [np.stack([np.interp(query, time, v[:, i]) for i in range(3)], 1) for v in values]
            )

        reference, reference_velocity = resample(path), resample(velocity)
    priors = [Schedule(gain * d.prior_eigenvalues[nearest], d.prior_axes[nearest]) for d in demos]
    expert = gain * np.array([d.expert_stiffness[nearest] for d in demos])
    return priors, expert, reference, reference_velocity


@lru_cache(maxsize=8)
def _at_control_rate(strategy: StrategyConfig, control_dt: float) -> StrategyConfig:
    """The demonstration recorded at the control rate: what the robot replays (and 5x cheaper than
    the 100 Hz default)."""
    return dataclasses.replace(strategy, rate=1.0 / control_dt)


def sample_episode(
    rng: np.random.Generator, config: TaskConfig, control_dt: float, n_steps: int
) -> Episode:
    """Draw the part, the cable, the operator and their demonstration on this part."""
    return sample_episodes(rng, config, control_dt, n_steps, 1)[0]


def sample_episodes(
    rng: np.random.Generator,
    config: TaskConfig,
    control_dt: float,
    n_steps: int,
    count: int,
) -> list[Episode]:
    """``count`` episodes, drawn from ``rng`` exactly as ``count`` calls of ``sample_episode``
    would (the same draws in the same order, ``rng`` left where they leave it), their
    demonstrations computed at once."""

    if config.stiffness_gain is None:
        raise ValueError(
            "TaskConfig.stiffness_gain is None: give the robot's gain (with_robot_gain) first"
        )

    def draw(name: str) -> float:
        return float(rng.uniform(*getattr(config, name)))

    drawn = []
    for _ in range(count):
        part_height = draw("part_height")
        angle = rng.uniform(0.0, 2.0 * np.pi)
        offset = draw("registration_error")
        tilt_angle = rng.uniform(0.0, 2.0 * np.pi)
        tilt = draw("hole_tilt") * np.array([np.cos(tilt_angle), np.sin(tilt_angle)])
        pull_angle = rng.uniform(0.0, 2.0 * np.pi)
        tether = draw("tether_force") * np.array([np.cos(pull_angle), np.sin(pull_angle), 0.0])
        clearance = draw("clearance")
        joint_friction = draw("joint_friction")
        operator = sample_operator(rng, config.strategy)
        partner_seed = int(rng.integers(2**62))
        hole = np.array([offset * np.cos(angle), offset * np.sin(angle), part_height])
        conditions = TaskConditions(part_height, tether, joint_friction)
        drawn.append((hole, tilt, clearance, conditions, operator, partner_seed))
    demos = demonstrate_many(
        [d[3] for d in drawn], [d[4] for d in drawn], _at_control_rate(config.strategy, control_dt)
    )
    priors, expert, reference, reference_velocity = _schedules(
        demos, config.stiffness_gain, control_dt, n_steps
    )
    reference_acceleration = np.gradient(reference_velocity, control_dt, axis=1)
    return [
        Episode(
            part_height=conditions.part_height,
            hole_position=hole,
            hole_tilt=tilt,
            tether_force=conditions.tether_force,
            clearance=clearance,
            joint_friction=conditions.insertion_resistance,
            strategy=demos[i],
            reference=reference[i],
            reference_velocity=reference_velocity[i],
            reference_acceleration=reference_acceleration[i],
            prior=priors[i],
            expert=Schedule.of_matrices(expert[i]),
            partner_seed=partner_seed,
        )
        for i, (hole, tilt, clearance, conditions, _, partner_seed) in enumerate(drawn)
    ]


_FAILURES = {physics_loop.FORCE: "force", physics_loop.SIDE_LOAD: "side_load"}


@dataclass
class PhysicsOutcome:
    """What the physics did during one control step."""

    peak_force: float = 0.0  # N, net contact force on the peg, max over the physics steps
    peak_lateral: float = 0.0  # N, its part across the hole's axis, max over the physics steps
    success: bool = False
    failure: str | None = None  # "force" or "side_load"
    substeps: int = 0
    depth: float = 0.0  # m, of the tip below the top face along the hole's axis, at the end
    saturated_substeps: int = 0  # physics steps in which a joint torque sat at its limit


class PegInHoleTask:
    """Binds the task to a compiled model: moves the part per episode and checks the rules at every
    physics step."""

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData, config: TaskConfig):
        self.model, self.data, self.config = model, data, config
        name = mujoco.mj_name2id
        geom = mujoco.mjtObj.mjOBJ_GEOM
        self.hole_id = name(model, mujoco.mjtObj.mjOBJ_BODY, "hole")
        self.side_geoms = {
            side: [name(model, geom, f"{kind}_{side}") for kind in ("wall", "top", "edge")]
            for side in SIDES
        }
        # All sides' geoms at once: their ids, nominal positions and outward directions.
        self._side_ids = sum(self.side_geoms.values(), [])
        sensor = name(model, mujoco.mjtObj.mjOBJ_SENSOR, "peg_contact")
        tool = name(model, mujoco.mjtObj.mjOBJ_BODY, "peg")
        peg = name(model, geom, "peg")
        if min(self.hole_id, sensor, tool, peg, *self._side_ids) < 0:
            raise ValueError("the model lacks the peg-in-hole task's bodies, geoms or sensor")
        if model.geom_size[peg, 0] != PEG_HALF_WIDTH:
            raise ValueError(
                f"the robot's peg is {2e3 * model.geom_size[peg, 0]:g} mm wide; the task's is "
                f"{2e3 * PEG_HALF_WIDTH:g} mm"
            )
        self._nominal_side_pos = model.geom_pos[self._side_ids].copy()
        self._outwards = np.array(
            [[*SIDES[side], 0.0] for side, ids in self.side_geoms.items() for _ in ids]
        )
        adr = model.sensor_adr[sensor]
        self._contact = data.sensordata[adr : adr + 3]
        self._addresses = physics_loop.addresses(model, data)
        self._frame = physics_loop.hole_frame(np.zeros(3), np.eye(3))
        self._limits = physics_loop.end_limits(
            config.force_limit, config.lateral_force_limit, config.success_depth, PEG_HALF_WIDTH
        )
        self._hole_pos = data.xpos[self.hole_id]
        self._hole_mat = data.xmat[self.hole_id]

    def apply(self, episode: Episode) -> None:
        """Move the part to the episode's state (before ``mj_forward``)."""
        model = self.model
        model.body_pos[self.hole_id] = episode.hole_position
        quat = np.zeros(4)
        mujoco.mju_euler2Quat(quat, np.array([*episode.hole_tilt, 0.0]), "xyz")
        model.body_quat[self.hole_id] = quat
        rotation = np.zeros(9)
        mujoco.mju_quat2Mat(rotation, quat)
        self._frame = physics_loop.hole_frame(episode.hole_position, rotation)
        shift = PEG_HALF_WIDTH + episode.clearance - NOMINAL_HALF_GAP
        model.geom_pos[self._side_ids] = self._nominal_side_pos + shift * self._outwards

    def advance(
        self,
        nstep: int,
        tip: np.ndarray,
        torque: np.ndarray,
        torque_limit: np.ndarray,
        ctrl: np.ndarray,
        ctrl_step: np.ndarray,
    ) -> PhysicsOutcome:
        """Run ``nstep`` physics steps, checking the episode's end after each (the force limits on
        the contact force MuJoCo computed in that step, and the depth); stop at the first end.
        ``torque`` (a view of the robot's actuator joint torques) and ``torque_limit``: the steps
        in which a torque sat at its limit are counted. ``ctrl`` (a view of the impedance
        actuators' controls) moves by ``ctrl_step`` after each step (empty: held)."""
        substeps, end, peak_sq, side_sq, depth, saturated = physics_loop.advance(
            *self._addresses,
            nstep,
            self._contact,
            tip,
            self._frame,
            self._limits,
            torque,
            torque_limit,
            ctrl,
            ctrl_step,
        )
        return PhysicsOutcome(
            peak_force=math.sqrt(peak_sq),
            peak_lateral=math.sqrt(max(side_sq, 0.0)),
            success=end == physics_loop.SUCCESS,
            failure=_FAILURES.get(end),
            substeps=substeps,
            depth=max(depth, 0.0),
            saturated_substeps=saturated,
        )

    def hole_frame_offset(self, tip: np.ndarray) -> np.ndarray:
        """The tip in the hole's frame (m)."""
        return (tip - self._hole_pos) @ self._hole_mat.reshape(3, 3)

    def depth(self, tip: np.ndarray) -> float:
        """Depth of the tip below the hole's top face along its axis (m, >= 0)."""
        return max(-float(self.hole_frame_offset(tip)[2]), 0.0)
