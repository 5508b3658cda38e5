"""The 7-DoF arm (``envs/assets/robots/arm.xml``: the Panda's kinematics and inertias) under the
same Cartesian impedance as the floating peg.

On an arm the same stiffness meets a configuration-dependent inertia, torque limits and a null
space. The impedance actuators' site transmission maps their Cartesian force through ``J^T``; the
damping is critical for the operational-space inertia ``Lambda(q) = (J M^-1 J^T)^-1`` along each
principal axis (``inverse_inertia``); a null-space posture term pulls the joints towards a
comfortable posture without touching the tip (``before_physics``); gravity is compensated through
the actuators, and MuJoCo clamps each joint's total actuator torque at its limit (the physics
loop counts the steps in which it did: ``info["torque_saturated"]``).
"""

from __future__ import annotations

import mujoco
import numpy as np

from envs import kernels
from envs.robots.base import Robot

JOINTS = tuple(f"joint{i}" for i in range(1, 8))
POSTURE = np.array([0.0, 0.2, 0.0, -2.0, 0.0, 2.2, 0.785])  # rad, peg down above the hole
VELOCITY_LIMIT = np.array([2.175, 2.175, 2.175, 2.175, 2.61, 2.61, 2.61])  # rad/s, datasheet
NULL_STIFFNESS = 5.0  # N m/rad, posture spring in the null space
NULL_DAMPING = 1.0  # N m s/rad


def rotation_vector(R: np.ndarray) -> np.ndarray:
    """The rotation vector of a rotation matrix (its axis times its angle)."""
    quat = np.empty(4)
    mujoco.mju_mat2Quat(quat, np.ascontiguousarray(R).ravel())
    vector = np.empty(3)
    mujoco.mju_quat2Vel(vector, quat, 1.0)
    return vector


class Arm(Robot):
    name = "arm"
    constant_mass = None
    compensates_inertia = True
    interpolates_reference = True
    camera = "overview"
    stiffness_gain = 2.6

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData):
        super().__init__(model, data)
        ids = [self._id(mujoco.mjtObj.mjOBJ_JOINT, name) for name in JOINTS]
        self.qpos_adr = np.array([model.jnt_qposadr[j] for j in ids])
        self.dof_adr = np.array([model.jnt_dofadr[j] for j in ids])
        if list(self.qpos_adr) != list(range(7)) or list(self.dof_adr) != list(range(7)):
            raise ValueError("arm expects joint1..joint7 first in the model")
        self.torque_limit = model.jnt_actfrcrange[ids, 1].copy()
        self.actuator_torque = data.qfrc_actuator[self.dof_adr[0] : self.dof_adr[-1] + 1]
        self._jacp = np.zeros((3, model.nv))
        self._jacr = np.zeros((3, model.nv))
        self._inverse_mass = np.zeros((model.nv, model.nv))
        self.control_id = self._id(mujoco.mjtObj.mjOBJ_SITE, "tcp_ctrl")
        floor = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "floor")
        if floor >= 0:  # visual only: the arm stands on the floor, the part on its stand
            base = self._id(mujoco.mjtObj.mjOBJ_BODY, "link0")
            model.geom_pos[floor, 2] = model.body_pos[base][2]
        self._tcp_xmat = data.site_xmat[self.tcp_id]
        self._null_torque = data.qfrc_applied[:7]  # a view: before_physics writes it

    # -- the robot's state ----------------------------------------------------------------------
    def jacobian(self, site: int | None = None) -> np.ndarray:
        """Translational Jacobian of the controlled point (or ``site``), (3, nv)."""
        site = self.control_id if site is None else site
        mujoco.mj_jacSite(self.model, self.data, self._jacp, self._jacr, site)
        return self._jacp

    def tip_velocity(self) -> np.ndarray:
        return self.jacobian(self.tcp_id) @ self.data.qvel

    def tool_rotation(self) -> np.ndarray:
        """The tool's rotation from pointing straight down (the tip frame = the world frame)."""
        return rotation_vector(self._tcp_xmat.reshape(3, 3))

    def joint_speed_ratio(self) -> float:
        return kernels.largest_ratio(self.data.qvel, VELOCITY_LIMIT)

    def inverse_inertia(self) -> np.ndarray:
        """``J M^-1 J^T`` at the tip, (3, 3) 1/kg."""
        J = self.jacobian()
        solved = np.empty_like(J)
        mujoco.mj_solveM(self.model, self.data, solved, J)  # M^-1 J^T, row by row
        return J @ solved.T

    # -- set-up and control ------------------------------------------------------------------------
    def place(self, tip_position, rng):
        """A configuration with the tip at ``tip_position`` and the peg straight down (damped
        least squares from the nominal posture)."""
        model, data = self.model, self.data
        qpos, qvel = data.qpos.copy(), data.qvel.copy()
        data.qpos[:] = 0.0
        data.qpos[:7] = POSTURE
        data.qvel[:] = 0.0
        for _ in range(100):
            mujoco.mj_kinematics(model, data)
            mujoco.mj_comPos(model, data)
            error = np.concatenate((tip_position - self.tip, -self.tool_rotation()))
            if np.linalg.norm(error) < 1e-9:
                break
            mujoco.mj_jacSite(model, data, self._jacp, self._jacr, self.tcp_id)
            J = np.vstack((self._jacp, self._jacr))[:, :7]
            step = J.T @ np.linalg.solve(J @ J.T + 1e-8 * np.eye(6), error)
            data.qpos[:7] += step
        placed = data.qpos.copy()
        data.qpos[:], data.qvel[:] = qpos, qvel
        return placed, np.zeros(model.nv)

    def set_joint_friction(self, friction: float) -> None:
        """The task's Coulomb friction (N at the tip) as joint friction: about 0.5 m of lever."""
        self.model.dof_frictionloss[self.dof_adr] = 0.5 * friction

    def before_physics(self) -> None:
        """The null-space posture torque, held over the control step:
        ``(I - J^T J^+T) (k (q0 - q) - d qdot)`` with the full (translation and rotation) tool
        Jacobian and its pseudo-inverse ``J^+ = J^T (J J^T)^-1``: the torque is orthogonal to every
        torque a tool wrench makes, so it moves the elbow, not the tool (translational or
        rotational impedance)."""
        data = self.data
        self.jacobian()
        kernels.null_space_torque(
            self._jacp,
            self._jacr,
            data.qpos,
            data.qvel,
            POSTURE,
            NULL_STIFFNESS,
            NULL_DAMPING,
            self._null_torque,
        )
