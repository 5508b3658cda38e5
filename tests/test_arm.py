"""The 7-DoF arm: the impedance law through J^T, gravity compensation, the null-space posture
term, torque limits, and the same env API as the floating peg."""

from __future__ import annotations

import gymnasium as gym
import mujoco
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env as gym_check_env
from stable_baselines3.common.env_checker import check_env as sb3_check_env

import envs
from envs import PegInHoleEnv
from envs.config import override
from envs.robots.arm import POSTURE

NO_CABLE = override(envs.TaskConfig(), {"tether_force": (0, 0)})


def _arm(**kwargs) -> PegInHoleEnv:
    env = PegInHoleEnv(mode="scratch", robot="arm", **kwargs)
    env.reset(seed=0)
    return env


def _tool_jacobian(env: PegInHoleEnv) -> np.ndarray:
    """The 6 x nv Jacobian of the controlled point (translation, then rotation)."""
    jacp, jacr = np.zeros((3, env.model.nv)), np.zeros((3, env.model.nv))
    mujoco.mj_jacSite(env.model, env.data, jacp, jacr, env.robot.control_id)
    return np.vstack((jacp, jacr))


def test_registered_id_and_checkers_pass():
    env = gym.make("PegInHoleArm-v3")
    assert env.unwrapped.robot.name == "arm" and env.unwrapped.mode == "residual"
    gym_check_env(env.unwrapped, skip_render_check=True)
    for mode in ("residual", "scratch"):
        sb3_check_env(PegInHoleEnv(mode=mode, robot="arm"), warn=True)


def test_joint_torques_are_j_transpose_of_the_impedance_force():
    """With gravity compensation and the rotational impedance switched off, the actuators' joint
    torques are ``J^T (K e + D e_dot)`` (the controlled point's Jacobian) to 1e-9, D critical for
    the operational-space inertia ``Lambda = (J M^-1 J^T)^-1`` along each principal axis."""
    env = _arm()
    model, data = env.model, env.data
    model.jnt_actgravcomp[:] = 0
    model.jnt_actfrclimited[:] = 0
    for name in ("r1", "r2", "r3"):
        model.actuator_biasprm[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, name)] = 0
    rng = np.random.default_rng(3)
    for k in range(5):
        data.qvel[:7] = rng.normal(0.0, 0.2, 7)
        eig, axes = env.action_to_stiffness(rng.uniform(-1, 1, 6), k)
        mujoco.mj_forward(model, data)
        reference, velocity = env.reference_path[k], env.reference_velocity[k]
        env.controller.apply(eig, axes, reference, velocity)
        mujoco.mj_forward(model, data)
        J = _tool_jacobian(env)[:3]
        Lambda = np.linalg.inv(J @ np.linalg.solve(_dense_mass(env), J.T))
        masses = 1.0 / np.einsum("ji,jk,ki->i", axes, np.linalg.inv(Lambda), axes)
        K = axes @ np.diag(eig) @ axes.T
        D = axes @ np.diag(2.0 * np.sqrt(eig * masses)) @ axes.T
        x = data.site_xpos[env.robot.control_id]
        force = K @ (reference - x) + D @ (velocity - J @ data.qvel)
        np.testing.assert_allclose(data.qfrc_actuator, J.T @ force, rtol=1e-9, atol=1e-9)


def _dense_mass(env: PegInHoleEnv) -> np.ndarray:
    M = np.zeros((env.model.nv, env.model.nv))
    mujoco.mj_fullM(env.model, env.data, M)
    return M


def test_gravity_compensated_arm_holds_its_pose_at_rest():
    """Reference at the tip, no cable, peg in free space: two seconds later the tip has moved
    less than 0.05 mm and the tool turned less than 1 mrad (gravity fully compensated, the
    null-space term does not push the tip)."""
    env = _arm(task=NO_CABLE)
    model, data = env.model, env.data
    hold = env.robot.tip.copy() + np.array([0.0, 0.0, 0.05])  # above the part
    data.qpos[:], data.qvel[:] = env.robot.place(hold, env.np_random)
    mujoco.mj_forward(model, data)
    data.xfrc_applied[:] = 0.0
    start = env.robot.tip.copy()
    env.controller.apply(np.full(3, 1000.0), np.eye(3), start, np.zeros(3))
    for _ in range(40):  # 2 s of control steps
        env.robot.before_physics()
        mujoco.mj_step(model, data, nstep=env.frame_skip)
    assert np.linalg.norm(env.robot.tip - start) < 5e-5
    assert np.linalg.norm(env.robot.tool_rotation()) < 1e-3


def test_null_space_torque_makes_no_tool_wrench():
    """The posture torque is orthogonal to every torque a tool wrench makes (``J^T W``), so its
    statically equivalent tool wrench ``J^+T tau`` is zero, while it does pull the elbow."""
    env = _arm()
    data = env.data
    rng = np.random.default_rng(0)
    for _ in range(5):
        data.qpos[:7] = POSTURE + rng.normal(0.0, 0.2, 7)
        data.qvel[:7] = rng.normal(0.0, 0.3, 7)
        mujoco.mj_forward(env.model, data)
        env.robot.before_physics()
        tau = data.qfrc_applied[:7].copy()
        J = _tool_jacobian(env)[:, :7]
        assert np.linalg.norm(tau) > 0.1
        wrench = np.linalg.pinv(J.T) @ tau
        assert np.abs(wrench).max() < 1e-9
        assert abs(J.T @ rng.normal(size=6) @ tau) < 1e-9


