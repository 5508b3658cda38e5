"""A stream of a task's episodes from the env's generator, drawn several at a time yet exactly as
one draw per reset would give them (the episodes and the generator's state after each)."""

from __future__ import annotations

import numpy as np

from envs.tasks.peg_in_hole import Episode, TaskConfig, sample_episodes

EPISODES_PER_DRAW = 16  # episodes drawn (and demonstrated) at a time


class EpisodeStream:
    """The next episode from a generator, as one draw per reset would give it. Episodes are drawn
    ``EPISODES_PER_DRAW`` at a time (their demonstrations computed together, about a third of the
    cost each), and after each one the generator is set back to where a single draw would have
    left it; the ones drawn ahead are used only while the generator is the same object in that
    state (anything else: a new generator from ``reset(seed=...)``, a draw or a state restored in
    between, discards them). A new generator gets one episode first (evaluation reseeds every
    episode), then batches."""

    def __init__(self, config: TaskConfig, dt: float, n_steps: int):
        self.config, self.dt, self.n_steps = config, dt, n_steps
        self._ahead: list[tuple[Episode, dict]] = []  # drawn ahead, the next one last
        self._from: np.random.Generator | None = None  # the generator they came from
        self._state: dict | None = None  # its state after the last one handed out

    def next(self, rng: np.random.Generator) -> Episode:
        if not (self._ahead and rng is self._from and rng.bit_generator.state == self._state):
            states: list = []
            count = EPISODES_PER_DRAW if rng is self._from else 1
            episodes = sample_episodes(
                rng, self.config, self.dt, self.n_steps, count, generator_states=states
            )
            self._ahead = list(zip(episodes, states, strict=True))[::-1]
            self._from = rng
        episode, self._state = self._ahead.pop()
        rng.bit_generator.state = self._state
        return episode
