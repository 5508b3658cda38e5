"""How an action becomes a stiffness: one parameterisation per action mode.

Every map returns eigenvalues ``(3,)`` (N/m) and axes ``(3, 3)`` (columns, task frame), the form
the impedance actuators take directly, so no eigen-decomposition runs in the control loop.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
from scipy.spatial.transform import Rotation

MODES = ("residual", "prior", "scratch", "diagonal")


def rotation_from_vector(rotation_vector: np.ndarray) -> np.ndarray:
    """Rodrigues' formula for one rotation vector (scalar math: this runs every control step)."""
    x, y, z = (float(v) for v in rotation_vector)
    angle = math.sqrt(x * x + y * y + z * z)
    if angle < 1e-12:
        return np.eye(3)
    x, y, z = x / angle, y / angle, z / angle
    s, c = math.sin(angle), math.cos(angle)
    t = 1.0 - c
    return np.array(
        [
            [c + t * x * x, t * x * y - s * z, t * x * z + s * y],
            [t * x * y + s * z, c + t * y * y, t * y * z - s * x],
            [t * x * z - s * y, t * y * z + s * x, c + t * z * z],
        ]
    )


def residual_stiffness(
    action: np.ndarray,
    prior_eigenvalues: np.ndarray,
    prior_axes: np.ndarray,
    beta: float,
    max_rotation: float,
) -> tuple[np.ndarray, np.ndarray]:
    """``lambda_i exp(beta a_i)`` along the prior's axes, the axes optionally turned by the
    rotation vector ``max_rotation * a[3:6]`` (task frame). ``a = 0`` is the prior exactly."""
    eigenvalues = prior_eigenvalues * np.exp(beta * action[:3])
    if action.shape[0] == 3:
        return eigenvalues, prior_axes
    return eigenvalues, rotation_from_vector(max_rotation * action[3:6]) @ prior_axes


class LogEigenRange:
    """Maps [-1, 1] linearly to log-stiffness in [log k_min, log k_max] (and back)."""

    def __init__(self, k_min: float, k_max: float):
        self.log_min, self.log_max = np.log(k_min), np.log(k_max)

    def to_stiffness(self, unit: np.ndarray) -> np.ndarray:
        return np.exp(self.log_min + 0.5 * (unit + 1.0) * (self.log_max - self.log_min))

    def to_unit(self, eigenvalues: np.ndarray) -> np.ndarray:
        unit = 2.0 * (np.log(eigenvalues) - self.log_min) / (self.log_max - self.log_min) - 1.0
        return np.clip(unit, -1.0, 1.0)


def full_stiffness(action: np.ndarray, eigen_range: LogEigenRange) -> tuple[np.ndarray, np.ndarray]:
    """Any SPD stiffness in range: log-eigenvalues from ``a[:3]``, axes the rotation
    ``(pi/2) a[3:6]`` of the task frame. ``a = 0`` is isotropic at the geometric mean."""
    return eigen_range.to_stiffness(action[:3]), rotation_from_vector(0.5 * np.pi * action[3:6])


def diagonal_stiffness(
    action: np.ndarray, eigen_range: LogEigenRange
) -> tuple[np.ndarray, np.ndarray]:
    """Task-frame diagonal gains, robosuite's ``variable_kp`` in log scale."""
    return eigen_range.to_stiffness(action[:3]), np.eye(3)


_AXIS_PERMUTATIONS = [
    np.eye(3)[:, list(order)] * signs
    for order in itertools.permutations(range(3))
    for signs in itertools.product((1.0, -1.0), repeat=3)
]


def full_stiffness_action(K: np.ndarray, eigen_range: LogEigenRange) -> np.ndarray:
    """The ``full_stiffness`` action closest to ``K``: exact when its eigenvalues are in range.
    Of the 24 equivalent orderings and sign choices of the eigenvectors the one with the smallest
    rotation is used, which always fits the action box."""
    eigenvalues, eigenvectors = np.linalg.eigh(0.5 * (K + K.T))
    candidates = [eigenvectors @ P for P in _AXIS_PERMUTATIONS]
    proper = [
        (c, P) for c, P in zip(candidates, _AXIS_PERMUTATIONS, strict=True) if np.linalg.det(c) > 0
    ]
    rotvecs = Rotation.from_matrix(np.stack([c for c, _ in proper])).as_rotvec()
    best = int(np.argmin(np.abs(rotvecs).max(axis=1)))
    order = np.abs(proper[best][1]).argmax(axis=0)
    action = np.empty(6)
    action[:3] = eigen_range.to_unit(eigenvalues[order])
    action[3:] = np.clip(rotvecs[best] / (0.5 * np.pi), -1.0, 1.0)
    return action


def canonical_axes(axes: np.ndarray) -> np.ndarray:
    """Axes with a deterministic sign (non-negative z component, then y, then x) for the
    observation: an eigenvector's sign carries no information."""
    signs = np.ones(3)
    for column in range(3):
        vector = axes[:, column]
        for component in (2, 1, 0):
            if abs(vector[component]) > 1e-9:
                signs[column] = np.sign(vector[component])
                break
    return axes * signs
