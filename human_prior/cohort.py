"""A synthetic cohort that replays the paper's identification protocol.

For each subject: 6 arm poses in two horizontal planes (three hand positions forming a triangle in
each, Figure 4b) x 7 co-contraction states (relaxed; shoulder, upper-arm and forearm groups at
10% and 20% MVC) x 2 repetitions. Each trial perturbs the hand by 10 mm along x, y, z, x-y, y-z and
x-z; the restoring forces and the displacements are recorded with sensor noise and passed through
:func:`~human_prior.estimation.estimate_stiffness`, so the "measured" stiffness is as noisy as an
experiment's. Trials whose estimate is not SPD are repeated, as in the paper, up to
:data:`MAX_ATTEMPTS` times: a protocol that cannot identify the stiffness at all is an error.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from human_prior.estimation import PROTOCOL_DIRECTIONS, estimate_stiffness, protocol_direction
from human_prior.kinematics import elbow_position
from human_prior.model import SUBJECTS, ArmModelParams, endpoint_stiffness

POSES = np.array(
    [
        [0.40, -0.10, -0.15],
        [0.32, -0.30, -0.15],
        [0.50, -0.22, -0.15],
        [0.36, -0.10, -0.32],
        [0.28, -0.28, -0.32],
        [0.46, -0.20, -0.32],
    ]
)
"""Hand positions (m) in the shoulder frame (x forwards, y left, z up) for a right arm."""

STATES = (
    ("relaxed", 0.03),
    ("shoulder 10%", 0.05),
    ("shoulder 20%", 0.08),
    ("upper arm 10%", 0.10),
    ("upper arm 20%", 0.20),
    ("forearm 10%", 0.06),
    ("forearm 20%", 0.10),
)
"""The seven co-contraction states and the mean upper-arm activation each produces (the model's
input is the upper-arm group; the other groups co-activate it partly, as in Figure 7)."""

SEGMENTS = {"A": (0.31, 0.35), "B": (0.28, 0.32), "C": (0.30, 0.34), "D": (0.29, 0.33)}
"""(upper arm, elbow-to-grip) lengths in metres per synthetic subject."""

MAX_ATTEMPTS = 20
"""Repetitions of one trial before giving up: at the default noise a trial is rejected well under
1% of the time, so 20 in a row means the protocol cannot identify the stiffness."""


@dataclass(frozen=True)
class MeasurementNoise:
    force_std: float = 0.3  # N, per F/T sample after filtering
    displacement_std: float = 5e-5  # m, encoder + kinematics
    activation_std: float = 0.01  # fraction of MVC, trial-to-trial
    swivel_std: float = 0.05  # rad, posture repeatability
    samples_per_direction: int = 100
    amplitude: float = 0.010  # m, the paper's 10 mm perturbation


@dataclass(frozen=True)
class CohortData:
    """One subject's trials: index 0 of the first axis is the repetition."""

    subject: str
    params: ArmModelParams  # the ground truth
    l: np.ndarray  # (2, 42, 3)
    r: np.ndarray  # (2, 42, 3)
    p: np.ndarray  # (2, 42)
    K_true: np.ndarray  # (2, 42, 3, 3)
    K_measured: np.ndarray  # (2, 42, 3, 3)
    rejected_trials: int


def perturbation_trial(
    K: np.ndarray, noise: MeasurementNoise, rng: np.random.Generator
) -> tuple[np.ndarray, np.ndarray]:
    """Displacements and restoring forces of the six-direction protocol on a hand of stiffness K.
    Each perturbation is a smooth 0 -> amplitude -> 0 profile."""
    phase = np.linspace(0.0, 1.0, noise.samples_per_direction)
    profile = noise.amplitude * np.sin(np.pi * phase) ** 2
    true_displacements = np.concatenate(
        [profile[:, None] * protocol_direction(name) for name in PROTOCOL_DIRECTIONS]
    )
    forces = -true_displacements @ K.T + rng.normal(0.0, noise.force_std, true_displacements.shape)
    measured = true_displacements + rng.normal(
        0.0, noise.displacement_std, true_displacements.shape
    )
    return measured, forces


def synthetic_subject(
    subject: str,
    rng: np.random.Generator,
    noise: MeasurementNoise = MeasurementNoise(),
    params: ArmModelParams | None = None,
) -> CohortData:
    """Replay the protocol on one subject whose true stiffness follows the model."""
    if subject not in SEGMENTS:
        raise ValueError(f"subject must be one of {sorted(SEGMENTS)}, got {subject!r}")
    params = SUBJECTS[subject] if params is None else params
    upper_arm, forearm = SEGMENTS[subject]
    n_trials = len(POSES) * len(STATES)
    hands = np.repeat(POSES, len(STATES), axis=0)
    target_p = np.tile([level for _, level in STATES], len(POSES))
    shape = (2, n_trials)
    swivel = -0.5 + rng.normal(0.0, noise.swivel_std, shape)
    l = np.broadcast_to(hands, shape + (3,)).copy()
    r = elbow_position(l, upper_arm, forearm, swivel)
    p = np.clip(target_p + rng.normal(0.0, noise.activation_std, shape), 0.0, 1.0)
    K_true = endpoint_stiffness(l, r, p, params)
    K_measured = np.empty_like(K_true)
    rejected = 0
    for index in np.ndindex(shape):
        try:
            K_measured[index], attempts = measured_stiffness(K_true[index], noise, rng)
        except ValueError as error:
            raise ValueError(f"subject {subject}, trial {index}: {error}") from error
        rejected += attempts - 1
    return CohortData(subject, params, l, r, p, K_true, K_measured, rejected)


def measured_stiffness(
    K: np.ndarray, noise: MeasurementNoise, rng: np.random.Generator
) -> tuple[np.ndarray, int]:
    """One trial's estimate and the attempts it took: a trial whose estimate is not SPD is
    repeated, at most :data:`MAX_ATTEMPTS` times (``ValueError`` naming the last failure)."""
    for attempt in range(1, MAX_ATTEMPTS + 1):
        displacements, forces = perturbation_trial(K, noise, rng)
        try:
            return estimate_stiffness(displacements, forces), attempt
        except ValueError as error:
            last = error
    raise ValueError(
        f"no usable stiffness estimate in {MAX_ATTEMPTS} attempts of one trial (true eigenvalues "
        f"{np.round(np.linalg.eigvalsh(K), 1).tolist()} N/m, {noise}); last: {last}"
    )
