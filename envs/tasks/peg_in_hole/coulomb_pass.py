"""Coulomb's contact for ``v4``'s friction: each contact's rows re-solved after MuJoCo's solver,
the normal row as MuJoCo's soft constraint alone and the friction rows on the cone of that normal
force, so that a slip stops as Coulomb's friction stops it and a slide does not push the contact
open (``TaskConfig.coulomb_stop``; a diagnostic, off in ``v4``).

Why. MuJoCo's contact is a convex soft model, and it departs from Coulomb's friction twice:

- Below the cone its friction rows are a damper. MuJoCo's no-slip pass (``noslip_iterations``,
  which ``v4`` runs) solves them with the normal forces fixed and the regulariser removed, but
  against their reference ``aref = -B v`` (``mj_solNoSlip`` reads ``efc_b = J qacc_smooth -
  aref``), ``B`` the friction damping over ``d_max`` (5 / 0.5 = 10 1/s). So a slip decays as ``v
  (1 - B dt)^n`` and runs on ``v / B`` (docs/friction.md, "A slide let go").
- On the cone the convex problem couples the slip with the normal motion ("the only way to
  initiate slip is to generate some motion in the normal direction", MuJoCo's computation docs),
  so a sliding contact, more so one that speeds up, is pushed apart: it opens, re-impacts and
  overshoots its press in single steps.

What this does instead. Gauss-Seidel sweeps over the contacts (like MuJoCo's no-slip pass),
starting from the forces a contact ended the last step with where it was there (its warm start,
``contact_memory``), else from the solver's. A contact's normal row is solved as MuJoCo's own
frictionless soft constraint (its impedance, reference and regulariser ``efc_R``, with ``J M^-1
J'`` as the solver has it), at least 0; its two friction rows against the others' forces inside
the cone of that normal force, ``|f_t| <= mu f_n`` (an exact solve of the 2x2 problem on the
disk), against zero slip after the step, the step's velocity predicted as the integrator will make
it (``step_matrix``: ``M - h D`` for implicitfast). That is Signorini's condition with Coulomb's
friction, the non-convex contact of the projected Gauss-Seidel engines: a contact whose slip the
cone can stop sticks, one it cannot slides with ``mu f_n`` against its slip, and the friction no
longer pushes the normal. The sweeps end when no normal row departs from its soft constraint and
no contact from Coulomb's friction, after the step, by more than ``TOLERANCE``. Re-solving the
friction rows alone (this pass's first version) stopped a slip but kept the coupling: after the
slide's first 30 ms 13 of the rig's 18 slides overshot, against none with the normal rows
re-solved (7 of 18 from the start, on the entry's fillet; docs/friction.md, "Coulomb's contact").

The step is MuJoCo's own ``mj_step`` taken apart (its checks, ``mj_forward``, the pass,
``mj_sensorAcc``, MuJoCo's own warm start ``qacc_warmstart``, the integrator), bit for bit
``mj_step`` without the pass (tested). The task runs it compiled (``coulomb_compiled``: the same
kernels below, through MuJoCo's C API, warm-started from the last step's forces by
``contact_memory``; 1.2-1.3x ``v4``'s time, against 5.3-6.1x in Python); it is a diagnostic, off
in ``v4``."""

from __future__ import annotations

import math

import mujoco
import numpy as np

from envs.tasks.peg_in_hole import contact_memory
from envs.tasks.peg_in_hole.integrator_matrix import (
    IMPLICIT_INTEGRATORS,
    integrator_kind,
    step_matrix,
)

try:
    import numba
except ImportError:  # optional: the same sweeps then run as plain Python
    numba = None

SWEEPS = 10_000  # sweeps at most (the task's: medians 5-17, at most 1,918 in 400 episodes)
# m/s: the sweeps end when no contact departs from Coulomb's friction after the step by more
# (``_violation``; a fifth of the creep bound, 0.05 mm/s) and no normal row from its soft
# constraint (``_normal_departure``, over the step). Not a force's change: where a face's contact
# points outnumber what they constrain, the forces' split drifts while the slips have converged (the
# independent review: 50 sweeps stopped on that left contacts creeping at up to 0.26 mm/s). At the
# cap the pass keeps its last forces.
TOLERANCE = 1e-5


