"""The peg-in-hole task bound to a compiled model: the part moved to each episode's state, and the
rules that end an episode checked at every physics step (``envs.physics_loop``)."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import mujoco
import numpy as np

from envs import pair_broadphase, physics_loop
from envs.tasks.peg_in_hole import coulomb_compiled, coulomb_pass
from envs.tasks.peg_in_hole.config import NOMINAL_HALF_GAP, PEG_HALF_WIDTH, SIDES, TaskConfig
from envs.tasks.peg_in_hole.contact import CONTACT_SENSOR
from envs.tasks.peg_in_hole.episodes import Episode

_FAILURES = {
    physics_loop.FORCE: "force",
    physics_loop.SIDE_LOAD: "side_load",
    physics_loop.NORMAL_FORCE: "normal_force",
}


@dataclass
class PhysicsOutcome:
    """What the physics did during one control step."""

    peak_force: float = 0.0  # N, net contact force on the peg, max over the physics steps
    peak_lateral: float = 0.0  # N, its part across the hole's axis, max over the physics steps
    peak_normal: float = 0.0  # N, the contacts' summed normal force, max (v4; 0 in v3)
    success: bool = False
    failure: str | None = None  # "force", "side_load" or "normal_force"
    substeps: int = 0
    depth: float = 0.0  # m, of the tip below the top face along the hole's axis, at the end
    saturated_substeps: int = 0  # physics steps in which a joint torque sat at its limit


class PegInHoleTask:
    """Binds the task to a compiled model: moves the part per episode and checks the rules at every
    physics step."""

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData, config: TaskConfig):
        self.model, self.data, self.config = model, data, config
        name = mujoco.mj_name2id
        geom = mujoco.mjtObj.mjOBJ_GEOM
        self.hole_id = name(model, mujoco.mjtObj.mjOBJ_BODY, "hole")
        self.side_geoms = {
            side: [name(model, geom, f"{kind}_{side}") for kind in ("wall", "top", "edge")]
            for side in SIDES
        }
        # All sides' geoms at once: their ids, nominal positions and outward directions.
        self._side_ids = sum(self.side_geoms.values(), [])
        sensor = name(model, mujoco.mjtObj.mjOBJ_SENSOR, "peg_contact")
        tool = name(model, mujoco.mjtObj.mjOBJ_BODY, "peg")
        peg = name(model, geom, "peg")
        if min(self.hole_id, sensor, tool, peg, *self._side_ids) < 0:
            raise ValueError("the model lacks the peg-in-hole task's bodies, geoms or sensor")
        if model.geom_size[peg, 0] != PEG_HALF_WIDTH:
            raise ValueError(
                f"the robot's peg is {2e3 * model.geom_size[peg, 0]:g} mm wide; the task's is "
                f"{2e3 * PEG_HALF_WIDTH:g} mm"
            )
        self._nominal_side_pos = model.geom_pos[self._side_ids].copy()
        self._outwards = np.array(
            [[*SIDES[side], 0.0] for side, ids in self.side_geoms.items() for _ in ids]
        )
        adr = model.sensor_adr[sensor]
        self._contact = data.sensordata[adr : adr + 3]
        # v4: each contact's force, normal first (contact.add_friction's sensor); v3: none
        self._contacts = np.empty(0)
        if config.friction is not None:
            per_contact = name(model, mujoco.mjtObj.mjOBJ_SENSOR, CONTACT_SENSOR)
            if per_contact < 0 or model.npair == 0:
                raise ValueError("a frictional task needs contact.add_friction's pairs and sensor")
            adr, dim = model.sensor_adr[per_contact], model.sensor_dim[per_contact]
            self._contacts = data.sensordata[adr : adr + dim]
        self._addresses = physics_loop.addresses(model, data)
        self._pairs = physics_loop.pair_arrays(model, data)  # v4's pairs' broad phase
        self._every_pair = physics_loop.pair_arrays(model, data, active=False)  # none
        self._advance = physics_loop.advance
        if config.coulomb_stop and coulomb_compiled.usable(model, data):
            self._advance = coulomb_compiled.advance  # the physics step with coulomb_pass
        elif config.coulomb_stop:  # the same step in plain Python
            self.step_in_python(coulomb_pass.coulomb_step)
        self._frame = physics_loop.hole_frame(np.zeros(3), np.eye(3))
        self._limits = physics_loop.end_limits(
            config.force_limit,
            config.lateral_force_limit,
            config.success_depth,
            PEG_HALF_WIDTH,
            config.normal_force_limit,
        )
        self.friction_coefficient = 0.0
        self._hole_pos = data.xpos[self.hole_id]
        self._hole_mat = data.xmat[self.hole_id]

    def apply(self, episode: Episode) -> None:
        """Move the part to the episode's state (before ``mj_forward``)."""
        model = self.model
        model.body_pos[self.hole_id] = episode.hole_position
        quat = np.zeros(4)
        mujoco.mju_euler2Quat(quat, np.array([*episode.hole_tilt, 0.0]), "xyz")
        model.body_quat[self.hole_id] = quat
        rotation = np.zeros(9)
        mujoco.mju_quat2Mat(rotation, quat)
        self._frame = physics_loop.hole_frame(episode.hole_position, rotation)
        shift = PEG_HALF_WIDTH + episode.clearance - NOMINAL_HALF_GAP
        model.geom_pos[self._side_ids] = self._nominal_side_pos + shift * self._outwards
        self.friction_coefficient = episode.friction_coefficient
        if model.npair:
            model.pair_friction[:, :2] = episode.friction_coefficient

    def advance(
        self,
        nstep: int,
        tip: np.ndarray,
        torque: np.ndarray,
        torque_limit: np.ndarray,
        ctrl: np.ndarray,
        ctrl_step: np.ndarray,
    ) -> PhysicsOutcome:
        """Run ``nstep`` physics steps, checking the episode's end after each (the force limits on
        the contact force MuJoCo computed in that step, and the depth); stop at the first end.
        ``torque`` (a view of the robot's actuator joint torques) and ``torque_limit``: the steps
        in which a torque sat at its limit are counted. ``ctrl`` (a view of the impedance
        actuators' controls) moves by ``ctrl_step`` after each step (empty: held)."""
        substeps, end, peak_sq, side_sq, peak_normal, depth, saturated = self._advance(
            *self._addresses,
            nstep,
            self._contact,
            self._contacts,
            tip,
            self._frame,
            self._limits,
            torque,
            torque_limit,
            ctrl,
            ctrl_step,
            self._pairs if pair_broadphase.usable(self.model) else self._every_pair,
        )
        return PhysicsOutcome(
            peak_force=math.sqrt(peak_sq),
            peak_lateral=math.sqrt(max(side_sq, 0.0)),
            peak_normal=peak_normal,
            success=end == physics_loop.SUCCESS,
            failure=_FAILURES.get(end),
            substeps=substeps,
            depth=max(depth, 0.0),
            saturated_substeps=saturated,
        )

    def step_in_python(self, step: Callable[[mujoco.MjModel, mujoco.MjData], None]) -> None:
        """Take each physics step with ``step`` (``mujoco.mj_step``, ``coulomb_pass.coulomb_step``
        or a wrapper that watches it) in the loop as plain Python (``physics_loop.plain_loop``,
        with no broad phase): the episode's checks and outputs are the compiled loop's."""
        self._advance = physics_loop.plain_loop(step)
        self._addresses, self._pairs = (self.model, self.data), self._every_pair

    def contact_load(self) -> tuple[float, float]:
        """The contacts' summed normal force (N) and the friction they use, ``sum |f_t| / (mu sum
        f_n)`` (0 to 1; 1: sliding), at the last physics step (v4; ``(0, 0)`` without friction)."""
        forces = self._contacts.reshape(-1, 3)
        normal = float(forces[:, 0].sum())
        if normal <= 0.0 or self.friction_coefficient <= 0.0:
            return normal, 0.0
        friction = float(np.hypot(forces[:, 1], forces[:, 2]).sum())
        return normal, friction / (self.friction_coefficient * normal)

    def hole_frame_offset(self, tip: np.ndarray) -> np.ndarray:
        """The tip in the hole's frame (m)."""
        return (tip - self._hole_pos) @ self._hole_mat.reshape(3, 3)

    def depth(self, tip: np.ndarray) -> float:
        """Depth of the tip below the hole's top face along its axis (m, >= 0)."""
        return max(-float(self.hole_frame_offset(tip)[2]), 0.0)

    # -- read-only views of what the compiled loop is given, for tests that run it themselves ----
    @property
    def loop_addresses(self) -> tuple:
        """The model and data as ``physics_loop.advance`` addresses them, for tests to run it."""
        return self._addresses

    @property
    def loop_pairs(self) -> tuple:
        """The explicit pairs' broad phase as ``physics_loop.advance`` takes it, for tests."""
        return self._pairs

    @property
    def contact_force(self) -> np.ndarray:
        """The peg's net contact force sensor (N, a live view of ``data.sensordata``), for tests."""
        return self._contact

    @property
    def contact_forces(self) -> np.ndarray:
        """v4: each contact's force in its frame, normal first (3 per contact, a live view of
        ``data.sensordata``; empty in v3), for tests."""
        return self._contacts

    @property
    def hole_frame(self) -> np.ndarray:
        """The packed hole pose (``physics_loop.hole_frame``), for tests to run the loop."""
        return self._frame

    @property
    def end_limits(self) -> np.ndarray:
        """The packed end limits (``physics_loop.end_limits``), for tests to run the loop."""
        return self._limits
