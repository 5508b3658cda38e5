"""The floating peg: the robot's effective mass at the tool tip on three sprung-free slides, with
Coulomb joint friction and a sprung wrist (``envs/assets/robots/floating_peg.xml``)."""

from __future__ import annotations

import mujoco
import numpy as np

from envs.robots.base import Robot


class FloatingPeg(Robot):
    name = "floating_peg"

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData):
        super().__init__(model, data)
        self.handle_id = self._id(mujoco.mjtObj.mjOBJ_BODY, "handle")
        joints = [self._id(mujoco.mjtObj.mjOBJ_JOINT, name) for name in ("x", "y", "z")]
        wrist = [self._id(mujoco.mjtObj.mjOBJ_JOINT, name) for name in ("rx", "ry", "rz")]
        self.slide_dofs = [int(model.jnt_dofadr[j]) for j in joints]
        self.wrist_qpos = [int(model.jnt_qposadr[j]) for j in wrist]
        if self.slide_dofs != [0, 1, 2] or self.wrist_qpos != [3, 4, 5]:
            raise ValueError("floating_peg expects joints x y z rx ry rz first in the model")
        self.constant_mass = float(model.body_subtreemass[self.handle_id])
        self._inverse_inertia = np.eye(3) / self.constant_mass
        self._qvel = data.qvel[:3]
        self._wrist = data.qpos[3:6]

    def tip_velocity(self) -> np.ndarray:
        return self._qvel

    def tool_rotation(self) -> np.ndarray:
        return self._wrist

    def place(self, tip_position, rng):
        qpos = np.zeros(self.model.nq)
        qpos[:3] = tip_position - self.model.body_pos[self.handle_id]
        return qpos, np.zeros(self.model.nv)

    def set_joint_friction(self, friction: float) -> None:
        self.model.dof_frictionloss[self.slide_dofs] = friction

    def inverse_inertia(self) -> np.ndarray:
        return self._inverse_inertia
