"""Coulomb's contact compiled: ``coulomb_pass.coulomb_step`` through MuJoCo's C API, so that the
physics loop (``physics_loop``) runs it as it runs ``mj_step``, without coming back to Python
between physics steps.

Why. In Python the step cost 5.3-6.1x ``v4``'s (docs/friction.md, "Coulomb's contact"),
and most of that was the bindings' and numpy's overhead on matrices of a dozen rows, not the
sweeps. Here numba compiles the same step: it calls MuJoCo's functions through ctypes, as the
loop calls ``mj_step``, finds the arrays through the fields' addresses in ``mjData`` and
``mjModel`` (``envs.mujoco_layout``, checked against the bindings by ``usable``), and poses and
sweeps the problem with ``coulomb_pass``'s own compiled kernels (``integrator_matrix``,
``solve_rows``), so the two steps run the same arithmetic (tested: the same trajectories, bit for
bit). Without numba, or where the layout check fails, the task runs the Python step."""

from __future__ import annotations

import ctypes
import warnings

import mujoco
import numpy as np

from envs import mujoco_layout, physics_loop
from envs.tasks.peg_in_hole import contact_memory, coulomb_pass, integrator_matrix

try:
    import numba
    from numba import types as nb_types
    from numba.extending import intrinsic
except ImportError:  # optional: the task then runs coulomb_pass.coulomb_step in Python
    numba = None

_POINTER = ctypes.c_void_p
_CHECK_POS, _CHECK_VEL, _CHECK_ACC = (
    physics_loop.load(f"mj_check{s}") for s in ("Pos", "Vel", "Acc")
)
_FORWARD, _SENSOR_ACC = physics_loop.load("mj_forward"), physics_loop.load("mj_sensorAcc")
_IMPLICIT_STEP, _EULER_STEP = physics_loop.load("mj_implicit"), physics_loop.load("mj_Euler")
_FULL_M = physics_loop.load("mj_fullM", _POINTER)
_SOLVE_M = physics_loop.load("mj_solveM", _POINTER, _POINTER, ctypes.c_int)
_MUL_JAC_T_VEC = physics_loop.load("mj_mulJacTVec", _POINTER, _POINTER)
_FUNCTIONS = (
    _CHECK_POS,
    _CHECK_VEL,
    _CHECK_ACC,
    _FORWARD,
    _SENSOR_ACC,
    _IMPLICIT_STEP,
    _EULER_STEP,
)
_FUNCTIONS += (_FULL_M, _SOLVE_M, _MUL_JAC_T_VEC)  # the pass's
AVAILABLE = numba is not None and physics_loop.COMPILED and None not in _FUNCTIONS


def _data(field: str) -> int:
    return mujoco_layout.offset("mjData", field)


def _model(field: str) -> int:
    return mujoco_layout.offset("mjModel", field)


try:  # a field type mujoco_layout does not know (a later MuJoCo): the task runs the Python step
    NCON, NEFC, CONTACT, FLG_RNEPOST = (
        _data("ncon"),
        _data("nefc"),
        _data("contact"),
        _data("flg_rnepost"),
    )
    EFC_J, EFC_FORCE, EFC_R = _data("efc_J"), _data("efc_force"), _data("efc_R")
    EFC_AREF, EFC_VEL = _data("efc_aref"), _data("efc_vel")
    QACC, QACC_SMOOTH, QACC_WARMSTART = _data("qacc"), _data("qacc_smooth"), _data("qacc_warmstart")
    QFRC_SMOOTH, QFRC_CONSTRAINT = _data("qfrc_smooth"), _data("qfrc_constraint")
    MOMENT, MOMENT_ROWNNZ = _data("actuator_moment"), _data("moment_rownnz")
    MOMENT_ROWADR, MOMENT_COLIND = _data("moment_rowadr"), _data("moment_colind")
    NV, NU, TIMESTEP = _model("nv"), _model("nu"), _model("opt.timestep")
    INTEGRATOR, DISABLEFLAGS = _model("opt.integrator"), _model("opt.disableflags")
    CONE, JACOBIAN = _model("opt.cone"), _model("opt.jacobian")
    DOF_DAMPING, BIASTYPE, BIASPRM = (
        _model("dof_damping"),
        _model("actuator_biastype"),
        _model("actuator_biasprm"),
    )
    CONTACT_SIZE = ctypes.sizeof(mujoco_layout.struct("mjContact"))
    CONTACT_DIM = mujoco_layout.offset("mjContact", "dim")
    CONTACT_EFC = mujoco_layout.offset("mjContact", "efc_address")
    CONTACT_FRICTION = mujoco_layout.offset("mjContact", "friction")
    CONTACT_GEOM1, CONTACT_GEOM2 = (
        mujoco_layout.offset("mjContact", f) for f in ("geom1", "geom2")
    )
    CONTACT_POS, CONTACT_FRAME = (mujoco_layout.offset("mjContact", f) for f in ("pos", "frame"))
    USERDATA, NUSERDATA = _data("userdata"), _model("nuserdata")
    LAYOUT_ERROR = None
