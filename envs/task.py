"""What one episode is: the task's constants and what is randomised per episode.

The numbers were calibrated so that stiffness matters through the physics alone (see the
stiffness map in README.md, produced by ``train/stiffness_map.py``): a too-soft axis stalls against
the seal ring's friction and the robot's joint friction, a too-stiff lateral axis presses the peg
into the chamfer and the wall past the side-load limit, and so the stiff axis must point along the
insertion. The human stiffness is mapped onto the robot with ``stiffness_gain`` (teleimpedance
usually scales it: the robot's effective mass and friction are not the arm's).
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np

from human_prior.demonstration import Demonstration, DemonstrationConfig, generate_demonstration
from human_prior.expert import ExpertConfig, expert_stiffness_eig
from human_prior.model import SUBJECTS

PEG_HALF_WIDTH = 0.010  # m, the peg's square cross-section is 20 x 20 mm
HOLE_DEPTH = 0.035  # m (the wall mesh in the XML)


@dataclass(frozen=True)
class TaskConfig:
    """Task constants (SI units) and the per-episode randomisation ranges (uniform)."""

    success_depth: float = 0.020  # m: the peg tip this far below the hole's top face = inserted
    force_limit: float = 40.0  # N: a net contact force above it ends the episode (failure)
    lateral_force_limit: float = 12.0  # N: the side load the part tolerates (failure above it)
    seal_interference: tuple[float, float] = (0.10e-3, 0.20e-3)  # m, squeeze of the seal ring
    stiffness_gain: float = 2.5  # robot stiffness = gain x human stiffness (K_hat and K_star)
    episode_seconds: float = 2.5
    hole_offset: tuple[float, float] = (1.5e-3, 3.2e-3)  # m, lateral hole error unseen by the ref
    hole_tilt: tuple[float, float] = (0.0, 0.03)  # rad, unseen by the reference
    clearance: tuple[float, float] = (0.1e-3, 0.4e-3)  # m, gap per side
    friction: tuple[float, float] = (0.3, 0.6)  # peg-hole Coulomb coefficient
    joint_friction: tuple[float, float] = (1.0, 2.0)  # N, robot's Coulomb friction per axis
    subjects: tuple[str, ...] = ("A", "B", "C", "D")

    def __post_init__(self) -> None:
        for item in fields(self):
            value = getattr(self, item.name)
            if item.name == "subjects":
                unknown = [s for s in value if s not in SUBJECTS]
                if not value or unknown:
                    raise ValueError(f"subjects must be names from {sorted(SUBJECTS)}, got {value}")
                continue
            values = np.atleast_1d(np.asarray(value, dtype=float))
            if not np.all(np.isfinite(values)) or np.any(values < 0):
                raise ValueError(f"TaskConfig.{item.name} must be finite and >= 0, got {value}")
            if values.size == 2 and values[0] > values[1]:
                raise ValueError(f"TaskConfig.{item.name} must be a (low, high) range, got {value}")
        if self.success_depth >= HOLE_DEPTH:
            raise ValueError(f"success_depth must be < hole depth {HOLE_DEPTH} m")


@dataclass(frozen=True)
class Episode:
    """Everything drawn at reset. Arrays are sampled at the control steps ``k = 0..n_steps``."""

    subject: str
    demonstration: Demonstration
    reference: np.ndarray  # (n+1, 3) peg tip reference, nominal-hole (= task) frame
    reference_velocity: np.ndarray  # (n+1, 3)
    prior_eigenvalues: np.ndarray  # (n+1, 3) K_hat
    prior_axes: np.ndarray  # (n+1, 3, 3)
    expert_eigenvalues: np.ndarray  # (n+1, 3) K_star
    expert_axes: np.ndarray  # (n+1, 3, 3)
    hole_position: np.ndarray  # (3,)
    hole_tilt: np.ndarray  # (2,) rad about x and y
    clearance: float
    friction: float
    joint_friction: float
    seal_interference: float


def _resample(time: np.ndarray, values: np.ndarray, query: np.ndarray) -> np.ndarray:
    flat = values.reshape(len(time), -1)
    out = np.stack([np.interp(query, time, column) for column in flat.T], axis=-1)
    return out.reshape((len(query),) + values.shape[1:])


def sample_episode(
    rng: np.random.Generator,
    task: TaskConfig,
    control_dt: float,
    n_steps: int,
    demo_config: DemonstrationConfig = DemonstrationConfig(),
    expert_config: ExpertConfig = ExpertConfig(),
) -> Episode:
    """Draw a subject, a demonstration and the hole's state; derive the reference and the two
    stiffness profiles at the control rate."""
    subject = task.subjects[rng.integers(len(task.subjects))]
    demonstration = generate_demonstration(rng, demo_config)
    query = np.minimum(np.arange(n_steps + 1) * control_dt, demonstration.time[-1])
    eigenvalues, axes = demonstration.model_eig(SUBJECTS[subject])
    expert_eigenvalues, expert_axes = expert_stiffness_eig(eigenvalues, axes, rng, expert_config)
    # Axes are resampled by nearest sample (interpolating eigenvectors breaks orthonormality).
    nearest = np.clip(
        np.round(query / (demonstration.time[1] - demonstration.time[0])),
        0,
        len(demonstration.time) - 1,
    ).astype(int)
    reference = _resample(demonstration.time, demonstration.peg_tip, query)
    velocity = np.gradient(demonstration.peg_tip, demonstration.time, axis=0)
    angle = rng.uniform(0.0, 2.0 * np.pi)
    offset = rng.uniform(*task.hole_offset)
    tilt_angle = rng.uniform(0.0, 2.0 * np.pi)
    tilt = rng.uniform(*task.hole_tilt) * np.array([np.cos(tilt_angle), np.sin(tilt_angle)])
    return Episode(
        subject=subject,
        demonstration=demonstration,
        reference=reference,
        reference_velocity=_resample(demonstration.time, velocity, query),
        prior_eigenvalues=task.stiffness_gain * eigenvalues[nearest],
        prior_axes=axes[nearest],
        expert_eigenvalues=task.stiffness_gain * expert_eigenvalues[nearest],
        expert_axes=expert_axes[nearest],
        hole_position=np.array([offset * np.cos(angle), offset * np.sin(angle), 0.0]),
        hole_tilt=tilt,
        clearance=rng.uniform(*task.clearance),
        friction=rng.uniform(*task.friction),
        joint_friction=rng.uniform(*task.joint_friction),
        seal_interference=rng.uniform(*task.seal_interference),
    )
