"""The stiffness schedules an episode runs with, chosen once per env from its ``PriorConfig``: the
prior ``K_hat`` the action mode reads its actions against, the expert ``K_star`` the baselines
replay, and the prior's fields of the observation (the prior in use, another source's, or zeros),
each for every control step of the episode."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from envs import kernels
from envs.observation import PRIOR_SIZE
from envs.schedules.schedule import Schedule
from envs.schedules.sources import constant_schedule, stiffness_schedules

if TYPE_CHECKING:  # annotations only: envs.config imports this package (the sources' names)
    from envs.config import PriorConfig
    from envs.tasks.base import Episode, Task


@dataclass(frozen=True)
class EpisodeSchedules:
    """One episode's schedules, row ``k`` for control step ``k`` (``0..n_steps``)."""

    prior: Schedule  # K_hat in use: what a = 0 commands in residual mode
    expert: Schedule  # K_star in use, N/m (privileged)
    observed: np.ndarray  # (n_steps + 1, 12) the observation's prior fields, or (n_steps + 1, 0)


class ScheduleChoice:
    """``PriorConfig``'s sources for the episodes of one env: ``stiffness_source`` gives the prior
    and the expert (``envs.schedules.sources.stiffness_schedules``), ``observed_prior`` what the
    observation shows of a prior (``None``: the prior in use; ``"none"``: zeros, so neither a
    prior nor a time basis), and only in a mode that observes one (``observes_prior``)."""

    def __init__(
        self,
        prior: PriorConfig,
        task: Task,
        control_dt: float,
        n_steps: int,
        observes_prior: bool,
    ):
        self.source = prior.stiffness_source
        self.observed_source = prior.observed_prior or prior.stiffness_source
        self.observes_prior = observes_prior
        self.task, self.control_dt, self.n_steps = task, control_dt, n_steps
        constant = prior.constant_stiffness
        self.constant = None if constant is None else constant_schedule(constant, n_steps)

    def schedules(self, episode: Episode, source: str) -> tuple[Schedule, Schedule]:
        """``(prior, expert)`` of ``episode`` from ``source``."""
        return stiffness_schedules(
            episode, source, self.task, self.control_dt, self.n_steps, self.constant
        )

    def for_episode(self, episode: Episode) -> EpisodeSchedules:
        prior, expert = self.schedules(episode, self.source)
        return EpisodeSchedules(prior, expert, self._observed_fields(episode, prior))

    def _observed_fields(self, episode: Episode, prior: Schedule) -> np.ndarray:
        rows = self.n_steps + 1
        if not self.observes_prior:
            return np.zeros((rows, 0))
        if self.observed_source == "none":
            return np.zeros((rows, PRIOR_SIZE))
        observed = prior
        if self.observed_source != self.source:
            observed, _ = self.schedules(episode, self.observed_source)
        return kernels.prior_observation(observed.eigenvalues, observed.axes)
