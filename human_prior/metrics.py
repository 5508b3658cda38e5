"""Distances and error metrics between stiffness matrices (equations 12-14 and section 4).

Matrix logarithms of SPD matrices use ``eigh`` (closed form ``V diag(log w) V^T``); a general
``logm`` is slower and can return complex round-off. Stiffness is in N/m: the log-based metrics are
not unit-invariant, so the unit is part of their definition.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from human_prior._validation import as_matrices
from human_prior.model import compose_spd

PLANES = {"xy": (0, 1), "xz": (0, 2), "yz": (1, 2)}


def spd_eigh(name: str, matrices: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Eigenvalues and eigenvectors of a batch of SPD matrices; ``ValueError`` if not SPD."""
    matrices = as_matrices(name, matrices)
    symmetric = 0.5 * (matrices + np.swapaxes(matrices, -1, -2))
    eigenvalues, eigenvectors = np.linalg.eigh(symmetric)
    if eigenvalues.size and eigenvalues.min() <= 0.0:
        raise ValueError(
            f"{name} must be symmetric positive definite, found eigenvalue {eigenvalues.min():.4g}"
        )
    return eigenvalues, eigenvectors


def spd_log(matrices: np.ndarray, name: str = "K") -> np.ndarray:
    """Matrix logarithm of SPD matrices, ``(..., 3, 3)``."""
    eigenvalues, eigenvectors = spd_eigh(name, matrices)
    return compose_spd(np.log(eigenvalues), eigenvectors)


def spd_exp(log_matrices: np.ndarray) -> np.ndarray:
    """Inverse of :func:`spd_log` for symmetric matrices."""
    symmetric = as_matrices("log_matrices", log_matrices)
    eigenvalues, eigenvectors = np.linalg.eigh(symmetric)
    return compose_spd(np.exp(eigenvalues), eigenvectors)


def frobenius(matrices: np.ndarray) -> np.ndarray:
    return np.sqrt(np.einsum("...ij,...ij->...", matrices, matrices))


def log_frobenius(K1: np.ndarray, K2: np.ndarray) -> np.ndarray:
    """Log-Euclidean distance ``||log K1 - log K2||_F``, batched over leading dimensions."""
    return frobenius(spd_log(K1, "K1") - spd_log(K2, "K2"))


def model_error(K_model: np.ndarray, K_measured: np.ndarray) -> float:
    """Equation (13): mean of ``||log K_model - log K_meas||_F / ||log K_meas - log I||_F``."""
    log_measured = spd_log(K_measured, "K_measured")
    log_model = spd_log(K_model, "K_model")
    denominator = frobenius(log_measured)
    if np.any(denominator == 0.0):
        raise ValueError("K_measured contains the identity, for which equation (13) is undefined")
    return float(np.mean(frobenius(log_model - log_measured) / denominator))


def plane_block(K: np.ndarray, plane: str) -> np.ndarray:
    """The 2x2 stiffness restricted to displacements in ``plane`` ("xy", "xz" or "yz"): the
    ellipse drawn in the paper's Figures 6 and 8."""
    if plane not in PLANES:
        raise ValueError(f"plane must be one of {sorted(PLANES)}, got {plane!r}")
    i, j = PLANES[plane]
    return np.asarray(K)[..., [i, j], :][..., :, [i, j]]


def principal_axis_angle_error(
    K_model: np.ndarray, K_measured: np.ndarray, plane: str
) -> np.ndarray:
    """Angle (rad, in [0, pi/2]) between the major axes of the two ellipses in ``plane``,
    per sample. Axes have no sign, so the angle is folded into [0, pi/2]."""
    spd_eigh("K_model", K_model)
    spd_eigh("K_measured", K_measured)
    major = [np.linalg.eigh(plane_block(K, plane))[1][..., :, -1] for K in (K_model, K_measured)]
    cosine = np.abs(np.einsum("...i,...i->...", major[0], major[1]))
    return np.arccos(np.clip(cosine, 0.0, 1.0))


def ellipse_area_error(K_model: np.ndarray, K_measured: np.ndarray, plane: str) -> np.ndarray:
    """``|S_p - S_m| / S_m`` per sample, equation (14) before averaging. The stiffness ellipse
    has the 2x2 eigenvalues as semi-axes, so its area is ``pi det``."""
    spd_eigh("K_model", K_model)
    spd_eigh("K_measured", K_measured)
    area_model = np.linalg.det(plane_block(K_model, plane))
    area_measured = np.linalg.det(plane_block(K_measured, plane))
    return np.abs(area_model - area_measured) / area_measured


@dataclass(frozen=True)
class StiffnessComparison:
    """The paper's section-4 figures for one set of predicted vs measured matrices."""

    model_error: float  # E_K, equation (13)
    angle_error_xy: float  # mean major-axis angle error on X-Y, rad
    angle_error_xy_std: float
    angle_error_xz: float
    angle_error_xz_std: float
    area_error_xy: float  # delta, equation (14)
    area_error_xy_std: float
    area_error_xz: float
    area_error_xz_std: float

    def as_dict(self) -> dict[str, float]:
        return asdict(self)


def compare_stiffness(K_model: np.ndarray, K_measured: np.ndarray) -> StiffnessComparison:
    """All of section 4's error figures at once."""
    figures = {"model_error": model_error(K_model, K_measured)}
    for plane in ("xy", "xz"):
        for metric, function in (
            ("angle_error", principal_axis_angle_error),
            ("area_error", ellipse_area_error),
        ):
            values = function(K_model, K_measured, plane)
            figures[f"{metric}_{plane}"] = float(np.mean(values))
            figures[f"{metric}_{plane}_std"] = float(np.std(values))
    return StiffnessComparison(**figures)
