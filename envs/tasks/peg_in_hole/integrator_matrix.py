"""The matrix MuJoCo's integrator finds the step's acceleration with, so that a contact pass after
the solver (``coulomb_pass``) can predict the velocity the step will make: implicit and
implicitfast solve with ``M - h D``, ``D`` the velocity derivative of the actuators' and the joints'
damping forces, Euler with ``M + h diag(dof_damping)`` (its implicit joint damping)."""

from __future__ import annotations

import mujoco
import numpy as np

try:
    import numba
except ImportError:  # optional: the same kernel then runs as plain Python
    numba = None

IMPLICIT_INTEGRATORS = (
    mujoco.mjtIntegrator.mjINT_IMPLICIT,
    mujoco.mjtIntegrator.mjINT_IMPLICITFAST,
)
IMPLICIT, EULER, EULER_UNDAMPED = 0, 1, 2  # integrator_kind
_AFFINE = int(mujoco.mjtBias.mjBIAS_AFFINE)


def integrator_matrix(
    full_mass, moment, rownnz, rowadr, colind, biastype, biasprm, dof_damping, kind, timestep
):
    """The matrix the integrator finds the step's acceleration with (``step_matrix``), from
    ``M`` (``mj_fullM``), the actuators' sparse moment arms and the model's damping; ``kind``:
    ``IMPLICIT``, ``EULER`` or ``EULER_UNDAMPED`` (``integrator_kind``)."""
    nv = full_mass.shape[0]
    if kind == EULER_UNDAMPED:
        return full_mass.copy()
    damping = np.zeros((nv, nv))
    for i in range(nv):
        damping[i, i] = -dof_damping[i]
    if kind == IMPLICIT:
        nu = biastype.shape[0]
        dense, gain = np.zeros((nu, nv)), np.zeros(nu)
        for a in range(nu):
            for k in range(rownnz[a]):
                dense[a, colind[rowadr[a] + k]] = moment[rowadr[a] + k]
            if biastype[a] == _AFFINE:
                gain[a] = biasprm[a, 2]
        damping += (dense.T * gain) @ dense
    return full_mass - timestep * damping


if numba is not None:
    integrator_matrix = numba.njit(cache=True)(integrator_matrix)


def integrator_kind(model: mujoco.MjModel) -> int:
    """How the model's integrator damps (``integrator_matrix``'s ``kind``); ``ValueError`` for
    one the pass cannot predict (RK4, actuators other than fixed-gain affine ones, tendons)."""
    integrator = model.opt.integrator
    if integrator == mujoco.mjtIntegrator.mjINT_RK4:
        # RK4 collides and solves at its inner stages, which the pass would not see
        raise ValueError("coulomb_step integrates with Euler, implicit or implicitfast, not RK4")
    if integrator in IMPLICIT_INTEGRATORS:
        plain = (
            (model.actuator_gaintype == mujoco.mjtGain.mjGAIN_FIXED)
            & (model.actuator_biastype != mujoco.mjtBias.mjBIAS_MUSCLE)
            & (model.actuator_dyntype == mujoco.mjtDyn.mjDYN_NONE)
        )
        if not plain.all() or model.ntendon:
            raise ValueError(
                "coulomb_pass's step matrix takes fixed-gain, affine-bias actuators without "
                "dynamics and no tendons"
            )
        return IMPLICIT
    if model.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_EULERDAMP:
        return EULER_UNDAMPED
    return EULER


def step_matrix(model: mujoco.MjModel, data: mujoco.MjData) -> np.ndarray:
    """The matrix the integrator finds the step's acceleration with, ``(nv, nv)``: implicit and
    implicitfast solve with ``M - h D``, ``D`` the velocity derivative of the actuators' and the
    joints' damping forces (MuJoCo's ``qDeriv`` for these models: affine actuators, joint damping;
    tested against it), Euler with ``M + h diag(dof_damping)`` (its implicit joint damping). The
    pass has to predict the step's velocity as the integrator will make it: with ``M`` alone, the
    impedance's damping (its ``kv`` of 50-360 N s/m) would leave contacts the pass stopped
    creeping by up to mm/s."""
    full_mass = np.empty((model.nv, model.nv))
    mujoco.mj_fullM(model, data, full_mass)
    return integrator_matrix(
        full_mass,
        data.actuator_moment,
        data.moment_rownnz,
        data.moment_rowadr,
        data.moment_colind,
        model.actuator_biastype,
        model.actuator_biasprm,
        model.dof_damping,
        integrator_kind(model),
        model.opt.timestep,
    )
