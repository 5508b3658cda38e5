"""The reward of one control step as its named terms (Gymnasium's ``reward_*`` in ``info``)."""

from __future__ import annotations

import numpy as np

from envs.config import RewardConfig
from human_prior.model import compose_spd


def reward_terms(
    weights: RewardConfig,
    depth_gain: float,
    success_depth: float,
    force_ratio: float,
    success: bool,
    failed: bool,
    prior_distance: float | None = None,
) -> dict[str, float]:
    """``depth_gain``: the step's increase of insertion depth (m), scaled by ``success_depth``;
    ``force_ratio``: the step's peak contact force over the force limit (capped at 2);
    ``prior_distance``: ``||log K - log K_hat||_F`` where the mode penalises it (``None``: 0)."""
    return {
        "reward_progress": weights.progress_weight * depth_gain / success_depth,
        "reward_success": weights.success_bonus * float(success),
        "reward_force": -weights.force_weight * min(force_ratio, 2.0) ** 2,
        "reward_failure": -weights.failure_penalty * float(failed),
        "reward_prior": 0.0 if prior_distance is None else -weights.prior_weight * prior_distance,
    }


def log_distance(
    eigenvalues: np.ndarray, axes: np.ndarray, prior_eigenvalues: np.ndarray, prior_axes: np.ndarray
) -> float:
    """``||log K - log K_hat||_F`` of two stiffnesses in eigen form (``human_prior.metrics.
    log_frobenius`` takes matrices and decomposes them; here the eigen form is at hand)."""
    log_K = compose_spd(np.log(eigenvalues), axes)
    log_prior = compose_spd(np.log(prior_eigenvalues), prior_axes)
    return float(np.linalg.norm(log_K - log_prior))