def test_joint_speed_is_reported_against_the_datasheet_limits():
    """``info["joint_speed_ratio"]`` is the fastest joint's |qdot| over its limit (2.175 rad/s for
    joints 1-4, 2.61 for 5-7) at the end of the step; the floating peg has none."""
    env = _arm()
    speeds = []
    for _ in range(10):
        _, _, _, _, info = env.step(env.reference_action("expert"))
        qdot = np.abs(env.data.qvel[:7])
        limit = np.array([2.175] * 4 + [2.61] * 3)
        assert info["joint_speed_ratio"] == pytest.approx(np.max(qdot / limit), rel=1e-12)
        speeds.append(info["joint_speed_ratio"])
    assert 0.0 < max(speeds) < 1.0
    peg = gym.make("PegInHole-v3").unwrapped
    peg.reset(seed=0)
    assert peg.step(np.zeros(6))[4]["joint_speed_ratio"] == 0.0


def test_torque_limits_are_never_exceeded_and_saturation_is_reported():
    """A reference 10 cm away at the stiffest gain asks for far more than the joints give:
    every physics step's actuator torque stays within its limit and ``info["torque_saturated"]``
    says MuJoCo clamped it; the expert's own episodes never saturate."""
    env = _arm(task=NO_CABLE)
    limit = env.robot.torque_limit
    far = env.robot.tip + np.array([0.1, 0.1, 0.0])
    env.controller.apply(np.full(3, 8000.0), np.eye(3), far, np.zeros(3))
    saturated = 0
    for _ in range(env.frame_skip):
        mujoco.mj_step(env.model, env.data)
        torque = env.robot.actuator_torque
        assert np.all(np.abs(torque) <= limit + 1e-9)
        saturated += bool(np.any(np.abs(torque) >= limit - 1e-9))
    assert saturated > 0
    env.reset(seed=0)
    env.reference_path[:] += np.array([0.1, 0.1, 0.0])  # the same, through step() (moved in place)
    _, _, _, _, info = env.step(env.stiffness_to_action(np.eye(3) * 8000.0))
    assert info["torque_saturated"]
    env = _arm()
    while True:
        _, _, terminated, truncated, info = env.step(env.reference_action("expert"))
        assert not info["torque_saturated"]
        if terminated or truncated:
            break


def test_null_space_torque_outside_the_clamp_is_a_fraction_of_a_percent_of_the_limits():
    """The posture torque goes through ``qfrc_applied``, outside MuJoCo's actuator clamp: over
    random full-authority episodes it stays below 1% of every joint's limit (0.6% measured over
    30 episodes), so a saturated joint's total torque can pass its limit by no more than that."""
    env = gym.make("PegInHole-v3", robot="arm", mode="scratch").unwrapped
    rng = np.random.default_rng(0)
    limit = env.robot.torque_limit
    env.reset(seed=7)
    largest = 0.0
    for _ in range(8):
        while True:
            _, _, terminated, truncated, _ = env.step(rng.uniform(-1, 1, 6))
            largest = max(largest, float(np.max(np.abs(env.data.qfrc_applied[:7]) / limit)))
            if terminated or truncated:
                break
        env.reset()
    assert 0.0 < largest < 0.01


def test_same_seed_same_episode_on_the_arm():
    a, b = _arm(), _arm()
    for _ in range(10):
        action = a.reference_action("expert")
        obs_a, *_ = a.step(action)
        obs_b, *_ = b.step(action)
        np.testing.assert_array_equal(obs_a, obs_b)


@pytest.mark.parametrize("robot", ["floating_peg", "arm"])
def test_episode_is_the_same_whatever_the_robot(robot):
    """The episode (part, cable, demonstration) is drawn from the seed, not from the robot."""
    floating = PegInHoleEnv(robot="floating_peg")
    other = PegInHoleEnv(robot=robot)
    floating.reset(seed=7)
    other.reset(seed=7)
    np.testing.assert_array_equal(floating.episode.hole_position, other.episode.hole_position)
    np.testing.assert_array_equal(floating.episode.reference, other.episode.reference)


def test_rgb_array_shows_the_arm():
    env = gym.make("PegInHoleArm-v3", render_mode="rgb_array", width=160, height=120)
    env.reset(seed=0)
    frame = env.render()
    assert frame.shape == (120, 160, 3) and frame.std() > 5
    env.close()


def test_the_arm_reference_moves_within_the_control_step():
    """The arm's controller adds the inertia feedforward ``Lambda xddot_ref`` and moves the
    reference at its velocity after every physics step (as a real torque controller interpolates
    it); the floating peg holds the reference over the control step."""
    env = _arm()
    k = 10
    for _ in range(k):
        env.step(env.reference_action("expert"))
    eig, axes = env.action_to_stiffness(env.reference_action("expert"), k)
    reference, velocity = env.reference_path[k], env.reference_velocity[k]
    acceleration = env.reference_acceleration[k]  # the arm's env passes the feedforward's
    env.controller.apply(eig, axes, reference, velocity, acceleration)
    start = env.controller.ctrl.copy()
    inverse = env.robot.inverse_inertia()
    feedforward = np.linalg.solve(inverse, acceleration)
    damping = env.controller.damping
    expected = axes.T @ reference + damping / eig * (axes.T @ velocity) + axes.T @ feedforward / eig
    np.testing.assert_allclose(start, expected, rtol=1e-12, atol=1e-12)
    outcome = env.task.advance(
        env.frame_skip,
        env.robot.tip,
        env.robot.actuator_torque,
        env.robot.torque_limit,
        env.controller.ctrl,
        env.controller.ctrl_step,
    )
    dt = env.model.opt.timestep
    np.testing.assert_allclose(
        env.controller.ctrl, start + outcome.substeps * dt * (axes.T @ velocity), atol=1e-12
    )
    floating = PegInHoleEnv(mode="scratch")
    floating.reset(seed=0)
    assert floating.controller.ctrl_step.size == 0 and floating.reference_acceleration is None
