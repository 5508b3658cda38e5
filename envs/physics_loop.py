"""The physics steps of one control step, with the episode's end checked after every one of them.

Checking the contact force at every physics step in Python costs about 1.5 us per step (a binding
call and three array reads), a fifth of the physics itself. So the loop below calls MuJoCo's
``mj_step`` through ctypes and is compiled by numba when numba is installed: the same code, then
as fast as ``mj_step(model, data, nstep)`` (``benchmarks/env_speed.py``). Without numba it runs as
plain Python, with the same results.
"""

from __future__ import annotations

import ctypes
import glob
import os
import types
from collections.abc import Callable

import mujoco
import numpy as np

from envs import pair_broadphase

NO_END, SUCCESS, FORCE, SIDE_LOAD, NORMAL_FORCE = 0, 1, 2, 3, 4

# ``frame`` (``hole_frame``): the hole's position, then its rotation matrix row-major, whose
# columns are the hole's axes: u and v across the hole, n along it (out of the part).
POSITION = 0
U_X, U_Y, U_Z = 3, 6, 9
V_X, V_Y, V_Z = 4, 7, 10
N_X, N_Y, N_Z = 5, 8, 11

# ``limits`` (``end_limits``): the episode's end, as the loop compares it.
FORCE_SQ, SIDE_LOAD_SQ, SUCCESS_DEPTH, HALF_WIDTH, NORMAL_SUM = 0, 1, 2, 3, 4


def load(name: str, *more: type):
    """A function of MuJoCo's taking ``(model, data)`` (``mj_step``, ``mj_kinematics``), then
    arguments of the ctypes types ``more`` (pointers as ``c_void_p``), from the library the
    bindings use (same process, same symbols); None where the library is not found."""
    folder = os.path.dirname(mujoco.__file__)
    for pattern in ("libmujoco.so*", "libmujoco*.dylib", "mujoco.dll"):
        for path in sorted(glob.glob(os.path.join(folder, pattern))):
            function = getattr(ctypes.CDLL(path), name, None)
            if function is None:
                return None
            function.argtypes = [ctypes.c_void_p, ctypes.c_void_p, *more]
            function.restype = None
            return function
    return None


try:
    import numba
except ImportError:  # optional: the same loop then runs as plain Python
    numba = None

_ctypes_step, _ctypes_kinematics = load("mj_step"), load("mj_kinematics")
COMPILED = numba is not None and _ctypes_step is not None and _ctypes_kinematics is not None
_mj_step = _ctypes_step if COMPILED else mujoco.mj_step
_mj_kinematics = _ctypes_kinematics if COMPILED else mujoco.mj_kinematics


def _advance(
    model_ref,
    data_ref,
    nstep,
    contact,
    contacts,
    tip,
    frame,
    limits,
    torque,
    torque_limit,
    ctrl,
    ctrl_step,
    broadphase,
):
    """``contact``: the net contact force on the peg (a view of its sensor); ``contacts``: each
    contact's force in its contact frame, normal first (a view of a per-contact sensor, 3 values a
    contact; empty: the summed normal force is not read); ``frame``: the hole's pose
    (``hole_frame``); ``limits``: the end's limits (``end_limits``); ``torque``: the joint torques
    the actuators apply (a view, empty for a robot without torque limits) and their
    ``torque_limit``; ``ctrl``: the impedance actuators' controls (a view) and ``ctrl_step`` what
    to add to them after every physics step (the reference moving at its velocity; empty: the
    reference is held over the control step); ``broadphase``: the explicit contact pairs' broad
    phase (``pair_arrays``; an empty table: every pair collided). Returns ``(substeps, end,
    peak_force_sq, peak_side_sq, peak_normal_sum, depth, saturated)``: the depth of the tip along
    the hole's axis at the last step and the number of steps in which MuJoCo clamped a joint
    torque at its limit."""
    force_sq, side_sq_limit = limits[FORCE_SQ], limits[SIDE_LOAD_SQ]
    normal_limit = limits[NORMAL_SUM]
    success_depth, half_width = limits[SUCCESS_DEPTH], limits[HALF_WIDTH]
    hole_x, hole_y, hole_z = frame[POSITION], frame[POSITION + 1], frame[POSITION + 2]
    peak = 0.0
    side_peak = 0.0
    normal_peak = 0.0
    depth = 0.0
    saturated = 0
    end, substeps = NO_END, nstep
    pairs, geom_xpos, geom_xmat, geom_aabb, geom_rbound, pair_margin, own_margin = broadphase
    pruning = pairs.shape[0] > 0
    if pruning:
        pair_broadphase.remember(pair_margin, own_margin)  # the margins as the loop found them
    for substep in range(1, nstep + 1):
        if pruning:  # the poses about to be collided (mj_step computes the same ones again)
            _mj_kinematics(model_ref, data_ref)
            pair_broadphase.prune(
                pairs, geom_xpos, geom_xmat, geom_aabb, geom_rbound, pair_margin, own_margin
            )
        _mj_step(model_ref, data_ref)
        for i in range(ctrl_step.shape[0]):
            ctrl[i] += ctrl_step[i]
        for j in range(torque.shape[0]):
            if abs(torque[j]) >= torque_limit[j] - 1e-9:
                saturated += 1
                break
        fx, fy, fz = contact[0], contact[1], contact[2]
        total = fx * fx + fy * fy + fz * fz
        side = 0.0
        if total > 0.0:
            along = fx * frame[N_X] + fy * frame[N_Y] + fz * frame[N_Z]
            side = total - along * along
            if total > peak:
                peak = total
            if side > side_peak:
                side_peak = side
        normal = 0.0
        for i in range(0, contacts.shape[0], 3):
            normal += contacts[i]
        if normal > normal_peak:
            normal_peak = normal
        dx, dy, dz = tip[0] - hole_x, tip[1] - hole_y, tip[2] - hole_z
        depth = -(dx * frame[N_X] + dy * frame[N_Y] + dz * frame[N_Z])
        if total > force_sq:
            end = FORCE
        elif side > side_sq_limit:
            end = SIDE_LOAD
        elif normal > normal_limit:
            end = NORMAL_FORCE
        elif depth >= success_depth:
            u = dx * frame[U_X] + dy * frame[U_Y] + dz * frame[U_Z]
            v = dx * frame[V_X] + dy * frame[V_Y] + dz * frame[V_Z]
            if abs(u) < half_width and abs(v) < half_width:
                end = SUCCESS
        if end != NO_END:
            substeps = substep
            break
    if pruning:
        pair_broadphase.restore(pair_margin, own_margin)  # the model as it was, outside the loop
    return substeps, end, peak, side_peak, normal_peak, depth, saturated


