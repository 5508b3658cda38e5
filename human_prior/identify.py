"""Identification of the four model parameters from measured stiffness, equation (12).

The objective ``sum_i ||log(V_i D_i V_i^T) - log K_i||_F`` is cheap once rewritten in each sample's
model frame: with ``G_i = V_i^T log(K_i) V_i`` it equals
``sum_i sqrt(sum_j (log lambda_ij - G_i,jj)^2 + offdiag(G_i)^2)``, and ``log lambda`` is linear
in ``log A_cc``, ``log alpha1`` and ``log alpha2``. A smooth least-squares fit (several starts)
gives the starting point; L-BFGS-B with the analytic gradient then minimises the paper's sum of
norms. The bounds keep ``c1 >= 0`` and ``c2, alpha1, alpha2 > 0``, so every eigenvalue stays
positive (the paper used MATLAB's fmincon with bounds for the same reason).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from human_prior._validation import as_activation
from human_prior.metrics import StiffnessComparison, compare_stiffness, spd_log
from human_prior.model import (
    MIN_ELBOW_DISTANCE,
    ArmModelParams,
    arm_geometry,
    endpoint_stiffness,
)

DEFAULT_BOUNDS = ((0.0, 2.0e4), (1.0, 5.0e3), (1e-3, 5.0), (1e-3, 50.0))
"""(low, high) for c1 [N/m], c2 [N/m], alpha1 [m], alpha2 [1/m]."""

_SCALE = np.array([1000.0, 100.0, 0.25, 2.5])  # typical magnitudes: the optimiser sees O(1) values


@dataclass(frozen=True)
class IdentificationResult:
    params: ArmModelParams
    cost: float  # equation (12) at the optimum (sum of log-Frobenius distances)
    comparison: StiffnessComparison  # E_K (13), angle and area errors (14) on the fitting data
    n_samples: int
    n_starts: int

    @property
    def model_error(self) -> float:
        return self.comparison.model_error


class _Objective:
    """Equation (12) and its gradient as functions of the free parameters."""

    def __init__(self, l, r, p, K_measured, min_elbow_distance):
        geometry = arm_geometry(l, r, min_elbow_distance)
        log_measured = spd_log(K_measured, "K_measured")
        if log_measured.shape[:-2] != geometry.d1.shape:
            raise ValueError(
                f"K_measured must have shape {geometry.d1.shape + (3, 3)} to match l and r, "
                f"got {np.shape(K_measured)}"
            )
        self.p = np.broadcast_to(as_activation("p", p), geometry.d1.shape).ravel()
        axes = geometry.axes.reshape(-1, 3, 3)
        rotated = np.einsum("nji,njk,nkl->nil", axes, log_measured.reshape(-1, 3, 3), axes)
        self.target = np.einsum("nii->ni", rotated)  # G_jj
        self.offdiag_sq = (rotated**2).sum(axis=(1, 2)) - (self.target**2).sum(axis=1)
        self.log_d1 = np.log(geometry.d1.ravel())
        self.log_d2 = np.log(geometry.d2.ravel())

    def diagonal_residuals(self, theta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        c1, c2, alpha1, alpha2 = theta
        active = c1 * self.p + c2
        log_active = np.log(active)
        log_eig = np.stack(
            (
                log_active,
                log_active + np.log(alpha1) - self.log_d1,
                log_active + np.log(alpha2) + self.log_d2,
            ),
            axis=1,
        )
        return log_eig - self.target, active

    def distances(self, theta: np.ndarray) -> np.ndarray:
        residual, _ = self.diagonal_residuals(theta)
        return np.sqrt((residual**2).sum(axis=1) + np.maximum(self.offdiag_sq, 0.0))

    def cost_and_gradient(self, theta: np.ndarray) -> tuple[float, np.ndarray]:
        residual, active = self.diagonal_residuals(theta)
        distance = np.sqrt((residual**2).sum(axis=1) + np.maximum(self.offdiag_sq, 0.0))
        weight = residual / np.maximum(distance, 1e-300)[:, None]
        d_log_active = weight.sum(axis=1) / active
        gradient = np.array(
            [
                np.sum(d_log_active * self.p),
                np.sum(d_log_active),
                weight[:, 1].sum() / theta[2],
                weight[:, 2].sum() / theta[3],
            ]
        )
        return float(distance.sum()), gradient

    def least_squares_jacobian(self, theta: np.ndarray) -> np.ndarray:
        _, active = self.diagonal_residuals(theta)
        n = len(active)
        jac = np.zeros((n, 3, 4))
        jac[:, :, 0] = (self.p / active)[:, None]
        jac[:, :, 1] = (1.0 / active)[:, None]
        jac[:, 1, 2] = 1.0 / theta[2]
        jac[:, 2, 3] = 1.0 / theta[3]
        return jac.reshape(3 * n, 4)


def identify(
    l: np.ndarray,
    r: np.ndarray,
    p: np.ndarray,
    K_measured: np.ndarray,
    *,
    alpha: tuple[float, float] | None = None,
    bounds: tuple[tuple[float, float], ...] = DEFAULT_BOUNDS,
    n_starts: int = 8,
    seed: int = 0,
    min_elbow_distance: float = MIN_ELBOW_DISTANCE,
) -> IdentificationResult:
    """Fit ``ArmModelParams`` to measured stiffness (N/m) by equation (12).

    ``l``, ``r``: ``(N, 3)`` shoulder->hand and shoulder->elbow vectors (m) in the frame of
    ``K_measured`` ``(N, 3, 3)``; ``p``: ``(N,)`` activation. ``alpha=(alpha1, alpha2)`` fixes the
    shape parameters and fits only ``c1, c2`` (Table 1's "avg alpha" column).
    """
    if n_starts < 1:
        raise ValueError(f"n_starts must be >= 1, got {n_starts}")
    bounds_array = np.array(bounds, dtype=float)
    if bounds_array.shape != (4, 2) or np.any(bounds_array[:, 0] >= bounds_array[:, 1]):
        raise ValueError(f"bounds must be four (low, high) pairs with low < high, got {bounds}")
    if bounds_array[0, 0] < 0 or np.any(bounds_array[1:, 0] <= 0):
        raise ValueError(
            "bounds must keep c1 >= 0 and c2, alpha1, alpha2 > 0 (positive eigenvalues), "
            f"got {bounds}"
        )
    objective = _Objective(l, r, p, K_measured, min_elbow_distance)
    free = np.ones(4, dtype=bool)
    fixed = np.zeros(4)
    if alpha is not None:
        fixed_params = ArmModelParams(0.0, 1.0, *alpha)  # validates alpha
        free[2:] = False
        fixed[2:] = (fixed_params.alpha1, fixed_params.alpha2)

    def full(x: np.ndarray) -> np.ndarray:
        theta = fixed.copy()
        theta[free] = x * _SCALE[free]
        return theta

    low, high = bounds_array[free, 0] / _SCALE[free], bounds_array[free, 1] / _SCALE[free]
    rng = np.random.default_rng(seed)
    starts = [np.clip(np.ones(free.sum()), low, high)]
    for _ in range(n_starts - 1):
        starts.append(np.exp(rng.uniform(np.log(np.maximum(low, 1e-3)), np.log(high))))

    def residuals(x):
        return objective.diagonal_residuals(full(x))[0].ravel()

    def jacobian(x):
        return (objective.least_squares_jacobian(full(x)) * _SCALE)[:, free]

    # scipy.optimize is imported here, not with the module: it takes most of a second, and every
    # process that imports the env would pay it without identifying a model.
    from scipy.optimize import least_squares, minimize

    candidates = []
    for start in starts:
        fit = least_squares(
            residuals,
            start,
            jac=jacobian,
            bounds=(low, high),
            xtol=1e-14,
            ftol=1e-14,
            gtol=1e-14,
            method="trf",
        )
        candidates.append(fit.x)

    def cost(x):
        value, gradient = objective.cost_and_gradient(full(x))
        return value, (gradient * _SCALE)[free]

    best_x = min(candidates, key=lambda x: cost(x)[0])
    refined = minimize(
        cost,
        best_x,
        jac=True,
        method="L-BFGS-B",
        bounds=list(zip(low, high, strict=True)),
        options={"ftol": 1e-15, "gtol": 1e-12, "maxiter": 2000},
    )
    if refined.fun < cost(best_x)[0]:
        best_x = refined.x
    theta = full(best_x)
    params = ArmModelParams(*(float(v) for v in theta))
    K_model = endpoint_stiffness(l, r, p, params, min_elbow_distance)
    return IdentificationResult(
        params=params,
        cost=cost(best_x)[0],
        comparison=compare_stiffness(K_model, K_measured),
        n_samples=len(objective.p),
        n_starts=n_starts,
    )
