"""The control step's arithmetic on 3-vectors and 3x3 matrices, compiled by numba when installed.

Every control step turns an action into a stiffness, writes it into the impedance actuators and
fills the observation: a few dozen operations on 3-vectors and 3x3 matrices. As NumPy calls each
costs about a microsecond of call overhead, more than its arithmetic; one compiled call does a whole
group of them in about the time of one NumPy call (README, "Speed"). Without numba the same
functions run as plain Python (slower, the same formulas).

The formulas are the ones the docstrings of ``envs.modes`` and ``envs.impedance`` state; the
results equal NumPy's to rounding (NumPy's BLAS and SIMD ``exp`` round differently in the last
bits), which ``tests/test_kernels.py`` checks.
"""

from __future__ import annotations

import math

import numpy as np

from envs.observation import (
    LOG_STIFFNESS,
    PHASE,
    PRIOR,
    REFERENCE_ERROR,
    TIP_POSITION,
    TIP_VELOCITY,
    TOOL_ROTATION,
    WRENCH,
)
from human_prior import kinematics

try:
    import numba
except ImportError:  # optional: the same functions then run as plain Python
    numba = None

COMPILED = numba is not None


def compiled(function):
    """Compile ``function`` with numba (cached on disk, without the GIL) when it is installed."""
    return numba.njit(nogil=True, cache=True)(function) if COMPILED else function


@compiled
def _clip_unit(value):
    return min(max(value, -1.0), 1.0)


rotation_matrix = compiled(kinematics.rotation_matrix)  # Rodrigues' formula, (x, y, z) rad


@compiled
def _turned_axes(action, scale, axes):
    """``R(scale * clip(action[3:6])) @ axes``, or a copy of ``axes`` without rotation part."""
    if action.shape[0] < 6:
        return axes.copy()
    R = rotation_matrix(
        scale * _clip_unit(action[3]), scale * _clip_unit(action[4]), scale * _clip_unit(action[5])
    )
    return _product(R, axes)


@compiled
def residual_stiffness(action, prior_eigenvalues, prior_axes, beta, max_rotation):
    """``lambda_i = lambda_hat_i exp(beta a_i)``, axes ``R(max_rotation a[3:6]) V_hat`` (the
    rotation only for a 6-dimensional action); the action clipped to ``[-1, 1]``. ``a = 0`` gives
    the prior exactly."""
    eigenvalues = np.empty(3)
    for i in range(3):
        eigenvalues[i] = prior_eigenvalues[i] * math.exp(beta * _clip_unit(action[i]))
    return eigenvalues, _turned_axes(action, max_rotation, prior_axes)


@compiled
def log_euclidean_stiffness(action, prior_eigenvalues, prior_axes, in_prior_axes, bounds):
    """``log K = F (F^T log K_hat F + S(a)) F^T`` with ``F`` the prior's axes (``in_prior_axes``)
    or the identity, ``S``'s diagonal ``bounds[0] * a[:3]`` and its (0,1), (0,2), (1,2) entries
    ``bounds[1] * a[3:6]``; the action clipped to ``[-1, 1]``. Returns ``K``'s eigenvalues,
    descending, and right-handed axes; ``a = 0`` gives the prior exactly."""
    a = np.empty(6)
    nonzero = False
    for i in range(6):
        a[i] = _clip_unit(action[i])
        nonzero = nonzero or a[i] != 0.0
    if not nonzero:
        return prior_eigenvalues.copy(), prior_axes.copy()
    frame = prior_axes if in_prior_axes else np.eye(3)
    in_frame = _product(frame.T, prior_axes)  # the prior's axes written in the frame
    logs = np.empty(3)
    for k in range(3):
        logs[k] = math.log(prior_eigenvalues[k])
    log_matrix = compose(logs, in_frame)
    for i in range(3):
        log_matrix[i, i] += bounds[0] * a[i]
    log_matrix[0, 1] += bounds[1] * a[3]
    log_matrix[0, 2] += bounds[1] * a[4]
    log_matrix[1, 2] += bounds[1] * a[5]
    for i, j in ((0, 1), (0, 2), (1, 2)):
        log_matrix[j, i] = log_matrix[i, j]
    log_eigenvalues, vectors = np.linalg.eigh(log_matrix)  # ascending
    eigenvalues = np.empty(3)
    axes = np.empty((3, 3))
    for k in range(3):
        eigenvalues[k] = math.exp(log_eigenvalues[2 - k])
        for i in range(3):
            axes[i, k] = vectors[i, 2 - k]
    if np.linalg.det(axes) < 0.0:
        axes *= -1.0
    return eigenvalues, _product(frame, axes)


