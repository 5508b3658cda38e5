"""Action modes: how an action in ``[-1, 1]^n`` becomes the stiffness ``K = V diag(lambda) V^T``.

One small object per mode, so that the env never tests a mode's name: it asks the mode for its
action size, for the stiffness an action commands, for the action that commands a stiffness (and
the prior: ``prior_action``), whether the prior is observed and whether the reward pulls towards
it. ``exploration_scale`` says what one action unit is worth in log-stiffness (eigenvalue
components) and radians (rotation components): PPO uses it to start every mode with the same
exploration noise in physical units.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from types import SimpleNamespace

import numpy as np

from envs import kernels
from envs.stiffness import LogEigenRange, eigen_assignments, smallest_rotation
from human_prior.metrics import spd_log
from human_prior.model import compose_spd

RESIDUAL_PARAMETERIZATIONS = ("eigen", "log_euclidean")
RESIDUAL_FRAMES = ("prior", "task")
EIGEN_OPTIONS = {"residual_rotation": True, "beta": 1.0, "max_rotation": 0.6}
"""The eigen residual's options and their defaults (refused with another value elsewhere)."""
MODE_DEFAULTS = {
    **EIGEN_OPTIONS,
    "stiffness_range": (30.0, 8000.0),  # N/m: scratch's, prior's and diagonal's eigenvalues
    "residual_parameterization": "log_euclidean",
    "residual_frame": "prior",
    "residual_bounds": (1.7, 1.2),  # log-units: the correction's 99th percentiles (README)
}
"""Every action-mode option's one default: the env's kwargs, ``make_mode`` and ``train/ppo.py``
read them here."""
FULL_ROTATION = 0.5 * math.pi  # rad per action unit of the full-authority modes
_DIAGONAL = (np.arange(3), np.arange(3))
_UPPER = (np.array([0, 0, 1]), np.array([1, 2, 2]))


class ActionMode:
    """Base: ``stiffness(action, prior_eig, prior_axes) -> (eig, axes)`` (``action``: float64 of
    ``action_size``, clipped to ``[-1, 1]`` there) and its inverse."""

    name: str = ""
    observes_prior: bool = False
    penalises_prior: bool = False
    action_size: int = 6
    residual: bool = False  # a correction of the prior: a = 0 commands it exactly

    def stiffness(self, action, prior_eigenvalues, prior_axes):
        raise NotImplementedError

    def _checked(self, action) -> np.ndarray:
        """``action`` as float64 of the mode's size (the compiled maps do not check bounds)."""
        action = np.asarray(action, dtype=np.float64)
        if action.shape != (self.action_size,):
            raise ValueError(
                f"action must have shape ({self.action_size},) in {self.name} mode, "
                f"got {action.shape}"
            )
        return action

    def action_for(self, K, prior_eigenvalues, prior_axes) -> np.ndarray:
        raise NotImplementedError

    def prior_action(self, prior_eigenvalues, prior_axes) -> np.ndarray:
        """The action for the prior ``K_hat`` (the pure model's baseline): zero for the residuals
        (exactly ``K_hat``), elsewhere the mode's inverse (exact within its bounds; ``diagonal``
        commands ``K_hat``'s diagonal)."""
        if self.residual:  # a = 0 is exactly the prior
            return np.zeros(self.action_size)
        K = compose_spd(prior_eigenvalues, prior_axes)
        return self.action_for(K, prior_eigenvalues, prior_axes)

    def exploration_scale(self) -> np.ndarray:
        raise NotImplementedError


