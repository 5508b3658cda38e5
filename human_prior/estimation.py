"""Stiffness from perturbation experiments (section 3.1 of the paper).

Sign convention: ``forces`` are the restoring forces the hand exerts on the handle,
``F = -K dx`` for a displacement ``dx`` of the hand (both in the same frame, N and m).
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from human_prior._validation import as_vectors
from human_prior.metrics import spd_eigh

PROTOCOL_DIRECTIONS = ("x", "y", "z", "xy", "yz", "xz")
"""The paper's six perturbation directions; ``xy`` is along (x + y)/sqrt(2), and so on."""

_AXIS = {"x": 0, "y": 1, "z": 2}


def protocol_direction(name: str) -> np.ndarray:
    """Unit vector of one of :data:`PROTOCOL_DIRECTIONS`."""
    if name not in PROTOCOL_DIRECTIONS:
        raise ValueError(f"direction must be one of {PROTOCOL_DIRECTIONS}, got {name!r}")
    vector = np.zeros(3)
    for axis in name:
        vector[_AXIS[axis]] = 1.0
    return vector / np.linalg.norm(vector)


def _symmetric_design(displacements: np.ndarray) -> np.ndarray:
    """Rows of ``K dx`` as linear functions of (Kxx, Kyy, Kzz, Kxy, Kxz, Kyz)."""
    x, y, z = displacements[:, 0], displacements[:, 1], displacements[:, 2]
    zero = np.zeros_like(x)
    rows_x = np.stack((x, zero, zero, y, z, zero), axis=1)
    rows_y = np.stack((zero, y, zero, x, zero, z), axis=1)
    rows_z = np.stack((zero, zero, z, zero, x, y), axis=1)
    return np.stack((rows_x, rows_y, rows_z), axis=1).reshape(-1, 6)


def _unpack(k: np.ndarray) -> np.ndarray:
    kxx, kyy, kzz, kxy, kxz, kyz = k
    return np.array([[kxx, kxy, kxz], [kxy, kyy, kyz], [kxz, kyz, kzz]])


def estimate_stiffness(displacements: np.ndarray, forces: np.ndarray) -> np.ndarray:
    """Symmetric least-squares stiffness (N/m) from ``N`` samples of hand displacement (m) and
    restoring force (N), each ``(N, 3)``. Raises ``ValueError`` when the displacements do not span
    3-D space or the estimate is not positive definite (the paper discards such trials)."""
    displacements = as_vectors("displacements", displacements)
    forces = as_vectors("forces", forces)
    if displacements.ndim != 2 or displacements.shape != forces.shape:
        raise ValueError(
            f"displacements and forces must both have shape (N, 3), got {displacements.shape} "
            f"and {forces.shape}"
        )
    if np.linalg.matrix_rank(displacements, tol=1e-9) < 3:
        raise ValueError("displacements must span three independent directions to identify K")
    design = _symmetric_design(displacements)
    solution, *_ = np.linalg.lstsq(design, -forces.reshape(-1), rcond=None)
    stiffness = _unpack(solution)
    spd_eigh("estimated stiffness", stiffness)
    return stiffness


def stiffness_from_directional(directional: Mapping[str, float]) -> np.ndarray:
    """K from the six scalar directional stiffnesses ``k_u = u^T K u`` of the protocol.

    The diagonal is ``k_x, k_y, k_z``; an off-diagonal term is ``K_xy = k_xy - (K_xx + K_yy)/2``
    because ``k_xy = (K_xx + K_yy + 2 K_xy) / 2`` along ``(x + y)/sqrt(2)``.
    """
    missing = [name for name in PROTOCOL_DIRECTIONS if name not in directional]
    if missing:
        raise ValueError(f"directional must contain {PROTOCOL_DIRECTIONS}, missing {missing}")
    k = {name: float(directional[name]) for name in PROTOCOL_DIRECTIONS}
    for name, value in k.items():
        if not np.isfinite(value) or value <= 0:
            raise ValueError(f"directional[{name!r}] must be a positive stiffness, got {value}")
    stiffness = np.diag([k["x"], k["y"], k["z"]])
    for pair in ("xy", "yz", "xz"):
        i, j = _AXIS[pair[0]], _AXIS[pair[1]]
        stiffness[i, j] = stiffness[j, i] = k[pair] - 0.5 * (stiffness[i, i] + stiffness[j, j])
    spd_eigh("stiffness from directional data", stiffness)
    return stiffness


def directional_stiffness(
    displacements: np.ndarray, forces: np.ndarray, direction: np.ndarray
) -> float:
    """Scalar stiffness along ``direction`` from one perturbation: the least-squares slope of
    ``-u . F`` against ``u . dx``."""
    displacements = as_vectors("displacements", displacements)
    forces = as_vectors("forces", forces)
    u = as_vectors("direction", direction)
    u = u / np.linalg.norm(u)
    along = displacements @ u
    if np.dot(along, along) == 0.0:
        raise ValueError("displacements have no component along direction")
    return float(-(forces @ u) @ along / np.dot(along, along))
