"""An env's stream of its task's episodes (any task's: they are drawn by ``Task.sample_episodes``):
episode ``k`` after ``reset(seed=s)`` is the ``k``-th episode drawn from a generator seeded with
``s``, a function of the seed and ``k`` alone."""

from __future__ import annotations

import copy
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from envs.tasks.base import Episode, Task

EPISODES_PER_DRAW = 16  # episodes drawn (and demonstrated) at a time


class EpisodeStream:
    """The env's episodes, from a generator of the stream's own: a copy of the env's ``np_random``
    taken when that generator is new (``reset(seed=...)`` makes a new one; so does assigning
    ``np_random``), after which the env's generator moves to an independent stream of its own
    (a spawned child of its seed sequence), so that what else draws from it neither moves an
    episode nor repeats its draws. So the stream draws ahead without rewinding anything: episode
    ``k`` is the ``k``-th of single draws (``Task.sample_episodes`` of one episode) on
    ``numpy.random.default_rng(seed)``. Only a new generator starts a new stream: changing
    ``np_random``'s state in place (restoring a saved state) does not replay episodes. Episodes
    are drawn ``EPISODES_PER_DRAW`` at a time (their demonstrations computed together, about a
    third of the cost each), but a new stream draws one first (evaluation reseeds every
    episode)."""

    def __init__(self, config: Task, dt: float, n_steps: int):
        self.config, self.dt, self.n_steps = config, dt, n_steps
        self._source: np.random.Generator | None = None  # the env's generator it was copied from
        self._rng: np.random.Generator | None = None  # the stream's own
        self._ahead: list[Episode] = []  # drawn ahead, the next one last

    def next(self, env_rng: np.random.Generator) -> Episode:
        """The stream's next episode; a new stream when ``env_rng`` is another generator."""
        if env_rng is not self._source:
            self._source, self._rng = env_rng, copy.deepcopy(env_rng)
            _move_to_a_child_stream(env_rng)
            self._ahead = self._draw(1)
        elif not self._ahead:
            self._ahead = self._draw(EPISODES_PER_DRAW)
        return self._ahead.pop()

    def _draw(self, count: int) -> list[Episode]:
        episodes = self.config.sample_episodes(self._rng, self.dt, self.n_steps, count)
        return episodes[::-1]


def _move_to_a_child_stream(rng: np.random.Generator) -> None:
    """Set ``rng`` (in place: the env keeps its generator object) to a spawned child of its seed
    sequence, a stream independent of the one its copy draws the episodes from."""
    bit_generator = rng.bit_generator
    child = bit_generator.seed_seq.spawn(1)[0]
    bit_generator.state = type(bit_generator)(child).state
