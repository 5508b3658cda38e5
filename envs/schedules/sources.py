"""The sources an episode's ``(prior, expert)`` schedules come from (``STIFFNESS_SOURCES``): the
episode's own, or a control (another episode's, the population's mean, a constant, the own
prior's level without its shape, its shape on a constant's level, the mean's shape there). Each
control is made from episodes alone (their schedules, and more of the task's own draws through
``Task.sample_episodes``), so any task has them."""

from __future__ import annotations

from functools import lru_cache
from typing import TYPE_CHECKING

import numpy as np

from envs.schedules.schedule import Schedule
from human_prior.metrics import spd_log
from human_prior.model import sorted_eigh

if TYPE_CHECKING:
    from envs.tasks.base import Episode, Task

STIFFNESS_SOURCES = (
    "own",
    "shuffled",
    "mean",
    "constant",
    "flattened",
    "recentred",
    "recentred-mean",
)
# The sources that need ``constant_stiffness``.
CONSTANT_SOURCES = ("constant", "recentred", "recentred-mean")
MEAN_POPULATION = 256  # episodes behind the population-mean schedules
MEAN_POPULATION_SEED = 20_260_101


def _log_mean(logs: list[np.ndarray]) -> Schedule:
    """Log-Euclidean mean per control step of ``log K_i(k)``: ``exp(mean_i log K_i(k))``."""
    return Schedule.from_log_matrices(np.mean(logs, axis=0))


@lru_cache(maxsize=8)
def population_mean(config: Task, control_dt: float, n_steps: int) -> tuple[Schedule, Schedule]:
    """The population's mean ``K_hat(t)`` and ``K_star(t)`` schedules (a fixed population of
    ``MEAN_POPULATION`` episodes): a schedule that knows the task but not the episode."""
    rng = np.random.default_rng(MEAN_POPULATION_SEED)
    episodes = config.sample_episodes(rng, control_dt, n_steps, MEAN_POPULATION)
    prior = _log_mean([e.prior.log_matrices() for e in episodes])
    expert = _log_mean([spd_log(e.expert.matrices) for e in episodes])
    return prior, Schedule.of_matrices(expert.matrices)


@lru_cache(maxsize=8)
def recentred_mean(config: Task, control_dt: float, n_steps: int, constant: Schedule) -> Schedule:
    """The population mean's ``K_hat(t)`` time course on ``constant``'s level: the same schedule
    for every episode, so made once per constant (keyed by the object: an env's
    ``ScheduleChoice`` holds one), not at every reset."""
    mean_prior, _ = population_mean(config, control_dt, n_steps)
    return recentred_schedule(mean_prior, constant)


def constant_schedule(stiffness: np.ndarray, n_steps: int) -> Schedule:
    """One SPD stiffness (N/m) at every control step ``k = 0..n_steps``, in the eigen form."""
    eigenvalues, axes = sorted_eigh(np.asarray(stiffness, dtype=float))
    return Schedule(np.tile(eigenvalues, (n_steps + 1, 1)), np.tile(axes, (n_steps + 1, 1, 1)))


def flattened_schedule(prior: Schedule) -> Schedule:
    """The prior's log-Euclidean time-average at every step, ``exp(mean_k log K_hat(k))``: the
    human's level without the shape of its time course."""
    logs = prior.log_matrices()
    return Schedule.from_log_matrices(np.broadcast_to(logs.mean(axis=0), logs.shape))


def recentred_schedule(prior: Schedule, constant: Schedule) -> Schedule:
    """The prior's time course moved onto a constant's level, ``exp(log C + log K_hat(k) -
    mean_k log K_hat(k))``: the human's shape without its level."""
    logs = prior.log_matrices()
    return Schedule.from_log_matrices(constant.log_matrices()[:1] + logs - logs.mean(axis=0))


def stiffness_schedules(
    episode: Episode,
    source: str,
    config: Task,
    control_dt: float,
    n_steps: int,
    constant: Schedule | None = None,
) -> tuple[Schedule, Schedule]:
    """The ``(prior, expert)`` schedules an episode runs with: its own (``"own"``), those of another
    episode (``"shuffled"``: same quality, no information about this one), the population's mean
    (``"mean"``), or as the prior one stiffness at every step (``"constant"``: ``constant``, a
    base that is not the human's), the own prior's time-average (``"flattened"``: its level
    without its shape), its time course on ``constant``'s level (``"recentred"``: its shape
    without its level) or the population mean's time course there (``"recentred-mean"``: a shape
    that knows the task, not the episode). The expert and the reference path are always the
    episode's own, except for ``"shuffled"`` and ``"mean"``'s expert."""
    if source == "own":
        return episode.prior, episode.expert
    if source == "shuffled":
        partner_rng = np.random.default_rng(episode.partner_seed)
        (partner,) = config.sample_episodes(partner_rng, control_dt, n_steps, 1)
        return partner.prior, partner.expert
    if source == "mean":
        return population_mean(config, control_dt, n_steps)
    if source == "flattened":
        return flattened_schedule(episode.prior), episode.expert
    if source in CONSTANT_SOURCES:
        if constant is None:
            raise ValueError(f"stiffness_source {source!r} needs the constant's schedule")
        if source == "constant":
            return constant, episode.expert
        if source == "recentred-mean":
            return recentred_mean(config, control_dt, n_steps, constant), episode.expert
        return recentred_schedule(episode.prior, constant), episode.expert
    raise ValueError(f"stiffness_source must be one of {STIFFNESS_SOURCES}, got {source!r}")
