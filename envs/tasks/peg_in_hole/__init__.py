"""The peg-in-hole task: what is randomised per episode, the demonstration made on it, and the
rules that end an episode (``envs/assets/tasks/peg_in_hole.xml``).

Per episode, from ``reset(seed=...)``:

* the part: its height (when contact comes), the registration error between the fixture the
  demonstration was made on and this one (a lateral offset of the hole and a small tilt that no
  one knows), the clearance;
* a cable that pulls the peg sideways with a constant force (magnitude and direction per episode),
  felt by the operator and by the wrist sensor: it must be held against until the part takes it;
* the robot's joint friction (what resists the push once the peg is in: in v3 the part is
  frictionless); in v4 the part's friction coefficient (``contact.py``);
* the operator (``human_prior.strategy``): a person, their style, and their demonstration on this
  very part: the reference path, ``K_hat(t)`` (the arm model from their posture and EMG) and
  ``K_star(t)`` (their true stiffness). Human stiffness reaches the robot multiplied by
  ``stiffness_gain`` (teleimpedance usually scales it).

The physics decides the outcome, at every physics step and identically in every action mode:
success when the peg tip is ``success_depth`` inside the hole; failure when the net contact force
on the peg exceeds ``force_limit`` or its side load (the part across the hole's axis) exceeds
``lateral_force_limit``; in v4 also when the contacts' summed normal force exceeds
``normal_force_limit`` or the insertion stalls (``stall.py``).

The task's files: ``config.py`` (``TaskConfig``, the geometry read from the MJCF, the versions),
``contact.py`` (v4's frictional contact pairs), ``stall.py`` (v4's stall), ``episodes.py``
(what is drawn per episode), ``task.py`` (``PegInHoleTask``: the task bound to a compiled model,
the rules checked at every physics step) and ``env.py`` (``PegInHoleEnv``, the task's env on the
generic ``envs.impedance_env.ImpedanceEnv``).
"""

from envs.tasks.peg_in_hole.config import TaskConfig
from envs.tasks.peg_in_hole.env import PegInHoleEnv
from envs.tasks.peg_in_hole.episodes import Episode, sample_episode, sample_episodes
from envs.tasks.peg_in_hole.task import PegInHoleTask, PhysicsOutcome

__all__ = [
    "Episode",
    "PegInHoleEnv",
    "PegInHoleTask",
    "PhysicsOutcome",
    "TaskConfig",
    "sample_episode",
    "sample_episodes",
]
