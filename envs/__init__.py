"""Peg-in-hole MuJoCo environments with a human arm stiffness prior.

``import envs`` registers ``PegInHole-v0`` (``mode=`` selects the action mode, ``residual`` by
default) and one id per mode for tools that take only an id.
"""

from gymnasium.envs.registration import register, registry

from envs.peg_in_hole import PegInHoleEnv
from envs.task import TaskConfig

MAX_EPISODE_STEPS = 50  # 2.5 s at 20 Hz: TaskConfig.episode_seconds / (frame_skip * 2 ms)

ENV_IDS = {
    "PegInHole-v0": {},
    "PegInHoleResidual-v0": {"mode": "residual"},
    "PegInHolePrior-v0": {"mode": "prior"},
    "PegInHoleScratch-v0": {"mode": "scratch"},
    "PegInHoleDiagonal-v0": {"mode": "diagonal"},
}

for _env_id, _kwargs in ENV_IDS.items():
    if _env_id not in registry:
        register(
            id=_env_id,
            entry_point="envs.peg_in_hole:PegInHoleEnv",
            kwargs=_kwargs,
            max_episode_steps=MAX_EPISODE_STEPS,
        )

__all__ = ["ENV_IDS", "MAX_EPISODE_STEPS", "PegInHoleEnv", "TaskConfig"]
