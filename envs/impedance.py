"""The Cartesian impedance controller, evaluated by MuJoCo at every physics step.

``F = K (x_ref - x) + D (xdot_ref - xdot)`` with ``K = V diag(lambda) V^T`` and ``D`` sharing
``K``'s eigenvectors: three ``general`` actuators with site transmission act along the principal
axes ``v_i`` (their gear), with fixed gain ``lambda_i`` and affine bias ``(0, -lambda_i, -c_i)``, so
that MuJoCo computes ``f_i = lambda_i (ctrl_i - v_i . x) - c_i v_i . xdot`` natively; with
``ctrl_i = v_i . x_ref + (c_i / lambda_i) v_i . xdot_ref`` that is exactly the law above. Site
transmission maps the force through the site Jacobian (``tau = J^T F``), so the same controller
drives a floating peg or an arm.

Damping is critical along each principal axis for the effective mass there,
``m_i = 1 / (v_i^T Lambda^-1 v_i)`` with ``Lambda^-1 = J M^-1 J^T`` the inverse operational-space
inertia that the robot provides (constant for the floating peg):
``c_i = 2 zeta sqrt(lambda_i m_i)``.
"""

from __future__ import annotations

from collections.abc import Callable

import mujoco
import numpy as np

from envs import kernels

_NO_FEEDFORWARD = np.zeros(0)


class CartesianImpedance:
    """Writes a stiffness into the three impedance actuators once per control step."""

    def __init__(
        self,
        model: mujoco.MjModel,
        data: mujoco.MjData,
        inverse_inertia: Callable[[], np.ndarray],
        damping_ratio: float = 1.0,
        actuators: tuple[str, str, str] = ("k1", "k2", "k3"),
        compensates_inertia: bool = False,
        interpolates_reference: bool = False,
    ):
        if not (np.isfinite(damping_ratio) and damping_ratio > 0):
            raise ValueError(f"damping_ratio must be positive, got {damping_ratio}")
        ids = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, name) for name in actuators]
        if min(ids) < 0 or ids != list(range(ids[0], ids[0] + 3)):
            raise ValueError(f"the model needs three consecutive actuators named {actuators}")
        rows = slice(ids[0], ids[0] + 3)
        self._gear = model.actuator_gear[rows]
        self._gain = model.actuator_gainprm[rows]
        self._bias = model.actuator_biasprm[rows]
        self.ctrl = data.ctrl[rows]  # a view: the physics loop moves it within the control step
        self.inverse_inertia = inverse_inertia
        self.damping_ratio = float(damping_ratio)
        self.compensates_inertia = compensates_inertia
        self.physics_timestep = model.opt.timestep
        # What the physics loop adds to the controls after each physics step: the reference
        # moving at its velocity within the control step (empty: held, a zero-order hold).
        self.ctrl_step = np.zeros(3 if interpolates_reference else 0)
        self.eigenvalues = np.ones(3)
        self.axes = np.eye(3)
        self.damping = np.zeros(3)

    def apply(
        self,
        eigenvalues: np.ndarray,
        axes: np.ndarray,
        reference: np.ndarray,
        reference_velocity: np.ndarray,
        reference_acceleration: np.ndarray | None = None,
    ) -> None:
        """Command ``K = axes diag(eigenvalues) axes^T`` around the reference (task frame, SI).
        With ``compensates_inertia``, the feedforward force ``Lambda(q) xddot_ref`` enters as an
        offset of the actuators' control (held over the control step), so that a heavy arm's tip
        follows the reference instead of lagging behind it and meeting the part late and fast."""
        feedforward = (
            reference_acceleration
            if self.compensates_inertia and reference_acceleration is not None
            else _NO_FEEDFORWARD
        )
        kernels.write_impedance(
            eigenvalues,
            axes,
            self.inverse_inertia(),
            self.damping_ratio,
            reference,
            reference_velocity,
            feedforward,
            self.physics_timestep,
            self._gear,
            self._gain,
            self._bias,
            self.ctrl,
            self.ctrl_step,
            self.damping,
        )
        self.eigenvalues, self.axes = eigenvalues, axes

    def stiffness(self) -> np.ndarray:
        """The stiffness in use, N/m."""
        return kernels.compose(self.eigenvalues, self.axes)

    def damping_matrix(self) -> np.ndarray:
        return (self.axes * self.damping) @ self.axes.T