@compiled
def _product(first, second):
    """``first @ second`` for 3x3s (any memory layout)."""
    out = np.empty((3, 3))
    for i in range(3):
        for j in range(3):
            out[i, j] = (
                first[i, 0] * second[0, j] + first[i, 1] * second[1, j] + first[i, 2] * second[2, j]
            )
    return out


@compiled
def log_range_stiffness(action, log_centre, half_span, log_min, log_max, rotation, frame):
    """``log lambda_i = log_centre_i + half_span a_i`` clipped to ``[log_min, log_max]``, axes
    ``R(rotation a[3:6]) frame``; the action clipped to ``[-1, 1]``."""
    eigenvalues = np.empty(3)
    for i in range(3):
        log_value = log_centre[i] + half_span * _clip_unit(action[i])
        eigenvalues[i] = math.exp(min(max(log_value, log_min), log_max))
    return eigenvalues, _turned_axes(action, rotation, frame)


@compiled
def write_impedance(
    eigenvalues,
    axes,
    inverse_inertia,
    damping_ratio,
    reference,
    reference_velocity,
    feedforward_acceleration,
    physics_timestep,
    gear,
    gain,
    bias,
    ctrl,
    ctrl_step,
    damping,
):
    """The impedance actuators' settings for ``K = V diag(lambda) V^T`` (``envs.impedance``):
    gear ``v_i``, gain ``lambda_i``, bias ``(0, -lambda_i, -c_i)`` with the critical damping
    ``c_i = 2 zeta sqrt(lambda_i m_i)``, ``m_i = 1 / (v_i^T Lambda^-1 v_i)``, and the control
    ``v_i . x_ref + (c_i v_i . xdot_ref + v_i . Lambda xddot_ref) / lambda_i`` (the feedforward
    when ``feedforward_acceleration`` is not empty); ``ctrl_step`` (when not empty) gets the
    reference's motion per physics step along each axis. Writes ``damping`` (``c_i``)."""
    force = np.zeros(3)
    if feedforward_acceleration.shape[0] == 3:
        force = np.linalg.solve(inverse_inertia, feedforward_acceleration)
    for i in range(3):
        inverse_mass = 0.0
        for j in range(3):
            for k in range(3):
                inverse_mass += axes[j, i] * inverse_inertia[j, k] * axes[k, i]
        lam = eigenvalues[i]
        c = 2.0 * damping_ratio * math.sqrt(lam / inverse_mass)
        along_position = axes[0, i] * reference[0] + axes[1, i] * reference[1]
        along_position += axes[2, i] * reference[2]
        along_velocity = axes[0, i] * reference_velocity[0] + axes[1, i] * reference_velocity[1]
        along_velocity += axes[2, i] * reference_velocity[2]
        along_force = axes[0, i] * force[0] + axes[1, i] * force[1] + axes[2, i] * force[2]
        gear[i, 0], gear[i, 1], gear[i, 2] = axes[0, i], axes[1, i], axes[2, i]
        gain[i, 0] = lam
        bias[i, 1] = -lam
        bias[i, 2] = -c
        ctrl[i] = along_position + (c * along_velocity + along_force) / lam
        if ctrl_step.shape[0] == 3:
            ctrl_step[i] = along_velocity * physics_timestep
        damping[i] = c


@compiled
def compose(eigenvalues, axes):
    """``V diag(eigenvalues) V^T`` for one 3x3."""
    K = np.empty((3, 3))
    for i in range(3):
        for j in range(i, 3):
            value = 0.0
            for k in range(3):
                value += axes[i, k] * eigenvalues[k] * axes[j, k]
            K[i, j] = value
            K[j, i] = value
    return K


@compiled
def log_upper_triangle(eigenvalues, axes, out):
    """The upper triangle of ``log K = V diag(log lambda) V^T``, row-major, into ``out`` (6)."""
    logs = np.empty(3)
    for k in range(3):
        logs[k] = math.log(eigenvalues[k])
    log_K = compose(logs, axes)
    n = 0
    for i in range(3):
        for j in range(i, 3):
            out[n] = log_K[i, j]
            n += 1