def _disk_solve(h00, h01, h11, g0, g1, radius):
    """``argmin 0.5 y'Hy + g'y`` over ``|y| <= radius``, H a 2x2 SPD matrix: the unconstrained
    minimum if inside, else the boundary's point where ``(H + lam I) y = -g`` (Newton on the
    secular equation ``1/radius - 1/|y(lam)|``, which is nearly linear in ``lam``)."""
    det = h00 * h11 - h01 * h01
    y0 = -(h11 * g0 - h01 * g1) / det
    y1 = -(h00 * g1 - h01 * g0) / det
    if y0 * y0 + y1 * y1 <= radius * radius:
        return y0, y1
    half_gap = math.sqrt(0.25 * (h00 - h11) ** 2 + h01 * h01)
    e0, e1 = 0.5 * (h00 + h11) - half_gap, 0.5 * (h00 + h11) + half_gap  # H's eigenvalues
    if abs(h01) > 1e-300:
        q0, q1 = h01, e0 - h00
    else:
        q0, q1 = (1.0, 0.0) if h00 <= h11 else (0.0, 1.0)
    norm = math.sqrt(q0 * q0 + q1 * q1)
    q0, q1 = q0 / norm, q1 / norm  # e0's eigenvector; e1's is (-q1, q0)
    c0, c1 = q0 * g0 + q1 * g1, -q1 * g0 + q0 * g1
    lam = 0.0
    for _ in range(60):
        d0, d1 = e0 + lam, e1 + lam
        size_sq = c0 * c0 / (d0 * d0) + c1 * c1 / (d1 * d1)
        size = math.sqrt(size_sq)
        phi = 1.0 / radius - 1.0 / size
        if abs(phi) * radius < 1e-13:
            break
        slope = -(c0 * c0 / d0**3 + c1 * c1 / d1**3) / (size * size_sq)
        lam = max(lam - phi / slope, 0.0)
    z0, z1 = -c0 / (e0 + lam), -c1 / (e1 + lam)
    return q0 * z0 - q1 * z1, q1 * z0 + q0 * z1


def _slip_rate(inertia, bias, force, row):
    """Row ``row``'s slip after the step over ``h``: ``bias + inertia @ force`` there."""
    rate = bias[row]
    for j in range(force.shape[0]):
        rate += inertia[row, j] * force[j]
    return rate


def _violation(inertia, bias, force, normal_rows, mu, timestep):
    """The largest departure from Coulomb's friction after the step (m/s): a contact inside its
    cone by its slip, one on it by its slip times ``(1 + cos)/2``, the angle between its friction
    and its slip in the cone's own units (0 where the friction opposes the slip)."""
    worst = 0.0
    for k in range(normal_rows.shape[0]):
        n = normal_rows[k]
        if force[n] <= 0.0:
            continue
        r0, r1 = n + 1, n + 2
        res0 = _slip_rate(inertia, bias, force, r0)
        res1 = _slip_rate(inertia, bias, force, r1)
        slip = timestep * math.sqrt(res0 * res0 + res1 * res1)
        m0, m1 = mu[k, 0], mu[k, 1]
        y0, y1 = force[r0] / m0, force[r1] / m1
        size = math.sqrt(y0 * y0 + y1 * y1)
        if size < force[n] * (1.0 - 1e-9):  # inside the cone: it should stick
            worst = max(worst, slip)
        elif slip > 0.0:
            g0, g1 = m0 * res0, m1 * res1
            cosine = (y0 * g0 + y1 * g1) / (size * math.sqrt(g0 * g0 + g1 * g1))
            worst = max(worst, slip * 0.5 * (1.0 + cosine))
    return worst


def _normal_residual(normal_inertia, normal_bias, regulariser, force, normal_rows, k):
    """Contact ``k``'s normal row's gradient in MuJoCo's soft problem (m/s^2):
    ``(A + R) f + J qacc_smooth - aref`` there, ``A`` with ``M`` as MuJoCo's solver has it."""
    n = normal_rows[k]
    gradient = normal_bias[k] + regulariser[n] * force[n]
    for j in range(force.shape[0]):
        gradient += normal_inertia[k, j] * force[j]
    return gradient


def _normal_departure(normal_inertia, normal_bias, regulariser, force, normal_rows, timestep):
    """The largest departure of a normal row from its soft constraint's solution, over one step
    (m/s): ``h`` times its gradient where it pushes, its negative part where it is open."""
    worst = 0.0
    for k in range(normal_rows.shape[0]):
        gradient = _normal_residual(normal_inertia, normal_bias, regulariser, force, normal_rows, k)
        if force[normal_rows[k]] > 0.0:
            worst = max(worst, timestep * abs(gradient))
        else:
            worst = max(worst, -timestep * gradient)
    return worst


