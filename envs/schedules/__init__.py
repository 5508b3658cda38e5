"""An episode's stiffness schedules, apart from any task: the type (``schedule``), the sources
they come from, the episode's own or a control (``sources``), and the choice an env makes of
them once from its ``PriorConfig`` (``choice``). A task's episodes carry their own schedules; the
controls are made from those and from the task's own draws (``envs.tasks.base.Task``)."""

from envs.schedules.choice import EpisodeSchedules, ScheduleChoice
from envs.schedules.schedule import Schedule
from envs.schedules.sources import (
    CONSTANT_SOURCES,
    STIFFNESS_SOURCES,
    constant_schedule,
    flattened_schedule,
    population_mean,
    recentred_mean,
    recentred_schedule,
    stiffness_schedules,
)

__all__ = [
    "CONSTANT_SOURCES",
    "STIFFNESS_SOURCES",
    "EpisodeSchedules",
    "Schedule",
    "ScheduleChoice",
    "constant_schedule",
    "flattened_schedule",
    "population_mean",
    "recentred_mean",
    "recentred_schedule",
    "stiffness_schedules",
]