@dataclass
class ResidualMode(ActionMode):
    """``lambda_i = lambda_hat_i exp(beta a_i)`` along the prior's axes, which turn by the rotation
    vector ``max_rotation * a[3:6]`` (task frame); ``a = 0`` is exactly the prior."""

    beta: float = EIGEN_OPTIONS["beta"]
    max_rotation: float = EIGEN_OPTIONS["max_rotation"]
    rotation: bool = EIGEN_OPTIONS["residual_rotation"]
    name = "residual"
    observes_prior = True
    residual = True

    def __post_init__(self) -> None:
        for field_name in ("beta", "max_rotation"):
            value = getattr(self, field_name)
            if not (np.isfinite(value) and value > 0):
                raise ValueError(f"{field_name} must be positive, got {value}")
        self.action_size = 6 if self.rotation else 3

    def stiffness(self, action, prior_eigenvalues, prior_axes):
        return kernels.residual_stiffness(
            self._checked(action), prior_eigenvalues, prior_axes, self.beta, self.max_rotation
        )

    def action_for(self, K, prior_eigenvalues, prior_axes) -> np.ndarray:
        """The action commanding ``K``: of the 24 ways to write ``K`` as eigenvalues along the
        prior's axes turned by a rotation, the one that needs the least clipping to fit the
        action box (then the smallest largest component), clipped to it: exact whenever one of
        them lies inside the box (and ``K``'s eigenvalues are distinct). Without rotation, ``K``
        projected on the prior's axes."""
        if not self.rotation:
            along = np.einsum("ji,jk,ki->i", prior_axes, K, prior_axes)
            return np.clip(np.log(along / prior_eigenvalues) / self.beta, -1.0, 1.0)
        eigenvalues, rotations = eigen_assignments(K, prior_axes)
        candidates = np.hstack(
            (np.log(eigenvalues / prior_eigenvalues) / self.beta, rotations / self.max_rotation)
        )
        size = np.abs(candidates)
        outside = np.square(np.maximum(size - 1.0, 0.0)).sum(axis=1)
        best = candidates[int(np.lexsort((size.max(axis=1), outside))[0])]
        return np.clip(best, -1.0, 1.0)

    def exploration_scale(self) -> np.ndarray:
        return np.array([self.beta] * 3 + [self.max_rotation] * (self.action_size - 3))


@dataclass
class LogEuclideanResidualMode(ActionMode):
    """``log K = F (F^T log K_hat F + S(a)) F^T``: a symmetric correction ``S`` of the prior's
    matrix logarithm, written in the frame ``F``, the prior's own axes (``frame="prior"``: the
    diagonal scales along them, the off-diagonal couples them) or the task frame (``"task"``, the
    wrist sensor's). ``S``'s diagonal is ``diagonal_bound * a[:3]``, its (0,1), (0,2), (1,2)
    entries ``off_diagonal_bound * a[3:6]``. ``a = 0`` is exactly the prior; ``K`` is smooth in
    ``a`` whatever the prior's shape (no eigenvector of ``K_hat`` has to be chosen for ``a`` to
    act), and every ``K`` whose correction is within the bounds has its action
    (``action_for`` is exact there). Like the eigen residual it has no stiffness range: at the
    bounds' corners the eigenvalues reach up to ``e^(+-4.1)`` times the prior's (Gershgorin).
    One compiled ``eigh`` per control step (``kernels.log_euclidean_stiffness``)."""

    diagonal_bound: float = MODE_DEFAULTS["residual_bounds"][0]
    off_diagonal_bound: float = MODE_DEFAULTS["residual_bounds"][1]
    frame: str = MODE_DEFAULTS["residual_frame"]
    name = "residual"
    observes_prior = True
    residual = True
    action_size = 6

    def __post_init__(self) -> None:
        for field_name in ("diagonal_bound", "off_diagonal_bound"):
            value = getattr(self, field_name)
            if not (np.isfinite(value) and value > 0):
                raise ValueError(f"{field_name} must be positive, got {value}")
        if self.frame not in RESIDUAL_FRAMES:
            raise ValueError(f"frame must be one of {RESIDUAL_FRAMES}, got {self.frame!r}")
        self._bounds = np.array([self.diagonal_bound, self.off_diagonal_bound])
        self._scale = np.repeat(self._bounds, 3)

    def _frame(self, prior_axes: np.ndarray) -> np.ndarray:
        return prior_axes if self.frame == "prior" else np.eye(3)

    def stiffness(self, action, prior_eigenvalues, prior_axes):
        return kernels.log_euclidean_stiffness(
            self._checked(action),
            np.asarray(prior_eigenvalues, dtype=np.float64),
            np.asarray(prior_axes, dtype=np.float64),
            self.frame == "prior",
            self._bounds,
        )

    def correction(self, K, prior_eigenvalues, prior_axes) -> np.ndarray:
        """``S``, unbounded: ``F^T (log K - log K_hat) F`` as its 6 components (diagonal, then
        the (0,1), (0,2), (1,2) entries)."""
        frame = self._frame(prior_axes)
        log_prior = compose_spd(np.log(prior_eigenvalues), prior_axes)
        S = frame.T @ (spd_log(K) - log_prior) @ frame
        return np.concatenate((S[_DIAGONAL], S[_UPPER]))

    def action_for(self, K, prior_eigenvalues, prior_axes) -> np.ndarray:
        """Exact when ``K``'s correction lies within the bounds; each component clipped alone."""
        correction = self.correction(np.asarray(K, float), prior_eigenvalues, prior_axes)
        return np.clip(correction / self._scale, -1.0, 1.0)

    def exploration_scale(self) -> np.ndarray:
        """Log-units per action unit: the diagonal's and the couplings' (the couplings stand in
        for the rotation components of the other modes)."""
        return self._scale.copy()


