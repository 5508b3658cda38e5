"""The arm endpoint stiffness model of Wu et al., equations (1)-(10).

``K = V A_cc(p) D_s V^T``: the principal axes ``V`` come from the arm triangle (shoulder, elbow,
hand), the eigenvalues from the co-contraction ``p`` and two distances. All functions are batched
over leading dimensions; positions are in metres and stiffness in N/m.

Equation (7) as printed, ``d2 = r . m/|m|``, is never positive: ``m = (r x l) x l`` points from the
elbow towards the shoulder-hand line. The text defines ``d2`` as the elbow's *distance* from that
line, which is ``|r x l| / |l|``; that is what is implemented (the literal formula would give a
negative eigenvalue).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import astuple, dataclass
from types import MappingProxyType
from typing import NamedTuple

import numpy as np

from human_prior._validation import as_activation, as_finite, as_vectors, cross

MIN_SEGMENT_LENGTH = 1e-3
"""Shortest shoulder-hand or shoulder-elbow vector accepted, in metres."""

MIN_ELBOW_DISTANCE = 1e-3
"""Default singularity tolerance: the elbow must be at least this far (m) from the shoulder-hand
line, otherwise ``n = r x l`` has no direction and the minor axis is undefined."""


@dataclass(frozen=True)
class ArmModelParams:
    """The four personal parameters of the model (Table 1 of the paper).

    ``A_cc(p) = c1 p + c2`` (N/m) is the major eigenvalue; ``alpha1`` (m) and ``alpha2`` (1/m)
    shape the two minor ones. ``c1 >= 0`` and ``c2, alpha1, alpha2 > 0`` keep every eigenvalue
    positive for every activation in [0, 1].
    """

    c1: float
    c2: float
    alpha1: float
    alpha2: float

    def __post_init__(self) -> None:
        for name, value in zip(("c1", "c2", "alpha1", "alpha2"), astuple(self), strict=True):
            if not np.isfinite(value):
                raise ValueError(f"ArmModelParams.{name} must be finite, got {value}")
        if self.c1 < 0.0:
            raise ValueError(f"ArmModelParams.c1 must be >= 0 (N/m per unit MVC), got {self.c1}")
        for name in ("c2", "alpha1", "alpha2"):
            value = getattr(self, name)
            if value <= 0.0:
                raise ValueError(
                    f"ArmModelParams.{name} must be > 0 so that every eigenvalue is positive, "
                    f"got {value}"
                )

    def active_component(self, p: np.ndarray) -> np.ndarray:
        """Equation (8): ``A_cc = c1 p + c2``, in N/m."""
        return self.c1 * np.asarray(p, dtype=float) + self.c2

    def as_array(self) -> np.ndarray:
        return np.array(astuple(self), dtype=float)


SUBJECTS: Mapping[str, ArmModelParams] = MappingProxyType(
    {
        "A": ArmModelParams(1539.478, 238.313, 0.245, 2.712),
        "B": ArmModelParams(1015.907, 99.567, 0.296, 3.231),
        "C": ArmModelParams(3942.261, 152.281, 0.252, 1.892),
        "D": ArmModelParams(1635.365, 72.262, 0.230, 3.428),
        "AVG": ArmModelParams(2033.325, 140.606, 0.255, 2.815),
    }
)
"""Table 1 of the paper: identified parameters of subjects A-D and their average."""

PAPER_MODEL_ERROR: Mapping[str, float] = MappingProxyType(
    {"A": 0.1325, "B": 0.2167, "C": 0.1700, "D": 0.3083, "AVG": 0.2069}
)
"""Table 1's error column, equation (13) on each subject's test half."""


class ArmGeometry(NamedTuple):
    """What the model needs from the arm triangle."""

    axes: np.ndarray  # V, (..., 3, 3): columns l/|l|, m/|m|, n/|n|
    d1: np.ndarray  # |l|, (...)
    d2: np.ndarray  # elbow distance from the shoulder-hand line, (...)


def arm_geometry(
    l: np.ndarray, r: np.ndarray, min_elbow_distance: float = MIN_ELBOW_DISTANCE
) -> ArmGeometry:
    """Principal axes and distances of equations (1)-(7) for shoulder->hand ``l`` and
    shoulder->elbow ``r`` (shape ``(..., 3)``, metres).

    Raises ``ValueError`` for a zero-length segment or an elbow within ``min_elbow_distance`` of
    the shoulder-hand line (a straight arm), where the minor axis is undefined.
    """
    l = as_vectors("l", l)
    r = as_vectors("r", r)
    try:
        l, r = np.broadcast_arrays(l, r)
    except ValueError as error:
        raise ValueError(f"l and r must broadcast, got shapes {l.shape} and {r.shape}") from error
    d1 = np.sqrt(np.einsum("...i,...i->...", l, l))
    r_length = np.sqrt(np.einsum("...i,...i->...", r, r))
    for name, length in (("l", d1), ("r", r_length)):
        if length.size and length.min() < MIN_SEGMENT_LENGTH:
            raise ValueError(
                f"{name} has zero length ({length.min():.3g} m < {MIN_SEGMENT_LENGTH} m)"
            )
    n = cross(r, l)
    n_norm = np.sqrt(np.einsum("...i,...i->...", n, n))
    d2 = n_norm / d1
    if d2.size and d2.min() < min_elbow_distance:
        raise ValueError(
            f"r: the elbow is {d2.min():.3g} m from the shoulder-hand line (< "
            f"min_elbow_distance={min_elbow_distance} m); the arm is singular (straight) and the "
            "minor principal axis is undefined"
        )
    l_hat = l / d1[..., None]
    n_hat = n / n_norm[..., None]
    m_hat = cross(n_hat, l_hat)  # = (r x l) x l normalised, exactly orthogonal
    axes = np.stack((l_hat, m_hat, n_hat), axis=-1)
    return ArmGeometry(axes, d1, d2)


def principal_axes(
    l: np.ndarray, r: np.ndarray, min_elbow_distance: float = MIN_ELBOW_DISTANCE
) -> np.ndarray:
    """Equation (3): ``V = [l/|l|, m/|m|, n/|n|]``, orthonormal and right-handed."""
    return arm_geometry(l, r, min_elbow_distance).axes


def model_eigenvalues(geometry: ArmGeometry, p: np.ndarray, params: ArmModelParams) -> np.ndarray:
    """Equation (9): ``A_cc(p) * (1, alpha1/d1, alpha2 d2)``, shape ``(..., 3)``."""
    p = as_activation("p", p)
    active = params.active_component(p)
    shape = np.broadcast_shapes(active.shape, geometry.d1.shape)
    active = np.broadcast_to(active, shape)
    return np.stack(
        (
            active,
            active * params.alpha1 / geometry.d1,
            active * params.alpha2 * geometry.d2,
        ),
        axis=-1,
    )


def compose_spd(eigenvalues: np.ndarray, axes: np.ndarray) -> np.ndarray:
    """``V diag(eigenvalues) V^T`` for batches (``(..., 3)`` and ``(..., 3, 3)``)."""
    return (axes * eigenvalues[..., None, :]) @ np.swapaxes(axes, -1, -2)


def sorted_eigh(matrices: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``compose_spd``'s inverse: eigenvalues descending (major first, as the model's) and
    right-handed eigenvectors, for batches of symmetric matrices (read from their lower triangle,
    as ``numpy.linalg.eigh`` does)."""
    eigenvalues, axes = np.linalg.eigh(matrices)
    eigenvalues, axes = eigenvalues[..., ::-1], axes[..., ::-1]
    axes = axes * np.where(np.linalg.det(axes) < 0, -1.0, 1.0)[..., None, None]
    return eigenvalues, axes


