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

import mujoco
import numpy as np

NO_END, SUCCESS, FORCE, SIDE_LOAD = 0, 1, 2, 3


def _load_mj_step():
    """MuJoCo's own ``mj_step`` from the library the bindings use (same process, same symbols)."""
    folder = os.path.dirname(mujoco.__file__)
    for pattern in ("libmujoco.so*", "libmujoco*.dylib", "mujoco.dll"):
        for path in sorted(glob.glob(os.path.join(folder, pattern))):
            function = ctypes.CDLL(path).mj_step
            function.argtypes = [ctypes.c_void_p, ctypes.c_void_p]
            function.restype = None
            return function
    return None


try:
    import numba
except ImportError:  # optional: the same loop then runs as plain Python
    numba = None

_ctypes_step = _load_mj_step()
COMPILED = numba is not None and _ctypes_step is not None
_mj_step = _ctypes_step if COMPILED else mujoco.mj_step


def _advance(
    model_ref, data_ref, nstep, contact, tip, frame, limits, torque, torque_limit, ctrl, ctrl_step
):
    """``frame``: hole position (3) and rotation matrix, row-major (9); ``limits``: squared force
    limit, squared side-load limit, success depth, half width of the peg; ``torque``: the joint
    torques the actuators apply (a view, empty for a robot without torque limits) and their
    ``torque_limit``; ``ctrl``: the impedance actuators' controls (a view) and ``ctrl_step``
    what to add to them after every physics step (the reference moving at its velocity; empty:
    the reference is held over the control step). Returns ``(substeps, end, peak_force_sq,
    peak_side_sq, depth, saturated)``: the depth of the tip along the hole's axis at the last step
    and the number of steps in which MuJoCo clamped a joint torque at its limit."""
    force_sq, side_sq_limit, success_depth, half_width = limits[0], limits[1], limits[2], limits[3]
    peak = 0.0
    side_peak = 0.0
    depth = 0.0
    saturated = 0
    for substep in range(1, nstep + 1):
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
            along = fx * frame[5] + fy * frame[8] + fz * frame[11]
            side = total - along * along
            if total > peak:
                peak = total
            if side > side_peak:
                side_peak = side
        dx, dy, dz = tip[0] - frame[0], tip[1] - frame[1], tip[2] - frame[2]
        depth = -(dx * frame[5] + dy * frame[8] + dz * frame[11])
        if total > force_sq:
            return substep, FORCE, peak, side_peak, depth, saturated
        if side > side_sq_limit:
            return substep, SIDE_LOAD, peak, side_peak, depth, saturated
        if depth >= success_depth:
            u = dx * frame[3] + dy * frame[6] + dz * frame[9]
            v = dx * frame[4] + dy * frame[7] + dz * frame[10]
            if abs(u) < half_width and abs(v) < half_width:
                return substep, SUCCESS, peak, side_peak, depth, saturated
    return nstep, NO_END, peak, side_peak, depth, saturated


advance = numba.njit(nogil=True)(_advance) if COMPILED else _advance


def addresses(model: mujoco.MjModel, data: mujoco.MjData) -> tuple:
    """How ``advance`` addresses the model and the data: raw pointers for the compiled loop."""
    return (model._address, data._address) if COMPILED else (model, data)


def hole_frame(position: np.ndarray, rotation: np.ndarray) -> np.ndarray:
    """Pack the hole's pose for ``advance``: position then the row-major rotation matrix."""
    return np.concatenate((np.asarray(position, float), np.asarray(rotation, float).ravel()))