@dataclass
class FullMode(ActionMode):
    """Any SPD stiffness in range: ``log lambda = log lambda_0 + s a[:3]`` (clipped to the range,
    ``s`` half its log-span) and axes ``R((pi/2) a[3:6]) V_0``. ``origin`` (N/m, SPD) sets
    ``lambda_0, V_0``: what ``a = 0`` commands; by default isotropic at the range's geometric mean.
    ``observes_prior`` and ``penalises_prior`` make it the ``prior`` mode."""

    stiffness_range: tuple[float, float] = MODE_DEFAULTS["stiffness_range"]
    origin: np.ndarray | None = None
    observes_prior: bool = False
    penalises_prior: bool = False
    name: str = "scratch"

    def __post_init__(self) -> None:
        self.range = LogEigenRange(*self.stiffness_range)
        if self.origin is None:
            self.log_centre, self.frame = np.full(3, self.range.log_middle), np.eye(3)
        else:
            origin = np.asarray(self.origin, dtype=float)
            if origin.shape != (3, 3) or not np.all(np.isfinite(origin)):
                raise ValueError(f"origin must be a finite 3x3 stiffness, got {self.origin!r}")
            eigenvalues, vectors = np.linalg.eigh(0.5 * (origin + origin.T))
            if not self.range.contains(eigenvalues):
                raise ValueError(
                    f"origin's eigenvalues {np.round(eigenvalues, 1).tolist()} N/m must lie in "
                    f"stiffness_range {self.stiffness_range}"
                )
            if np.linalg.det(vectors) < 0:
                vectors[:, 0] *= -1.0
            self.log_centre, self.frame = np.log(eigenvalues), np.ascontiguousarray(vectors)

    def stiffness(self, action, prior_eigenvalues=None, prior_axes=None):
        r = self.range
        return kernels.log_range_stiffness(
            self._checked(action),
            self.log_centre,
            r.half_span,
            r.log_min,
            r.log_max,
            FULL_ROTATION,
            self.frame,
        )

    def action_for(self, K, prior_eigenvalues=None, prior_axes=None) -> np.ndarray:
        """Exact when ``K``'s eigenvalues are in range and its axes within the rotation box."""
        eigenvalues, rotation = smallest_rotation(np.asarray(K, dtype=float), self.frame)
        action = np.empty(6)
        action[:3] = self.range.to_unit(eigenvalues, self.log_centre)
        action[3:] = np.clip(rotation / FULL_ROTATION, -1.0, 1.0)
        return action

    def exploration_scale(self) -> np.ndarray:
        return np.array([self.range.half_span] * 3 + [FULL_ROTATION] * 3)