@compiled
def null_space_torque(jacp, jacr, qpos, qvel, posture, stiffness, damping, out):
    """``(I - J^T J^+T) tau_0`` with ``tau_0 = stiffness (posture - q) - damping qdot`` and
    ``J^+ = J^T (J J^T)^-1`` for the full tool Jacobian ``J = [jacp; jacr]`` over the first
    ``len(out)`` joints, into ``out``: the torque no tool wrench can make, so it moves the elbow and
    not the tool."""
    n = out.shape[0]
    J = np.empty((6, n))
    for j in range(n):
        for i in range(3):
            J[i, j] = jacp[i, j]
            J[i + 3, j] = jacr[i, j]
    tau = np.empty(n)
    for j in range(n):
        tau[j] = stiffness * (posture[j] - qpos[j]) - damping * qvel[j]
    JJt = J @ J.T
    coefficients = np.linalg.solve(JJt, J @ tau)
    for j in range(n):
        along = 0.0
        for i in range(6):
            along += J[i, j] * coefficients[i]
        out[j] = tau[j] - along


@compiled
def largest_ratio(values, limits):
    """``max_i |values_i| / limits_i`` (NaN if any value is NaN)."""
    largest = 0.0
    for i in range(limits.shape[0]):
        ratio = abs(values[i]) / limits[i]
        if not ratio <= largest:  # larger, or NaN
            largest = ratio
            if math.isnan(ratio):
                break
    return largest


@compiled
def prior_observation(eigenvalues, axes):
    """Per control step, the prior's log-eigenvalues (3) and axes column by column (9) with a
    deterministic sign: the first component that is not zero, looking at z, then y, then x, is
    positive (an eigenvector's sign carries no information). ``(n, 3), (n, 3, 3) -> (n, 12)``."""
    n = eigenvalues.shape[0]
    out = np.empty((n, 12))
    for k in range(n):
        for column in range(3):
            out[k, column] = math.log(eigenvalues[k, column])
            sign = 1.0
            for row in (2, 1, 0):
                value = axes[k, row, column]
                if abs(value) > 1e-9:
                    sign = -1.0 if value < 0.0 else 1.0
                    break
            for row in range(3):
                out[k, 3 + 3 * column + row] = sign * axes[k, row, column]
    return out


@compiled
def observation(
    tip, nominal_hole, tip_velocity, tool_rotation, wrench, wrench_bias, reference, phase,
    eigenvalues, axes, prior, out,
):  # fmt: skip
    """The observation (``PegInHoleEnv``'s table) into ``out``: the tip from the hole as
    demonstrated, its velocity, the tool's rotation, the tared wrench, the reference minus the
    tip, the phase, ``log K``'s upper triangle and, when ``out`` has room, ``prior`` (12)."""
    for i in range(3):
        out[TIP_POSITION + i] = tip[i] - nominal_hole[i]
        out[TIP_VELOCITY + i] = tip_velocity[i]
        out[TOOL_ROTATION + i] = tool_rotation[i]
        out[REFERENCE_ERROR + i] = reference[i] - tip[i]
    for i in range(6):
        out[WRENCH + i] = wrench[i] - wrench_bias[i]
    out[PHASE] = phase
    log_upper_triangle(eigenvalues, axes, out[LOG_STIFFNESS : LOG_STIFFNESS + 6])
    for i in range(out.shape[0] - PRIOR):
        out[PRIOR + i] = prior[i]


@compiled
def rotation_vectors(matrices):
    """The rotation vectors of rotation matrices ``(n, 3, 3) -> (n, 3)``, through the quaternion
    (Shepperd's method: divide by its largest component, accurate at every angle up to pi)."""
    out = np.empty((matrices.shape[0], 3))
    q = np.empty(4)  # w, x, y, z
    for k in range(matrices.shape[0]):
        R = matrices[k]
        trace = R[0, 0] + R[1, 1] + R[2, 2]
        largest = max(trace, R[0, 0], R[1, 1], R[2, 2])
        if largest == trace:
            q[0] = 0.5 * math.sqrt(1.0 + trace)
            q[1], q[2], q[3] = R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]
            pivot = 0
        else:
            i = 0 if largest == R[0, 0] else (1 if largest == R[1, 1] else 2)
            j, m = (i + 1) % 3, (i + 2) % 3
            q[1 + i] = 0.5 * math.sqrt(1.0 + 2.0 * R[i, i] - trace)
            q[0] = R[m, j] - R[j, m]
            q[1 + j] = R[j, i] + R[i, j]
            q[1 + m] = R[m, i] + R[i, m]
            pivot = 1 + i
        for n in range(4):  # the off-pivot components were 4 q_pivot times their value
            if n != pivot:
                q[n] /= 4.0 * q[pivot]
        if q[0] < 0.0:  # the same rotation, angle in [0, pi]
            q *= -1.0
        sine = math.sqrt(q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
        scale = 2.0 if sine < 1e-12 else 2.0 * math.atan2(sine, q[0]) / sine
        for n in range(3):
            out[k, n] = scale * q[1 + n]
    return out
