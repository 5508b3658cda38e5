"""What the peg-in-hole task draws per episode (the part, the cable, the joint friction, the
operator and their demonstration on this part) and the schedules and reference path made from the
demonstration at the control steps."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from functools import lru_cache
from typing import TYPE_CHECKING

import numpy as np

from envs.schedules import Schedule
from human_prior.strategy import (
    StrategyConfig,
    StrategyDemonstration,
    TaskConditions,
    demonstrate_many,
    sample_operator,
)

if TYPE_CHECKING:  # config.py draws its episodes here
    from envs.tasks.peg_in_hole.config import TaskConfig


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
    friction_coefficient: float = 0.0  # the part's Coulomb friction with the peg (v4; 0 in v3)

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


FRICTION_STREAM = 4  # the coefficient's generator: (partner_seed, FRICTION_STREAM)


def friction_coefficient(config: TaskConfig, partner_seed: int) -> float:
    """The episode's friction coefficient (0 without friction). Drawn from a generator of its own,
    seeded by the episode's ``partner_seed``, so that the stream's draws stay ``v3``'s: a ``v4``
    episode is the ``v3`` episode of the same seed with a coefficient."""
    if config.friction is None:
        return 0.0
    return float(np.random.default_rng((partner_seed, FRICTION_STREAM)).uniform(*config.friction))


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
            friction_coefficient=friction_coefficient(config, partner_seed),
        )
        for i, (hole, tilt, clearance, conditions, _, partner_seed) in enumerate(drawn)
    ]
