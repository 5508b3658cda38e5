"""Coulomb's contact compiled (``coulomb_compiled``) against the same step in Python
(``coulomb_pass``), and the struct layout it reads MuJoCo's arrays through (``mujoco_layout``)."""

from __future__ import annotations

import ctypes

import gymnasium as gym
import mujoco
import numpy as np
import pytest

import envs
from envs import mujoco_layout
from envs.tasks.peg_in_hole import coulomb_compiled, coulomb_pass
from tests.conftest import coulomb_env, pressed_state

pytestmark = pytest.mark.skipif(not coulomb_compiled.AVAILABLE, reason="needs numba")


def test_the_task_runs_the_compiled_step():
    assert coulomb_env().unwrapped.task._advance is coulomb_compiled.advance


def test_the_layout_reads_what_the_bindings_read():
    """Offsets built from ``mujoco.introspect`` give the bindings' sizes, scalars and pointers
    (``verify``) and the constraint arrays' values, at a state with contacts."""
    env = pressed_state()
    model, data = env.unwrapped.model, env.unwrapped.data
    mujoco_layout.verify(model, data)
    address = ctypes.c_size_t.from_address(data._address + coulomb_compiled.EFC_FORCE).value
    forces = np.ctypeslib.as_array((ctypes.c_double * data.nefc).from_address(address))
    np.testing.assert_array_equal(forces, data.efc_force)
    timestep = ctypes.c_double.from_address(model._address + coulomb_compiled.TIMESTEP).value
    assert timestep == model.opt.timestep


@pytest.mark.parametrize(
    ("name", "field"),
    [
        ("mjData", "nefc"),
        ("mjData", "efc_J"),
        ("mjData", "efc_force"),
        ("mjData", "contact"),
        ("mjData", "flg_rnepost"),
        ("mjContact", "dim"),
        ("mjContact", "friction"),
        ("mjContact", "pos"),
        ("mjContact", "frame"),
        ("mjData", "userdata"),
        ("mjModel", "actuator_biasprm"),
        ("mjOption", "cone"),
    ],
)
def test_a_wrong_offset_is_caught_when_the_task_is_built(name, field, monkeypatch):
    """``verify`` at a task's first state, with no contact yet, still reads the contact and
    constraint arrays (on its probe scene): one offset moved by 8 bytes is caught, not read."""
    env = gym.make(envs.env_id("v4", "arm"))
    model, data = env.unwrapped.model, env.unwrapped.data
    assert data.ncon == 0 and data.nefc == 0
    mujoco_layout.verify(model, data)
    true_offset = mujoco_layout.offset
    monkeypatch.setattr(
        mujoco_layout,
        "offset",
        lambda struct, part: true_offset(struct, part) + 8 * ((struct, part) == (name, field)),
    )
    with pytest.raises(RuntimeError, match="do not read what the bindings read"):
        mujoco_layout.verify(model, data)


@pytest.mark.parametrize(("name", "field"), [("mjData", "no_such_field"), ("mjNothing", "ncon")])
def test_an_unknown_field_is_a_value_error(name, field):
    with pytest.raises(ValueError, match="no_such_field|mjNothing"):
        mujoco_layout.offset(name, field)


def test_a_layout_that_does_not_check_falls_back_to_python(monkeypatch):
    def wrong(model, data):
        raise RuntimeError("mujoco_layout: a wrong layout")

    monkeypatch.setattr(mujoco_layout, "verify", wrong)
    with pytest.warns(RuntimeWarning, match="runs in Python"):
        env = coulomb_env()
    assert env.unwrapped.task._advance is not coulomb_compiled.advance
    env.reset(seed=1)
    env.step(env.unwrapped.reference_action("expert"))


def test_a_layout_mujoco_layout_cannot_build_falls_back_to_python(monkeypatch):
    monkeypatch.setattr(coulomb_compiled, "LAYOUT_ERROR", ValueError("no struct 'uint16_t'"))
    monkeypatch.setattr(coulomb_compiled, "AVAILABLE", False)
    with pytest.warns(RuntimeWarning, match="uint16_t"):
        env = coulomb_env()
    assert env.unwrapped.task._advance is not coulomb_compiled.advance


@pytest.mark.parametrize(
    ("option", "value", "message"),
    [
        ("integrator", mujoco.mjtIntegrator.mjINT_RK4, "not RK4"),
        ("cone", mujoco.mjtCone.mjCONE_PYRAMIDAL, "elliptic"),
        ("jacobian", mujoco.mjtJacobian.mjJAC_SPARSE, "dense"),
    ],
)
def test_the_compiled_step_refuses_an_option_changed_after_the_task_is_built(
    option, value, message
):
    """As the Python pass does at each step: RK4, a pyramidal cone or a sparse Jacobian set on
    the built task's model is a ``ValueError``, not a silent step."""
    env = coulomb_env()
    env.reset(seed=1)
    setattr(env.unwrapped.model.opt, option, value)
    with pytest.raises(ValueError, match=message):
        env.step(env.unwrapped.reference_action("expert"))


def test_the_compiled_pass_is_the_python_pass_on_one_state():
    """At one pressed state, the compiled pass writes the Python pass's forces, joint forces,
    accelerations and warm start (``contact_memory``), bit for bit, after as many sweeps."""
    env = pressed_state()
    model, data = env.unwrapped.model, env.unwrapped.data
    copies = [mujoco.MjData(model), mujoco.MjData(model)]
    for copy in copies:
        mujoco.mj_copyData(copy, model, data)
        mujoco.mj_forward(model, copy)
    python_sweeps = coulomb_pass.contact_pass(model, copies[0])
    compiled_sweeps = coulomb_compiled.contact_pass_at(model._address, copies[1]._address)
    assert python_sweeps == compiled_sweeps > 0
    for field in ("efc_force", "qfrc_constraint", "qacc", "userdata"):
        np.testing.assert_array_equal(getattr(copies[0], field), getattr(copies[1], field))


@pytest.mark.parametrize("robot", ["floating_peg", "arm"])
def test_the_compiled_step_runs_the_python_steps_episodes(robot):
    """The expert's episodes under Coulomb's contact, compiled and in Python: the same states,
    rewards and outcomes, bit for bit (the compiled loop with the pairs' broad phase)."""
    runs = {}
    for python in (False, True):
        env = coulomb_env(robot, python)
        unwrapped = env.unwrapped
        for seed in (20_000, 20_001):
            env.reset(seed=seed)
            states, terminated, truncated = [], False, False
            while not (terminated or truncated):
                _, reward, terminated, truncated, info = env.step(
                    unwrapped.reference_action("expert")
                )
                states.append((reward, info["failure"], unwrapped.data.qpos.copy()))
            runs.setdefault(python, []).append(states)
    for compiled, plain in zip(runs[False], runs[True], strict=True):
        assert len(compiled) == len(plain) > 5
        for (reward, failure, qpos), (reward_, failure_, qpos_) in zip(
            compiled, plain, strict=True
        ):
            assert (reward, failure) == (reward_, failure_)
            np.testing.assert_array_equal(qpos, qpos_)