advance = numba.njit(nogil=True)(_advance) if COMPILED else _advance


def loop(step: Callable, kinematics: Callable = mujoco.mj_kinematics) -> Callable:
    """``advance``'s code with ``step`` as its physics step and ``kinematics`` as its broad phase's
    (the same checks and outputs), as plain Python: to run as it is (``plain_loop``) or to be
    compiled with compiled ones (``coulomb_compiled``)."""
    namespace = {**globals(), "_mj_step": step, "_mj_kinematics": kinematics}
    return types.FunctionType(_advance.__code__, namespace, f"advance_{step.__name__}")


def compiled_loop(step: Callable) -> Callable:
    """``advance`` compiled with ``step``, a compiled function of the model's and the data's
    addresses (``coulomb_compiled.coulomb_step_at``), as its physics step."""
    if not COMPILED:
        raise RuntimeError("physics_loop.compiled_loop needs numba and MuJoCo's library")
    return numba.njit(nogil=True)(loop(step, _mj_kinematics))


def plain_loop(step: Callable[[mujoco.MjModel, mujoco.MjData], None]) -> Callable:
    """``advance`` as plain Python with ``step`` as its physics step (``loop``): for a step that
    runs in Python (``coulomb_pass.coulomb_step``), which the compiled loop, calling MuJoCo
    through ctypes, cannot take. It is given the model and the data themselves (not
    ``addresses``) and no broad phase (``pair_arrays(..., active=False)``)."""
    return loop(step)


def addresses(model: mujoco.MjModel, data: mujoco.MjData) -> tuple:
    """How ``advance`` addresses the model and the data: raw pointers for the compiled loop."""
    return (model._address, data._address) if COMPILED else (model, data)


def pair_arrays(model: mujoco.MjModel, data: mujoco.MjData, active: bool = True) -> tuple:
    """The explicit pairs' broad phase for ``advance`` (``envs.pair_broadphase``; not ``active``:
    none); the plain-Python loop gets none, where it would cost more than the collisions it
    saves."""
    return pair_broadphase.arrays(model, data, active=active and COMPILED)


def hole_frame(position: np.ndarray, rotation: np.ndarray) -> np.ndarray:
    """Pack the hole's pose for ``advance``: position then the row-major rotation matrix."""
    return np.concatenate((np.asarray(position, float), np.asarray(rotation, float).ravel()))


def end_limits(
    force_limit: float,
    side_load_limit: float,
    success_depth: float,
    half_width: float,
    normal_force_limit: float | None = None,
) -> np.ndarray:
    """Pack the episode's end for ``advance``: the net contact force's and the side load's limits
    (N; compared squared), the success depth and the peg's half width (m), and the summed normal
    force's limit (N; ``None``: none)."""
    limits = np.empty(5)
    limits[FORCE_SQ], limits[SIDE_LOAD_SQ] = force_limit**2, side_load_limit**2
    limits[SUCCESS_DEPTH], limits[HALF_WIDTH] = success_depth, half_width
    limits[NORMAL_SUM] = np.inf if normal_force_limit is None else normal_force_limit
    return limits