except ValueError as error:
    AVAILABLE, LAYOUT_ERROR = False, error
NBIAS = mujoco.mjNBIAS
IMPLICIT_INTEGRATORS = tuple(int(i) for i in integrator_matrix.IMPLICIT_INTEGRATORS)
EULER_INTEGRATOR = int(mujoco.mjtIntegrator.mjINT_EULER)
EULERDAMP_BIT = int(mujoco.mjtDisableBit.mjDSBL_EULERDAMP)
ELLIPTIC = int(mujoco.mjtCone.mjCONE_ELLIPTIC)
SPARSE, AUTO_JACOBIAN = int(mujoco.mjtJacobian.mjJAC_SPARSE), int(mujoco.mjtJacobian.mjJAC_AUTO)


def usable(model: mujoco.MjModel, data: mujoco.MjData) -> bool:
    """Whether the compiled step can run on ``model``: numba and MuJoCo's functions found, the
    model one the pass takes (``coulomb_pass.check_model``, else ``ValueError``) and the fields'
    offsets reading what the bindings read (else a warning, and False)."""
    coulomb_pass.check_model(model)
    if LAYOUT_ERROR is not None:
        warnings.warn(f"{LAYOUT_ERROR}; Coulomb's contact runs in Python", RuntimeWarning, 2)
    if not AVAILABLE:  # without numba or MuJoCo's library: the Python step, as the loop's
        return False
    try:
        mujoco_layout.verify(model, data)
    except RuntimeError as error:
        warnings.warn(f"{error}; Coulomb's contact runs in Python", RuntimeWarning, stacklevel=2)
        return False
    return True


