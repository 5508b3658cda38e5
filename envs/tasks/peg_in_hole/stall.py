"""A stalled insertion (``PegInHole-v4``): the controller pushes, the part's friction holds the peg
still, and it makes no depth. Jamming (Whitney 1982: the contact forces inside their friction
cones, so a push only loads them) and a peg held on the entry's edge both look so; a real cell
would stop and retry, so it ends the episode as a failure of its own (``"stall"``) rather than as a
time-out that the force limits never see. A peg that slides (dragged across the top face by the
cable, say) uses all its friction too, but it moves: it is not stalled."""

from __future__ import annotations

import math
from collections import deque

from envs.tasks.peg_in_hole.config import TaskConfig

STALL_LAG = 1e-3  # m: the reference at least this much deeper than the tip (the push)
STALL_NORMAL = 1.0  # N: the contacts' summed normal force at least this (held by the part)
STALL_FRICTION_USE = 0.8  # friction at least this share of mu N (friction is what holds it)
STALL_SPEED = 5e-3  # m/s: the tip slower than this (held; the wrist's rocking stays below it)


class StallCheck:
    """Checked once a control step: stalled when the last ``stall_seconds`` of control steps each
    ended pushing against the part's friction with the peg held (``pushing``) and the depth grew by
    less than ``stall_progress`` over them."""

    def __init__(self, config: TaskConfig, control_dt: float):
        if config.stall_seconds is None:
            raise ValueError("TaskConfig.stall_seconds is None: no stall to check")
        self.window = max(1, math.ceil(config.stall_seconds / control_dt - 1e-9))  # control steps
        self.progress = config.stall_progress
        self._depths: deque[float] = deque(maxlen=self.window + 1)  # at the window's step ends
        self._pushing = 0  # consecutive control steps that ended pushing

    def reset(self, depth: float = 0.0) -> None:
        """A new episode, its tip at ``depth`` (m)."""
        self._depths.clear()
        self._depths.append(depth)
        self._pushing = 0

    @staticmethod
    def held(normal: float, friction_use: float) -> bool:
        """Whether the part's friction holds the peg: the summed normal force ``normal`` (N) and
        the friction used as a share of ``mu N``, both over their bounds."""
        return normal > STALL_NORMAL and friction_use > STALL_FRICTION_USE

    @staticmethod
    def pushing(lag: float, normal: float, friction_use: float, speed: float) -> bool:
        """Whether a control step ends pushing against the part's friction with the peg held: the
        reference ``lag`` (m) deeper than the tip, the summed normal force ``normal`` (N), the
        friction used as a share of ``mu N`` and the tip's ``speed`` (m/s)."""
        return StallCheck.held(normal, friction_use) and lag > STALL_LAG and speed < STALL_SPEED

    def update(self, depth: float, pushing: bool) -> bool:
        """Record a control step's end (the tip's ``depth``, m, and ``pushing``); whether the
        insertion has stalled: ``window`` consecutive pushing steps, and less than ``progress`` of
        depth from the end of the step before them to now."""
        self._depths.append(depth)
        self._pushing = self._pushing + 1 if pushing else 0
        full = self._pushing >= self.window and len(self._depths) == self._depths.maxlen
        return full and self._depths[-1] - self._depths[0] < self.progress
