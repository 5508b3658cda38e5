"""A stalled insertion (``PegInHole-v4``): the controller pushes, the part's friction holds, and
the peg makes no depth. Jamming (Whitney 1982: the contact forces inside their friction cones, so
a push only loads them) and a peg held on the entry's edge both look so; a real cell would stop
and retry, so it ends the episode as a failure of its own (``"stall"``) rather than as a time-out
that the force limits never see."""

from __future__ import annotations

import math
from collections import deque

from envs.tasks.peg_in_hole.config import TaskConfig

STALL_LAG = 1e-3  # m: the reference at least this much deeper than the tip (the push)
STALL_NORMAL = 1.0  # N: the contacts' summed normal force at least this (held by the part)
STALL_FRICTION_USE = 0.8  # friction at least this share of mu N (friction is what holds it)


class StallCheck:
    """Checked once a control step: stalled when, over ``stall_seconds`` of consecutive control
    steps that each push against the part's friction (``pushing``), the depth grew by less than
    ``stall_progress``."""

    def __init__(self, config: TaskConfig, control_dt: float):
        if config.stall_seconds is None:
            raise ValueError("TaskConfig.stall_seconds is None: no stall to check")
        self.window = max(1, math.ceil(config.stall_seconds / control_dt - 1e-9))
        self.progress = config.stall_progress
        self._depths: deque[float] = deque(maxlen=self.window + 1)

    def reset(self) -> None:
        self._depths.clear()

    @staticmethod
    def pushing(lag: float, normal: float, friction_use: float) -> bool:
        """Whether a control step ends pushing against the part's friction: the reference
        ``lag`` (m) deeper than the tip, the summed normal force ``normal`` (N) and the friction
        used, as a share of ``mu N``."""
        return lag > STALL_LAG and normal > STALL_NORMAL and friction_use > STALL_FRICTION_USE

    def update(self, depth: float, pushing: bool) -> bool:
        """Record a control step's end (the tip's ``depth``, m, and ``pushing``); whether the
        insertion has stalled."""
        if not pushing:
            self._depths.clear()
            return False
        self._depths.append(depth)
        full = len(self._depths) == self._depths.maxlen
        return full and self._depths[-1] - self._depths[0] < self.progress