def _sweeps(
    inertia,
    bias,
    normal_inertia,
    normal_bias,
    regulariser,
    force,
    normal_rows,
    mu,
    sweeps,
    tolerance,
    timestep,
):
    """Gauss-Seidel over the contacts: each one's normal row solved as MuJoCo's soft constraint
    (``_normal_residual``; its force at least 0), then its friction rows (``normal_rows + 1, +
    2``) on its cone's disk of that normal force, both against the others' current forces, until
    neither ``_violation`` nor ``_normal_departure`` is over ``tolerance``; ``force`` is updated
    in place. Returns the sweeps taken."""
    for sweep in range(1, sweeps + 1):
        for k in range(normal_rows.shape[0]):
            n = normal_rows[k]
            gradient = _normal_residual(
                normal_inertia, normal_bias, regulariser, force, normal_rows, k
            )
            force[n] = max(0.0, force[n] - gradient / (normal_inertia[k, n] + regulariser[n]))
            r0, r1 = n + 1, n + 2
            if force[n] <= 0.0:
                force[r0] = 0.0
                force[r1] = 0.0
                continue
            res0 = _slip_rate(inertia, bias, force, r0)
            res1 = _slip_rate(inertia, bias, force, r1)
            f0, f1 = force[r0], force[r1]
            g0 = res0 - inertia[r0, r0] * f0 - inertia[r0, r1] * f1
            g1 = res1 - inertia[r1, r0] * f0 - inertia[r1, r1] * f1
            m0, m1 = mu[k, 0], mu[k, 1]  # in the cone's own units, y = f / mu: |y| <= f_n
            y0, y1 = _disk_solve(
                m0 * inertia[r0, r0] * m0 + 1e-12,
                m0 * inertia[r0, r1] * m1,
                m1 * inertia[r1, r1] * m1 + 1e-12,
                m0 * g0,
                m1 * g1,
                force[n],
            )
            force[r0], force[r1] = m0 * y0, m1 * y1
        normal = _normal_departure(
            normal_inertia, normal_bias, regulariser, force, normal_rows, timestep
        )
        if (
            normal < tolerance
            and _violation(inertia, bias, force, normal_rows, mu, timestep) < tolerance
        ):
            return sweep
    return sweeps


def solve_rows(
    matrix,
    jacobian,
    inverse_mass_jt,
    qfrc_smooth,
    qacc_smooth,
    efc_vel,
    efc_aref,
    efc_R,
    force,
    normal_rows,
    mu,
    timestep,
):
    """The pass's problem posed and swept (``_sweeps``; ``force`` updated in place): the rows'
    slip after the step with the integrator's ``matrix``, the normal rows' soft problem with
    ``inverse_mass_jt`` (``M^-1 J'`` transposed, ``mj_solveM``) as MuJoCo's solver has it.
    Returns the sweeps taken."""
    nefc, nv = jacobian.shape
    rhs = np.empty((nv, nefc + 1))  # H^-1 [J' qfrc_smooth]: one factorisation for both
    rhs[:, :nefc] = jacobian.T
    rhs[:, nefc] = qfrc_smooth
    solved = np.linalg.solve(matrix, rhs)
    inertia = jacobian @ np.ascontiguousarray(solved[:, :nefc])  # J H^-1 J', without R
    # the rows' slip after the step, over h: J v / h + J H^-1 (qfrc_smooth + J' f)
    bias = jacobian @ np.ascontiguousarray(solved[:, nefc])
    count = normal_rows.shape[0]
    normal_jacobian = np.empty((count, nv))
    normal_bias = np.empty(count)
    for k in range(count):
        n = normal_rows[k]
        bias[n + 1] += efc_vel[n + 1] / timestep
        bias[n + 2] += efc_vel[n + 2] / timestep
        normal_jacobian[k] = jacobian[n]
    # the normal rows' soft problem as MuJoCo's solver poses it: J M^-1 J', J qacc_smooth - aref
    normal_inertia = normal_jacobian @ np.ascontiguousarray(inverse_mass_jt.T)
    smooth = normal_jacobian @ qacc_smooth
    for k in range(count):
        normal_bias[k] = smooth[k] - efc_aref[normal_rows[k]]
    return _sweeps(
        inertia,
        bias,
        normal_inertia,
        normal_bias,
        efc_R,
        force,
        normal_rows,
        mu,
        SWEEPS,
        TOLERANCE,
        timestep,
    )


if numba is not None:
    _disk_solve = numba.njit(cache=True)(_disk_solve)
    _slip_rate = numba.njit(cache=True)(_slip_rate)
    _violation = numba.njit(cache=True)(_violation)
    _normal_residual = numba.njit(cache=True)(_normal_residual)
    _normal_departure = numba.njit(cache=True)(_normal_departure)
    _sweeps = numba.njit(cache=True)(_sweeps)
    solve_rows = numba.njit(cache=True)(solve_rows)


