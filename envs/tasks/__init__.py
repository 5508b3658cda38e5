"""Tasks: one module and one MJCF file each (``envs/assets/tasks/``)."""

from envs.tasks.episode_stream import EpisodeStream
from envs.tasks.peg_in_hole import (
    STIFFNESS_SOURCES,
    Episode,
    PegInHoleTask,
    Schedule,
    TaskConfig,
    sample_episode,
    sample_episodes,
    stiffness_schedules,
)

__all__ = [
    "STIFFNESS_SOURCES",
    "Episode",
    "EpisodeStream",
    "PegInHoleTask",
    "Schedule",
    "TaskConfig",
    "sample_episode",
    "sample_episodes",
    "stiffness_schedules",
]
