"""Coulomb's contact's warm start (``contact_memory``): the last step's contact forces kept in
``mjData.userdata`` and found again, on synthetic contacts and in the task."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from envs.tasks.peg_in_hole import contact_memory, coulomb_pass
from tests.conftest import coulomb_env, pressed_state


def frame_of(normal: np.ndarray, turn: float) -> np.ndarray:
    """A contact frame (normal, then two tangents, row-major) with its tangents turned by ``turn``
    about the normal."""
    normal = normal / np.linalg.norm(normal)
    helper = np.eye(3)[np.argmin(np.abs(normal))]
    first = np.cross(normal, helper)
    first /= np.linalg.norm(first)
    second = np.cross(normal, first)
    c, s = np.cos(turn), np.sin(turn)
    return np.concatenate((normal, c * first + s * second, -s * first + c * second))


def one_contact(position, frame, force=(0.0, 0.0, 0.0), geoms=(3, 7)):
    return (
        np.array(force, float),
        np.array([0]),
        np.array([geoms], np.int64),
        np.array([position], float),
        np.array([frame], float),
    )


vectors = st.lists(st.floats(-1.0, 1.0), min_size=3, max_size=3).filter(
    lambda v: np.linalg.norm(v) > 0.1
)


@settings(max_examples=50, deadline=None)
@given(
    normal=vectors,
    turn=st.floats(0.0, 2 * np.pi),
    press=st.floats(0.0, 20.0),
    friction=st.lists(st.floats(-5.0, 5.0), min_size=2, max_size=2),
)
def test_a_contact_found_again_starts_from_its_force_its_friction_on_its_new_tangents(
    normal, turn, press, friction
):
    """The friction is kept as a vector in the world: a contact whose tangents turned about its
    normal between the steps starts with the same friction vector, the same normal force."""
    memory = np.zeros(contact_memory.SIZE)
    before = frame_of(np.array(normal), 0.0)
    contact_memory.remember(*one_contact([0.01, 0.0, 0.02], before, (press, *friction)), memory)
    force, rows, geoms, positions, frames = one_contact(
        [0.0104, 0.0, 0.02], frame_of(np.array(normal), turn)
    )
    assert contact_memory.recall(force, rows, geoms, positions, frames, memory) == 1
    assert force[0] == press
    world = friction[0] * before[3:6] + friction[1] * before[6:9]
    np.testing.assert_allclose(
        force[1] * frames[0, 3:6] + force[2] * frames[0, 6:9], world, atol=1e-12
    )


@pytest.mark.parametrize(
    ("position", "geoms"),
    [([0.0111, 0.0, 0.02], (3, 7)), ([0.01, 0.0, 0.02], (3, 8)), ([0.01, 0.0, 0.02], (7, 3))],
)
def test_a_contact_farther_than_the_radius_or_between_other_geoms_starts_from_the_solvers(
    position, geoms
):
    memory = np.zeros(contact_memory.SIZE)
    frame = frame_of(np.array([0.0, 0.0, 1.0]), 0.0)
    contact_memory.remember(*one_contact([0.01, 0.0, 0.02], frame, (5.0, 1.0, 0.0)), memory)
    force, *rest = one_contact(position, frame, (2.0, 0.5, 0.5), geoms)
    assert contact_memory.recall(force, *rest, memory) == 0
    np.testing.assert_array_equal(force, [2.0, 0.5, 0.5])


def test_the_nearest_contact_of_the_same_geoms_is_taken_and_no_more_than_the_memory_holds():
    memory = np.zeros(contact_memory.SIZE)
    frame = frame_of(np.array([0.0, 0.0, 1.0]), 0.0)
    count = contact_memory.CONTACTS + 5
    force = np.zeros(3 * count)
    force[::3] = np.arange(count) + 1.0  # contact k presses k + 1 N
    rows = 3 * np.arange(count)
    positions = np.zeros((count, 3))
    positions[:, 0] = 1e-3 * np.arange(count)  # 1 mm apart, along x
    contact_memory.remember(
        force, rows, np.tile([3, 7], (count, 1)), positions, np.tile(frame, (count, 1)), memory
    )
    assert memory[0] == contact_memory.CONTACTS
    again, *rest = one_contact([2.4e-3, 0.0, 0.0], frame)  # nearer the third than the fourth
    assert contact_memory.recall(again, *rest, memory) == 1
    assert again[0] == 3.0


def test_a_step_without_contacts_forgets_the_last_ones():
    memory = np.zeros(contact_memory.SIZE)
    frame = frame_of(np.array([0.0, 0.0, 1.0]), 0.0)
    contact_memory.remember(*one_contact([0.0, 0.0, 0.0], frame, (5.0, 0.0, 0.0)), memory)
    contact_memory.forget(memory)
    force, *rest = one_contact([0.0, 0.0, 0.0], frame, (1.0, 0.0, 0.0))
    assert contact_memory.recall(force, *rest, memory) == 0
    assert force[0] == 1.0


def test_with_no_room_in_the_model_nothing_is_kept_or_recalled():
    memory = np.empty(0)
    frame = frame_of(np.array([0.0, 0.0, 1.0]), 0.0)
    contact_memory.remember(*one_contact([0.0, 0.0, 0.0], frame, (5.0, 0.0, 0.0)), memory)
    contact_memory.forget(memory)
    force, *rest = one_contact([0.0, 0.0, 0.0], frame, (1.0, 0.0, 0.0))
    assert contact_memory.recall(force, *rest, memory) == 0
    model = mujoco.MjModel.from_xml_string("<mujoco/>")
    assert contact_memory.memory_of(model, mujoco.MjData(model)).size == 0


@pytest.mark.parametrize("robot", ["floating_peg", "arm"])
def test_the_task_keeps_its_last_steps_contacts_and_a_reset_forgets_them(robot):
    env = pressed_state(robot)
    model, data = env.unwrapped.model, env.unwrapped.data
    assert model.nuserdata >= contact_memory.SIZE
    sliding = (data.contact.dim == 3) & (data.contact.efc_address >= 0)
    assert data.userdata[0] == sliding.sum()
    env.reset(seed=5)
    assert not data.userdata.any()


@pytest.mark.parametrize("robot", ["floating_peg", "arm"])
def test_a_state_started_from_its_own_solution_takes_one_sweep(robot):
    """The warm start from the forces a state ended with: the same state solved again stops at the
    first sweep, on the forces it ended with but for what one sweep moves (about 1 mN, where more
    contacts press a face than it takes to hold it and their split is free). The state: the first
    of the expert's pressed ones whose cold start (from MuJoCo's forces) takes several sweeps."""
    env = pressed_state(robot)
    model, data = env.unwrapped.model, env.unwrapped.data
    state = mujoco.MjData(model)
    for _ in range(40):
        mujoco.mj_copyData(state, model, data)
        state.userdata[:] = 0.0
        mujoco.mj_forward(model, state)
        cold = coulomb_pass.contact_pass(model, state)
        if cold >= 3:
            break
        env.step(env.unwrapped.reference_action("expert"))
    assert cold >= 3
    solved = state.efc_force.copy()
    mujoco.mj_forward(model, state)  # the same state, MuJoCo's forces again, the memory kept
    assert coulomb_pass.contact_pass(model, state) == 1
    np.testing.assert_allclose(state.efc_force, solved, atol=5e-3)


def test_the_same_seed_gives_the_same_episode_after_other_episodes():
    """The memory lives in the data: an episode replayed after others is the same, bit for bit."""
    env = coulomb_env()
    unwrapped = env.unwrapped

    def episode(seed: int) -> list[np.ndarray]:
        env.reset(seed=seed)
        states, done = [], False
        while not done:
            _, _, terminated, truncated, _ = env.step(unwrapped.reference_action("expert"))
            states.append(unwrapped.data.qpos.copy())
            done = terminated or truncated
        return states

    first = episode(20_003)
    episode(20_004)
    for a, b in zip(first, episode(20_003), strict=True):
        np.testing.assert_array_equal(a, b)