def check_model(model: mujoco.MjModel) -> int:
    """``ValueError`` unless the pass can run on ``model`` (a dense Jacobian, elliptic cones and
    ``integrator_kind``'s conditions); returns ``integrator_kind``."""
    if mujoco.mj_isSparse(model):
        raise ValueError("coulomb_pass reads a dense constraint Jacobian: set jacobian='dense'")
    if model.opt.cone != mujoco.mjtCone.mjCONE_ELLIPTIC:
        raise ValueError("coulomb_pass solves on elliptic cones (option cone='elliptic')")
    return integrator_kind(model)


def contact_pass(model: mujoco.MjModel, data: mujoco.MjData) -> int:
    """Re-solve the rows of the contacts with sliding friction (``condim`` 3, elliptic) after
    ``mj_forward``: each normal row as MuJoCo's soft constraint alone (its impedance, reference
    and regulariser, with ``M``), each pair of friction rows so that its slip after the step (the
    integrator's, ``step_matrix``) is zero where the cone of that normal force allows it; write
    the forces, the constraint's joint forces and the acceleration (``M``'s, as MuJoCo's forward
    pass has it) back, and keep the forces for the next step's warm start (``contact_memory``,
    where the model has room for it). The other rows keep the solver's forces. Returns the sweeps
    taken (0: no contact with sliding friction). ``coulomb_compiled`` runs the same through
    MuJoCo's C API."""
    nefc, ncon = data.nefc, data.ncon
    contacts = data.contact
    sliding = (contacts.dim[:ncon] == 3) & (contacts.efc_address[:ncon] >= 0)
    memory = contact_memory.memory_of(model, data)
    if not sliding.any():
        contact_memory.forget(memory)
        return 0
    check_model(model)
    normal_rows = contacts.efc_address[:ncon][sliding].astype(np.int64)
    geoms = np.stack((contacts.geom1[:ncon], contacts.geom2[:ncon]), 1)[sliding].astype(np.int64)
    positions = np.ascontiguousarray(contacts.pos[:ncon][sliding])
    frames = np.ascontiguousarray(contacts.frame[:ncon][sliding])
    jacobian = data.efc_J.reshape(nefc, model.nv)
    inverse_mass_jt = np.empty((nefc, model.nv))
    mujoco.mj_solveM(model, data, inverse_mass_jt, jacobian)
    force = data.efc_force.copy()
    contact_memory.recall(force, normal_rows, geoms, positions, frames, memory)
    sweeps = solve_rows(
        step_matrix(model, data),
        jacobian,
        inverse_mass_jt,
        data.qfrc_smooth,
        data.qacc_smooth,
        data.efc_vel,
        data.efc_aref,
        data.efc_R,
        force,
        normal_rows,
        np.ascontiguousarray(contacts.friction[:ncon, :2][sliding]),
        model.opt.timestep,
    )
    contact_memory.remember(force, normal_rows, geoms, positions, frames, memory)
    data.efc_force[:] = force
    mujoco.mj_mulJacTVec(model, data, data.qfrc_constraint, force)
    correction = np.empty((1, model.nv))
    mujoco.mj_solveM(model, data, correction, data.qfrc_constraint.reshape(1, -1))
    data.qacc[:] = data.qacc_smooth + correction[0]
    return sweeps


def coulomb_step(model: mujoco.MjModel, data: mujoco.MjData) -> None:
    """One physics step with the pass: ``mj_step`` taken apart (its checks, ``mj_forward``, the
    warm start, the integrator), ``contact_pass`` after the solver (the model's own no-slip pass
    should be off: ``noslip_iterations`` 0) and the constraint-side body forces recomputed from the
    pass's forces before the sensors read them."""
    mujoco.mj_checkPos(model, data)
    mujoco.mj_checkVel(model, data)
    mujoco.mj_forward(model, data)
    if contact_pass(model, data):
        # mj_forward's constraint-side body forces are the solver's: recompute them, so that the
        # wrist's force-torque sensor reads the pass's forces like the contact sensors
        data.flg_rnepost = 0
    mujoco.mj_sensorAcc(model, data)
    mujoco.mj_checkAcc(model, data)
    data.qacc_warmstart[:] = data.qacc
    if model.opt.integrator in IMPLICIT_INTEGRATORS:
        mujoco.mj_implicit(model, data)
    elif model.opt.integrator == mujoco.mjtIntegrator.mjINT_EULER:
        mujoco.mj_Euler(model, data)
    else:  # RK4 collides and solves at its inner stages, which the pass would not see
        raise ValueError("coulomb_step integrates with Euler, implicit or implicitfast, not RK4")
