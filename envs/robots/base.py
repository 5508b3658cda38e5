"""What a task and the impedance controller need from a robot.

A robot is an MJCF file in ``envs/assets/robots/`` that provides a tool body ``peg``, the sites
``tcp`` (tool tip) and ``ft`` (wrist force/torque sensor, sensors ``ft_force`` and ``ft_torque``),
the three impedance actuators ``k1 k2 k3`` (site transmission to the world site ``ref``), and
this Python class: ids looked up once, the robot part of the observation, the
initial state, and the inverse operational-space inertia for the damping.
"""

from __future__ import annotations

import mujoco
import numpy as np


class Robot:
    name: str = ""
    constant_mass: float | None = None  # kg when the effective mass is constant and isotropic
    # Whether the controller adds the inertia feedforward Lambda(q) xddot_ref (operational-space
    # control, Khatib 1987): for a robot whose inertia is not the floating peg's.
    compensates_inertia: bool = False
    # Whether the controller moves the reference within the control step (at the physics rate, as
    # a real 1 kHz torque controller does) instead of holding it.
    interpolates_reference: bool = False
    camera: str = "side"  # the camera rgb_array renders from
    # Teleimpedance gain: robot stiffness = gain x human stiffness, per robot as in real
    # set-ups (the operator's stiffness is scaled to the robot that replays it); calibrated on
    # the calibration episodes (README, "The stiffness map"); TaskConfig.stiffness_gain overrides.
    stiffness_gain: float = 1.9
    # The joint torques the actuators apply (a view of qfrc_actuator) and their limits; empty for
    # a robot without torque limits.
    actuator_torque: np.ndarray = np.zeros(0)
    torque_limit: np.ndarray = np.zeros(0)

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData):
        self.model, self.data = model, data
        self.tcp_id = self._id(mujoco.mjtObj.mjOBJ_SITE, "tcp")
        self.tool_id = self._id(mujoco.mjtObj.mjOBJ_BODY, "peg")
        self.tip = data.site_xpos[self.tcp_id]  # a view: always the current tip position
        ft_force = self._id(mujoco.mjtObj.mjOBJ_SENSOR, "ft_force")
        ft_torque = self._id(mujoco.mjtObj.mjOBJ_SENSOR, "ft_torque")
        force_adr, torque_adr = model.sensor_adr[ft_force], model.sensor_adr[ft_torque]
        if torque_adr != force_adr + 3:
            raise ValueError("the robot's ft_torque sensor must follow ft_force")
        self._wrench = data.sensordata[force_adr : force_adr + 6]

    def _id(self, kind: mujoco.mjtObj, name: str) -> int:
        index = mujoco.mj_name2id(self.model, kind, name)
        if index < 0:
            raise ValueError(
                f"robot {self.name!r}: the model has no {kind.name[6:].lower()} {name!r}"
            )
        return index

    def wrench(self) -> np.ndarray:
        """Wrist force/torque sensor reading (N, N m), untared."""
        return self._wrench

    def tip_velocity(self) -> np.ndarray:
        raise NotImplementedError

    def tool_rotation(self) -> np.ndarray:
        """Rotation vector of the tool from its nominal (upright) orientation, rad."""
        raise NotImplementedError

    def place(
        self, tip_position: np.ndarray, rng: np.random.Generator
    ) -> tuple[np.ndarray, np.ndarray]:
        """``(qpos, qvel)`` at rest with the tool tip at ``tip_position`` (task frame)."""
        raise NotImplementedError

    def set_joint_friction(self, friction: float) -> None:
        """Coulomb friction of the robot's joints (N or N m)."""
        raise NotImplementedError

    def inverse_inertia(self) -> np.ndarray:
        """``Lambda^-1 = J M^-1 J^T`` at the tool tip, translational (3, 3), 1/kg."""
        raise NotImplementedError

    def joint_speed_ratio(self) -> float:
        """The fastest joint's speed as a fraction of its limit (0 for a robot without joint
        speed limits). MuJoCo has no joint velocity limit: the env reports it instead."""
        return 0.0

    def before_physics(self) -> None:
        """Called once per control step, after the impedance is set, before the physics steps
        (the arm's null-space posture torque)."""