if numba is not None:

    def _caster(kind):
        """A compiled cast of an address to a pointer to ``kind``, for ``numba.carray``."""
        pointer = nb_types.CPointer(kind)

        @intrinsic
        def cast(typingctx, address):
            def codegen(context, builder, signature, args):
                return builder.inttoptr(args[0], context.get_value_type(pointer))

            return pointer(address), codegen

        return cast

    _doubles_at, _ints_at = _caster(nb_types.float64), _caster(nb_types.int32)
    _words_at, _bytes_at = _caster(nb_types.int64), _caster(nb_types.uint8)

    @numba.njit
    def _word(address):
        """The 8-byte integer at ``address`` (a pointer field's value, an ``mjtSize``)."""
        return numba.carray(_words_at(address), 1)[0]

    @numba.njit
    def _int(address):
        return numba.carray(_ints_at(address), 1)[0]

    @numba.njit
    def _doubles(field_address, shape):
        """The ``mjtNum`` array a pointer field at ``field_address`` points to."""
        return numba.carray(_doubles_at(_word(field_address)), shape)

    @numba.njit
    def _ints(field_address, shape):
        return numba.carray(_ints_at(_word(field_address)), shape)

    @numba.njit
    def _integrator_kind(m):
        """``integrator_matrix.integrator_kind`` read from the model (RK4 refused when the task is
        built, ``usable``)."""
        integrator = _int(m + INTEGRATOR)
        if integrator == IMPLICIT_INTEGRATORS[0] or integrator == IMPLICIT_INTEGRATORS[1]:
            return integrator_matrix.IMPLICIT
        if _int(m + DISABLEFLAGS) & EULERDAMP_BIT:
            return integrator_matrix.EULER_UNDAMPED
        return integrator_matrix.EULER

    @numba.njit
    def _refuse_what_the_pass_cannot_take(m):
        """``coulomb_pass.check_model``'s options, read at every step as the Python pass reads
        them (an option can change after the task is built): ``ValueError`` for RK4, a cone other
        than elliptic or a sparse Jacobian."""
        integrator = _int(m + INTEGRATOR)
        if integrator != EULER_INTEGRATOR and integrator not in IMPLICIT_INTEGRATORS:
            raise ValueError(
                "coulomb_step integrates with Euler, implicit or implicitfast, not RK4"
            )
        if _int(m + CONE) != ELLIPTIC:
            raise ValueError("coulomb_pass solves on elliptic cones (option cone='elliptic')")
        jacobian = _int(m + JACOBIAN)
        if jacobian == SPARSE or (jacobian == AUTO_JACOBIAN and _word(m + NV) >= 60):
            raise ValueError("coulomb_pass reads a dense constraint Jacobian: set jacobian='dense'")

    @numba.njit
    def contact_pass_at(m, d):
        """``coulomb_pass.contact_pass`` on the model and data at addresses ``m`` and ``d``, its
        warm start (``contact_memory``) in the data's ``userdata`` as there."""
        ncon, contact = _int(d + NCON), _word(d + CONTACT)
        count = 0
        for i in range(ncon):
            address = contact + i * CONTACT_SIZE
            if _int(address + CONTACT_DIM) == 3 and _int(address + CONTACT_EFC) >= 0:
                count += 1
        kept = contact_memory.SIZE if _word(m + NUSERDATA) >= contact_memory.SIZE else 0
        memory = _doubles(d + USERDATA, kept)  # contact_memory.memory_of
        if count == 0:
            contact_memory.forget(memory)
            return 0
        normal_rows, mu = np.empty(count, np.int64), np.empty((count, 2))
        geoms, positions, frames = (
            np.empty((count, 2), np.int64),
            np.empty((count, 3)),
            np.empty((count, 9)),
        )
        k = 0
        for i in range(ncon):
            address = contact + i * CONTACT_SIZE
            if _int(address + CONTACT_DIM) == 3 and _int(address + CONTACT_EFC) >= 0:
                normal_rows[k] = _int(address + CONTACT_EFC)
                friction = numba.carray(_doubles_at(address + CONTACT_FRICTION), 2)
                mu[k, 0], mu[k, 1] = friction[0], friction[1]
                geoms[k, 0], geoms[k, 1] = (
                    _int(address + CONTACT_GEOM1),
                    _int(address + CONTACT_GEOM2),
                )
                positions[k] = numba.carray(_doubles_at(address + CONTACT_POS), 3)
                frames[k] = numba.carray(_doubles_at(address + CONTACT_FRAME), 9)
                k += 1
        nefc, nv, nu = _int(d + NEFC), _word(m + NV), _word(m + NU)
        timestep = numba.carray(_doubles_at(m + TIMESTEP), 1)[0]
        jacobian = _doubles(d + EFC_J, (nefc, nv))
        full_mass, inverse_mass_jt = np.empty((nv, nv)), np.empty((nefc, nv))
        _FULL_M(m, d, full_mass.ctypes.data)
        _SOLVE_M(m, d, inverse_mass_jt.ctypes.data, jacobian.ctypes.data, nefc)
        rownnz, rowadr = _ints(d + MOMENT_ROWNNZ, nu), _ints(d + MOMENT_ROWADR, nu)
        entries = 0
        for a in range(nu):
            entries = max(entries, rowadr[a] + rownnz[a])
        matrix = integrator_matrix.integrator_matrix(
            full_mass,
            _doubles(d + MOMENT, entries),
            rownnz,
            rowadr,
            _ints(d + MOMENT_COLIND, entries),
            _ints(m + BIASTYPE, nu),
            _doubles(m + BIASPRM, (nu, NBIAS)),
            _doubles(m + DOF_DAMPING, nv),
            _integrator_kind(m),
            timestep,
        )
        efc_force = _doubles(d + EFC_FORCE, nefc)
        force = efc_force.copy()
        contact_memory.recall(force, normal_rows, geoms, positions, frames, memory)
        qacc_smooth = _doubles(d + QACC_SMOOTH, nv)
        sweeps = coulomb_pass.solve_rows(
            matrix,
            jacobian,
            inverse_mass_jt,
            _doubles(d + QFRC_SMOOTH, nv),
            qacc_smooth,
            _doubles(d + EFC_VEL, nefc),
            _doubles(d + EFC_AREF, nefc),
            _doubles(d + EFC_R, nefc),
            force,
            normal_rows,
            mu,
            timestep,
        )
        contact_memory.remember(force, normal_rows, geoms, positions, frames, memory)
        efc_force[:] = force
        qfrc_constraint = _doubles(d + QFRC_CONSTRAINT, nv)
        _MUL_JAC_T_VEC(m, d, qfrc_constraint.ctypes.data, efc_force.ctypes.data)
        correction = np.empty(nv)
        _SOLVE_M(m, d, correction.ctypes.data, qfrc_constraint.ctypes.data, 1)
        qacc = _doubles(d + QACC, nv)
        qacc[:] = qacc_smooth + correction
        return sweeps

    @numba.njit
    def coulomb_step_at(m, d):
        """``coulomb_pass.coulomb_step`` on the model and data at addresses ``m`` and ``d``."""
        _refuse_what_the_pass_cannot_take(m)
        _CHECK_POS(m, d)
        _CHECK_VEL(m, d)
        _FORWARD(m, d)
        if contact_pass_at(m, d):  # the wrist sensor reads the pass's forces (coulomb_step)
            numba.carray(_bytes_at(d + FLG_RNEPOST), 1)[0] = 0
        _SENSOR_ACC(m, d)
        _CHECK_ACC(m, d)
        nv = _word(m + NV)
        warmstart = _doubles(d + QACC_WARMSTART, nv)
        warmstart[:] = _doubles(d + QACC, nv)
        integrator = _int(m + INTEGRATOR)
        if integrator == IMPLICIT_INTEGRATORS[0] or integrator == IMPLICIT_INTEGRATORS[1]:
            _IMPLICIT_STEP(m, d)
        elif integrator == EULER_INTEGRATOR:
            _EULER_STEP(m, d)

    advance = physics_loop.compiled_loop(coulomb_step_at)