@dataclass
class DiagonalMode(ActionMode):
    """Task-frame diagonal gains in log scale over the range (robosuite's ``variable_kp``)."""

    stiffness_range: tuple[float, float] = MODE_DEFAULTS["stiffness_range"]
    name = "diagonal"
    action_size = 3

    def __post_init__(self) -> None:
        self.range = LogEigenRange(*self.stiffness_range)
        self._log_middle, self._identity = np.full(3, self.range.log_middle), np.eye(3)

    def stiffness(self, action, prior_eigenvalues=None, prior_axes=None):
        r = self.range
        return kernels.log_range_stiffness(
            self._checked(action), self._log_middle, r.half_span, r.log_min, r.log_max, 0.0,
            self._identity,
        )  # fmt: skip

    def action_for(self, K, prior_eigenvalues=None, prior_axes=None) -> np.ndarray:
        """The diagonal of ``K`` (its off-diagonal part cannot be commanded)."""
        return self.range.to_unit(np.diag(np.asarray(K, dtype=float)))

    def exploration_scale(self) -> np.ndarray:
        return np.full(3, self.range.half_span)


def _residual(options: SimpleNamespace) -> ActionMode:
    if options.residual_parameterization == "log_euclidean":
        bounds = tuple(options.residual_bounds)
        if len(bounds) != 2:
            raise ValueError(f"residual_bounds must be (diagonal, off_diagonal), got {bounds}")
        return LogEuclideanResidualMode(*bounds, frame=options.residual_frame)
    return ResidualMode(options.beta, options.max_rotation, options.residual_rotation)


MODES: dict[str, Callable[[SimpleNamespace], ActionMode]] = {
    "residual": _residual,
    "prior": lambda o: FullMode(o.stiffness_range, o.origin_stiffness, True, True, "prior"),
    "scratch": lambda o: FullMode(o.stiffness_range, o.origin_stiffness),
    "diagonal": lambda o: DiagonalMode(o.stiffness_range),
}
"""The action modes by name, each built from the options ``make_mode`` checked (adding a mode: its
class above and one line here)."""


def make_mode(
    name: str,
    *,
    residual_rotation: bool = EIGEN_OPTIONS["residual_rotation"],
    beta: float = EIGEN_OPTIONS["beta"],
    max_rotation: float = EIGEN_OPTIONS["max_rotation"],
    stiffness_range: tuple[float, float] = MODE_DEFAULTS["stiffness_range"],
    origin_stiffness: np.ndarray | None = None,
    residual_parameterization: str = MODE_DEFAULTS["residual_parameterization"],
    residual_frame: str = MODE_DEFAULTS["residual_frame"],
    residual_bounds: tuple[float, float] = MODE_DEFAULTS["residual_bounds"],
) -> ActionMode:
    """The mode called ``name`` with its options (``ValueError`` for an unknown name).
    ``residual_parameterization``: ``"eigen"`` (eigenvalue factors and a rotation: ``beta``,
    ``max_rotation``, ``residual_rotation``) or ``"log_euclidean"`` (a bounded correction of
    ``log K_hat`` in ``residual_frame``, with the diagonal and off-diagonal bounds
    ``residual_bounds``)."""
    if name not in tuple(MODES):  # a tuple: an unhashable name is refused like any other
        raise ValueError(f"mode must be one of {tuple(MODES)}, got {name!r}")
    if residual_parameterization not in RESIDUAL_PARAMETERIZATIONS:
        raise ValueError(
            f"residual_parameterization must be one of {RESIDUAL_PARAMETERIZATIONS}, "
            f"got {residual_parameterization!r}"
        )
    if residual_frame not in RESIDUAL_FRAMES:
        raise ValueError(f"residual_frame must be one of {RESIDUAL_FRAMES}, got {residual_frame!r}")
    if residual_parameterization == "log_euclidean":
        given = {"residual_rotation": residual_rotation, "beta": beta, "max_rotation": max_rotation}
        for option, value in given.items():
            if value != EIGEN_OPTIONS[option]:
                raise ValueError(
                    f"{option}={value!r} is the eigen residual's option; it needs "
                    "residual_parameterization='eigen' (the default is 'log_euclidean')"
                )
    options = SimpleNamespace(
        residual_rotation=residual_rotation,
        beta=beta,
        max_rotation=max_rotation,
        stiffness_range=stiffness_range,
        origin_stiffness=origin_stiffness,
        residual_parameterization=residual_parameterization,
        residual_frame=residual_frame,
        residual_bounds=residual_bounds,
    )
    return MODES[name](options)