def endpoint_stiffness_eig(
    l: np.ndarray,
    r: np.ndarray,
    p: np.ndarray,
    params: ArmModelParams,
    min_elbow_distance: float = MIN_ELBOW_DISTANCE,
) -> tuple[np.ndarray, np.ndarray]:
    """The model's eigenvalues ``(..., 3)`` (N/m) and eigenvectors ``V`` ``(..., 3, 3)``."""
    geometry = arm_geometry(l, r, min_elbow_distance)
    eigenvalues = model_eigenvalues(geometry, p, params)
    axes = np.broadcast_to(geometry.axes, eigenvalues.shape[:-1] + (3, 3))
    return eigenvalues, axes


def endpoint_stiffness(
    l: np.ndarray,
    r: np.ndarray,
    p: np.ndarray,
    params: ArmModelParams,
    min_elbow_distance: float = MIN_ELBOW_DISTANCE,
) -> np.ndarray:
    """Equation (10): the endpoint stiffness ``K = V A_cc(p) D_s V^T`` in N/m, ``(..., 3, 3)``,
    expressed in the frame of ``l`` and ``r`` (the shoulder frame in the paper)."""
    eigenvalues, axes = endpoint_stiffness_eig(l, r, p, params, min_elbow_distance)
    return compose_spd(eigenvalues, axes)


def endpoint_stiffness_log(
    l: np.ndarray,
    r: np.ndarray,
    p: np.ndarray,
    params: ArmModelParams,
    min_elbow_distance: float = MIN_ELBOW_DISTANCE,
) -> np.ndarray:
    """``log K = V diag(log lambda) V^T`` in closed form: no decomposition needed."""
    eigenvalues, axes = endpoint_stiffness_eig(l, r, p, params, min_elbow_distance)
    return compose_spd(np.log(eigenvalues), axes)


def rotate_stiffness(stiffness: np.ndarray, rotation: np.ndarray) -> np.ndarray:
    """Equation (11): ``K' = R K R^T`` takes a stiffness from one frame to another, where ``R``
    maps vectors of the old frame into the new one (``R = R_W^SH R_B^W`` in the paper)."""
    rotation = as_finite("rotation", rotation)
    if rotation.shape[-2:] != (3, 3):
        raise ValueError(f"rotation must have shape (..., 3, 3), got {rotation.shape}")
    orthogonality = np.abs(rotation @ np.swapaxes(rotation, -1, -2) - np.eye(3)).max()
    if orthogonality > 1e-6 or np.any(np.linalg.det(rotation) < 0):
        raise ValueError("rotation must be a proper rotation matrix (orthonormal, det +1)")
    stiffness = as_finite("stiffness", stiffness)
    return rotation @ stiffness @ np.swapaxes(rotation, -1, -2)
