"""Stiffness parameterisations shared by the action modes.

Every map returns eigenvalues ``(3,)`` (N/m) and axes ``(3, 3)`` (columns, task frame), the form
the impedance actuators take directly, so no eigen-decomposition runs in the control loop (but
in the log-Euclidean residual's, whose correction mixes the prior's axes).
"""

from __future__ import annotations

import itertools
import math

import numpy as np

from envs import kernels


class LogEigenRange:
    """Eigenvalues in ``[k_min, k_max]`` N/m, addressed in log scale: ``log lambda = centre +
    half_span * unit``, clipped to the range (``centre`` defaults to the middle; the map itself is
    ``envs.kernels.log_range_stiffness``, its inverse ``to_unit``)."""

    def __init__(self, k_min: float, k_max: float):
        if not (np.isfinite(k_min) and np.isfinite(k_max) and 0 < k_min < k_max):
            raise ValueError(
                f"stiffness_range must be (low, high) with 0 < low < high, got ({k_min}, {k_max})"
            )
        self.k_min, self.k_max = float(k_min), float(k_max)
        self.log_min, self.log_max = math.log(k_min), math.log(k_max)
        self.half_span = 0.5 * (self.log_max - self.log_min)
        self.log_middle = 0.5 * (self.log_max + self.log_min)

    def to_unit(self, eigenvalues: np.ndarray, log_centre: np.ndarray | float | None = None):
        centre = self.log_middle if log_centre is None else log_centre
        return np.clip((np.log(eigenvalues) - centre) / self.half_span, -1.0, 1.0)

    def contains(self, eigenvalues: np.ndarray) -> bool:
        return bool(np.all((eigenvalues >= self.k_min) & (eigenvalues <= self.k_max)))


_AXIS_PERMUTATIONS = np.array(
    [
        np.eye(3)[:, list(order)] * signs
        for order in itertools.permutations(range(3))
        for signs in itertools.product((1.0, -1.0), repeat=3)
    ]
)


def eigen_assignments(K: np.ndarray, frame: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Every way of writing ``K`` as eigenvalues along ``frame``'s columns turned by a rotation:
    the 24 orderings and signs of its eigenvectors that make a proper rotation, as eigenvalues
    ``(24, 3)`` (the one along each column of ``frame``) and rotation vectors ``(24, 3)``."""
    eigenvalues, eigenvectors = np.linalg.eigh(0.5 * (K + K.T))
    candidates = eigenvectors @ _AXIS_PERMUTATIONS  # all 48 orderings and signs
    proper = np.linalg.det(candidates) > 0
    rotvecs = kernels.rotation_vectors(candidates[proper] @ frame.T)
    orders = np.abs(_AXIS_PERMUTATIONS[proper]).argmax(axis=1)
    return eigenvalues[orders], rotvecs


def smallest_rotation(K: np.ndarray, frame: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Eigenvalues of ``K`` and the rotation vector (task frame) turning ``frame`` onto its
    eigenvectors, choosing among the 24 equivalent orderings and signs the smallest rotation
    (largest component smallest), so that the rotation fits the action box."""
    eigenvalues, rotvecs = eigen_assignments(K, frame)
    best = int(np.argmin(np.abs(rotvecs).max(axis=1)))
    return eigenvalues[best], rotvecs[best]
