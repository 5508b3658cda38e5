"""``K_star(t)``: the stiffness a skilled human really uses, i.e. what the model misses.

Skilled people shape stiffness to the task beyond what posture and one EMG channel explain: they
turn the stiff axis towards the insertion direction and make the ellipsoid larger and more
elongated than the model predicts (the paper: model ellipses are rounder and smaller). From the
model's eigen-decomposition we build the expert's by

1. rotating all three axes by the fraction ``alignment`` of the rotation that takes the major axis
   onto the insertion axis, then twisting them about that axis by a random angle;
2. scaling the eigenvalues by log-normal factors (major axis most).

The ranges are calibrated so that, measured with this package's own metric functions in the
shoulder frame, the gap matches the paper's section 4: E_K about 20%, major-axis angle errors of
about 0.42 rad (X-Y) and 0.66 rad (X-Z), area errors of about 0.5 (``tests/test_demonstration.py``
checks it over many demonstrations; ``README.md`` lists the figures). For a person standing at the
table the arm points about 0.6-0.8 rad off the vertical in X-Z, so an expert whose stiff axis is
(nearly) vertical is the paper's 0.66 rad away from the model.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

INSERTION_AXIS = np.array([0.0, 0.0, 1.0])


@dataclass(frozen=True)
class ExpertConfig:
    alignment: tuple[float, float] = (0.85, 1.0)  # fraction of the way to the insertion axis
    twist_std: float = 0.55  # rad, about the insertion axis
    log_scale_mean: tuple[float, float, float] = (1.0, 0.35, 0.0)  # major, median, minor
    log_scale_std: tuple[float, float, float] = (0.5, 0.35, 0.3)


def axis_angle_matrix(axis: np.ndarray, angle: np.ndarray) -> np.ndarray:
    """Rodrigues' formula, batched: unit ``axis`` (..., 3), ``angle`` (...)."""
    x, y, z = np.moveaxis(axis, -1, 0)
    zero = np.zeros_like(x)
    skew = np.stack(
        (np.stack((zero, -z, y), -1), np.stack((z, zero, -x), -1), np.stack((-y, x, zero), -1)),
        axis=-2,
    )
    angle = np.asarray(angle)[..., None, None]
    return np.eye(3) + np.sin(angle) * skew + (1.0 - np.cos(angle)) * skew @ skew


def align_rotation(vectors: np.ndarray, target: np.ndarray, fraction: np.ndarray) -> np.ndarray:
    """Rotations (..., 3, 3) turning unit ``vectors`` the given fraction of the way onto the
    nearer of ``+target`` and ``-target`` (axes have no sign)."""
    sign = np.where(vectors @ target < 0.0, -1.0, 1.0)[..., None]
    goal = sign * target
    cross = np.cross(vectors, goal)
    sine = np.linalg.norm(cross, axis=-1)
    cosine = np.einsum("...i,...i->...", vectors, goal)
    angle = np.arctan2(sine, cosine)
    axis = np.where(sine[..., None] > 1e-12, cross / np.maximum(sine, 1e-12)[..., None], target)
    return axis_angle_matrix(axis, np.asarray(fraction) * angle)


def _xy_major_angle(eigenvalues: np.ndarray, axes: np.ndarray) -> np.ndarray:
    """Direction angle (mod pi) of the major axis of the X-Y stiffness ellipse."""
    block = np.einsum("...ij,...j,...kj->...ik", axes[..., :2, :], eigenvalues, axes[..., :2, :])
    return 0.5 * np.arctan2(2.0 * block[..., 0, 1], block[..., 0, 0] - block[..., 1, 1])


def expert_stiffness_eig(
    eigenvalues: np.ndarray,
    axes: np.ndarray,
    rng: np.random.Generator,
    config: ExpertConfig = ExpertConfig(),
) -> tuple[np.ndarray, np.ndarray]:
    """Expert eigenvalues and task-frame axes for one demonstration, from the model's
    ``(T, 3)`` eigenvalues and ``(T, 3, 3)`` axes (columns, major first). The person's style
    (alignment, twist, scales) is drawn once per demonstration.

    After the major axis turns to the insertion axis, the twist about it keeps the horizontal
    (X-Y) ellipse oriented as the model's, up to ``twist_std``: posture still orients the lateral
    stiffness, as the paper's small X-Y angle errors say."""
    alignment = rng.uniform(*config.alignment)
    twist_noise = rng.normal(0.0, config.twist_std)
    expert_eigenvalues = eigenvalues * np.exp(
        rng.normal(config.log_scale_mean, config.log_scale_std)
    )
    turned = align_rotation(axes[..., :, 0], INSERTION_AXIS, alignment) @ axes
    twist = (
        _xy_major_angle(eigenvalues, axes)
        - _xy_major_angle(expert_eigenvalues, turned)
        + twist_noise
    )
    expert_axes = (
        axis_angle_matrix(np.broadcast_to(INSERTION_AXIS, twist.shape + (3,)), twist) @ turned
    )
    return expert_eigenvalues, expert_axes
