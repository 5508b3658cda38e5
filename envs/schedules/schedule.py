"""The type of a stiffness schedule, shared by every task's episodes (their ``K_hat`` and
``K_star``), the controls made from them (``envs.schedules.sources``) and the action modes that
read them: so it lives with the schedules, not with a task."""

from __future__ import annotations

import numpy as np

from human_prior.model import compose_spd, sorted_eigh


class Schedule:
    """A stiffness schedule at the control steps ``k = 0..n`` in robot units (N/m): the prior
    ``K_hat`` (born in the eigen form the model gives, the form the residual mode and the
    observation read) or the expert ``K_star`` (born as matrices, the sum the strategy makes).
    Each keeps the form it was born in exactly; the other form is computed on first use."""

    def __init__(
        self,
        eigenvalues: np.ndarray | None = None,  # (n+1, 3), descending
        axes: np.ndarray | None = None,  # (n+1, 3, 3), right-handed columns
        *,
        matrices: np.ndarray | None = None,  # (n+1, 3, 3) symmetric
    ):
        eigen_given = (eigenvalues is not None, axes is not None)
        born_as_eigen = all(eigen_given) and matrices is None
        born_as_matrices = not any(eigen_given) and matrices is not None
        if not (born_as_eigen or born_as_matrices):
            raise ValueError("a Schedule takes either eigenvalues and axes, or matrices")
        self._eigen = None if matrices is not None else (eigenvalues, axes)
        self._matrices = matrices
        self._born_as_matrices = born_as_matrices

    @classmethod
    def of_matrices(cls, matrices: np.ndarray) -> Schedule:
        return cls(matrices=matrices)

    @property
    def eigenvalues(self) -> np.ndarray:
        return self._eigen_form()[0]

    @property
    def axes(self) -> np.ndarray:
        return self._eigen_form()[1]

    def _eigen_form(self) -> tuple[np.ndarray, np.ndarray]:
        if self._eigen is None:
            self._eigen = sorted_eigh(self._matrices)
        return self._eigen

    @property
    def matrices(self) -> np.ndarray:
        """``K(k)`` at every control step, ``(n+1, 3, 3)``."""
        if self._matrices is None:
            self._matrices = compose_spd(*self._eigen)
        return self._matrices

    def matrix(self, k: int) -> np.ndarray:
        """``K(k)``, from the form the schedule was born in (so always the same bits)."""
        if self._born_as_matrices:
            return self._matrices[k]
        return compose_spd(self._eigen[0][k], self._eigen[1][k])

    def __len__(self) -> int:
        """The number of control steps it covers (``n + 1``)."""
        return len(self._matrices if self._born_as_matrices else self._eigen[0])

    def log_matrices(self) -> np.ndarray:
        """``log K(k)`` at every control step, ``(n+1, 3, 3)`` (the log-Euclidean averages and
        the controls' bases are taken there)."""
        return compose_spd(np.log(self.eigenvalues), self.axes)

    @classmethod
    def from_log_matrices(cls, logs: np.ndarray) -> Schedule:
        """The schedule whose ``log K(k)`` are ``logs``, ``(n+1, 3, 3)`` symmetric."""
        eigenvalues, axes = sorted_eigh(logs)
        return cls(np.exp(eigenvalues), axes)
