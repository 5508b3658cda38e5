"""Peg-in-hole MuJoCo environments with a human arm stiffness prior.

``import envs`` registers ``PegInHole-v3`` (``mode=`` selects the action mode, ``residual`` by
default; ``robot=`` the robot) and one id per mode for tools that take only an id. The env owns its
time limit (``TaskConfig.episode_seconds``), so the ids add no ``TimeLimit`` wrapper.
"""

from envs.rendering import choose_gl_backend

choose_gl_backend()  # before anything imports mujoco: EGL when there is no display

from gymnasium.envs.registration import register, registry  # noqa: E402

from envs.modes import MODES  # noqa: E402
from envs.tasks.peg_in_hole import PegInHoleEnv, TaskConfig  # noqa: E402

ENV_IDS = {
    "PegInHole-v3": {},
    **{f"PegInHole{name.title()}-v3": {"mode": name} for name in MODES},  # PegInHoleResidual-v3 ..
    "PegInHoleArm-v3": {"robot": "arm"},
}
DEFAULT_ID = "PegInHole-v3"

for _env_id, _kwargs in ENV_IDS.items():
    if _env_id not in registry:
        register(id=_env_id, entry_point="envs.tasks.peg_in_hole.env:PegInHoleEnv", kwargs=_kwargs)

__all__ = ["DEFAULT_ID", "ENV_IDS", "PegInHoleEnv", "TaskConfig"]
