"""The peg-in-hole env: API, physics of the impedance law, modes, seeding, bad input."""

from __future__ import annotations

import re

import gymnasium as gym
import mujoco
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env as gym_check_env
from stable_baselines3.common.env_checker import check_env as sb3_check_env
from stable_baselines3.common.vec_env import SubprocVecEnv

import envs
from envs import PegInHoleEnv
from envs.stiffness import MODES

MODE_IDS = {
    "residual": "PegInHoleResidual-v0",
    "prior": "PegInHolePrior-v0",
    "scratch": "PegInHoleScratch-v0",
    "diagonal": "PegInHoleDiagonal-v0",
}


@pytest.mark.parametrize("mode", MODES)
def test_gymnasium_and_sb3_checkers_pass(mode):
    env = gym.make("PegInHole-v0", mode=mode)
    gym_check_env(env.unwrapped, skip_render_check=True)
    sb3_check_env(PegInHoleEnv(mode=mode), warn=True)


def test_ids_are_registered_with_modes():
    assert set(envs.ENV_IDS) >= {"PegInHole-v0", *MODE_IDS.values()}
    assert gym.make("PegInHole-v0").unwrapped.mode == "residual"
    for mode, env_id in MODE_IDS.items():
        env = gym.make(env_id)
        assert env.unwrapped.mode == mode
        assert env.spec.max_episode_steps == envs.MAX_EPISODE_STEPS == env.unwrapped.n_steps


def test_conventions_of_gymnasium_mujoco_envs():
    env = gym.make("PegInHole-v0").unwrapped
    assert isinstance(env.model, mujoco.MjModel) and isinstance(env.data, mujoco.MjData)
    assert env.frame_skip == 25 and env.dt == pytest.approx(0.05)
    assert env.model.opt.integrator == mujoco.mjtIntegrator.mjINT_IMPLICITFAST


def _documented_obs_size(prior_modes: bool) -> int:
    rows = re.findall(r"^\s*\| (\d+)(?:-(\d+))? \|", PegInHoleEnv.__doc__, flags=re.M)
    ends = [int(b or a) for a, b in rows]
    return (max(ends) if prior_modes else 24) + 1


@pytest.mark.parametrize("mode", MODES)
def test_docstring_matches_spaces(mode):
    env = PegInHoleEnv(mode=mode)
    sees_prior = mode in ("residual", "prior")
    assert env.observation_space.shape == (_documented_obs_size(sees_prior),)
    expected_action = {"residual": 6, "prior": 6, "scratch": 6, "diagonal": 3}[mode]
    assert env.action_space.shape == (expected_action,)
    assert PegInHoleEnv(mode="residual", residual_rotation=False).action_space.shape == (3,)
    assert f"``{mode}``" in PegInHoleEnv.__doc__


def _rollout(env, seed, actions):
    obs, _ = env.reset(seed=seed)
    trace = [obs]
    for action in actions:
        obs, reward, terminated, truncated, _ = env.step(action)
        trace.append(np.r_[obs, reward])
        if terminated or truncated:
            break
    return np.concatenate(trace)


def test_same_seed_same_episode():
    env = gym.make("PegInHoleScratch-v0")
    actions = np.random.default_rng(0).uniform(-1, 1, size=(50, 6))
    first = _rollout(env, 11, actions)
    np.testing.assert_array_equal(first, _rollout(env, 11, actions))
    assert not np.array_equal(first[:40], _rollout(env, 12, actions)[:40])


def test_episode_draws_do_not_depend_on_the_mode():
    """The same seed gives the same hole, subject and demonstration in every mode, so modes and
    baselines are compared on identical evaluation episodes."""
    draws = []
    for mode in MODES:
        env = PegInHoleEnv(mode=mode)
        env.reset(seed=5)
        e = env.episode
        draws.append(
            np.r_[
                e.hole_position,
                e.clearance,
                e.friction,
                e.prior_eigenvalues.ravel(),
                e.expert_eigenvalues.ravel(),
            ]
        )
    for other in draws[1:]:
        np.testing.assert_array_equal(draws[0], other)


def test_zero_residual_is_exactly_the_prior():
    env = PegInHoleEnv(mode="residual")
    env.reset(seed=3)
    for _ in range(10):
        _, _, _, _, info = env.step(np.zeros(6, dtype=np.float32))
        k = env._step - 1
        prior = (
            env.episode.prior_axes[k]
            @ np.diag(env.episode.prior_eigenvalues[k])
            @ env.episode.prior_axes[k].T
        )
        np.testing.assert_allclose(info["stiffness"], prior, rtol=1e-12)


def test_residual_scales_eigenvalues_by_exp_beta_a():
    env = PegInHoleEnv(mode="residual", residual_rotation=False, beta=0.7)
    env.reset(seed=3)
    action = np.array([1.0, -0.5, 0.25], dtype=np.float32)
    _, _, _, _, info = env.step(action)
    axes, eig = env.episode.prior_axes[0], env.episode.prior_eigenvalues[0]
    np.testing.assert_allclose(
        axes.T @ info["stiffness"] @ axes, np.diag(eig * np.exp(0.7 * action)), rtol=1e-6, atol=1e-9
    )


def test_native_actuators_give_the_analytic_impedance_force():
    """MuJoCo's actuator force equals K (x_ref - x) + D (xdot_ref - xdot) with D critically
    damped: D = V diag(2 sqrt(lambda m)) V^T."""
    env = PegInHoleEnv(mode="scratch")
    env.reset(seed=0)
    rng = np.random.default_rng(1)
    for _ in range(5):
        action = rng.uniform(-1, 1, 6)
        eig, axes = env.action_to_stiffness(action, env._step)
        env.data.qvel[:3] = rng.normal(0, 0.05, 3)
        env._apply_impedance(eig, axes, env._step)
        mujoco.mj_forward(env.model, env.data)
        K = axes @ np.diag(eig) @ axes.T
        D = axes @ np.diag(2 * np.sqrt(eig * env.mass)) @ axes.T
        x = env.data.site_xpos[env.tcp_id]
        x_ref = env.episode.reference[env._step]
        v_ref = env.episode.reference_velocity[env._step]
        expected = K @ (x_ref - x) + D @ (v_ref - env.data.qvel[:3])
        np.testing.assert_allclose(env.data.qfrc_actuator[:3], expected, rtol=1e-9, atol=1e-9)


def test_explicit_stability_bound_for_the_stiffest_gain():
    env = PegInHoleEnv()
    k_max = np.exp(env.eigen_range.log_max)
    omega = np.sqrt(k_max / env.mass)
    assert omega * env.model.opt.timestep < 0.2  # far inside the explicit bound of 2


def test_reward_terms_add_up_and_are_reported():
    env = gym.make("PegInHolePrior-v0")
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    for _ in range(50):
        _, reward, terminated, truncated, info = env.step(rng.uniform(-1, 1, 6))
        terms = {k: v for k, v in info.items() if k.startswith("reward_")}
        assert set(terms) == {
            "reward_progress",
            "reward_success",
            "reward_force",
            "reward_failure",
            "reward_prior",
        }
        assert reward == pytest.approx(sum(terms.values()), abs=1e-12)
        assert terms["reward_prior"] < 0
        if terminated or truncated:
            break


def test_prior_penalty_vanishes_at_the_prior():
    env = PegInHoleEnv(mode="prior")
    env.reset(seed=4)
    _, _, _, _, info = env.step(env.stiffness_to_action(env.prior_stiffness))
    assert info["reward_prior"] == pytest.approx(0.0, abs=1e-5)


def test_scratch_observation_carries_no_prior():
    residual, scratch = PegInHoleEnv(mode="residual"), PegInHoleEnv(mode="scratch")
    obs_r, _ = residual.reset(seed=2)
    obs_s, _ = scratch.reset(seed=2)
    assert obs_s.shape == (25,)
    np.testing.assert_array_equal(obs_s[:19], obs_r[:19])  # the same physics state


def test_nan_action_raises_and_out_of_range_is_clipped():
    env = PegInHoleEnv(mode="scratch")
    env.reset(seed=0)
    with pytest.raises(ValueError, match="action must be finite"):
        env.step(np.array([np.nan, 0, 0, 0, 0, 0]))
    a, b = PegInHoleEnv(mode="scratch"), PegInHoleEnv(mode="scratch")
    a.reset(seed=1)
    b.reset(seed=1)
    big = np.array([5.0, -7.0, 3.0, 2.0, -2.0, 9.0])
    np.testing.assert_array_equal(a.step(big)[0], b.step(np.clip(big, -1, 1))[0])


@pytest.mark.parametrize(
    ("kwargs", "fragment"),
    [
        ({"mode": "bogus"}, "mode"),
        ({"stiffness_range": (10.0, 5.0)}, "stiffness_range"),
        ({"beta": -1.0}, "beta"),
        ({"frame_skip": 0}, "frame_skip"),
        ({"render_mode": "human"}, "render_mode"),
    ],
)
def test_bad_constructor_arguments(kwargs, fragment):
    with pytest.raises(ValueError, match=fragment):
        PegInHoleEnv(**kwargs)


def test_task_config_validation():
    with pytest.raises(ValueError, match="hole_offset"):
        envs.TaskConfig(hole_offset=(3e-3, 1e-3))
    with pytest.raises(ValueError, match="subjects"):
        envs.TaskConfig(subjects=("Z",))
    with pytest.raises(ValueError, match="force_limit"):
        envs.TaskConfig(force_limit=float("nan"))


def test_physics_blow_up_truncates_with_flag_and_finite_observation():
    env = PegInHoleEnv(mode="scratch")
    env.reset(seed=0)
    env.data.qvel[:] = 1e12  # beyond MuJoCo's limits: it warns and resets
    obs, reward, terminated, truncated, info = env.step(np.zeros(6))
    assert truncated and info["physics_unstable"]
    assert np.all(np.isfinite(obs)) and np.isfinite(reward)


def test_success_and_failure_come_from_physics():
    env = PegInHoleEnv(mode="scratch")
    outcomes = set()
    for seed in range(6):
        env.reset(seed=seed)
        for _ in range(env.n_steps):
            obs, _, terminated, truncated, info = env.step(
                env.stiffness_to_action(np.diag([300.0, 300.0, 3000.0]))
            )
            if terminated or truncated:
                break
        if info["is_success"]:
            assert info["depth"] >= env.task.success_depth
            outcomes.add("success")
    assert "success" in outcomes
    env.reset(seed=0)
    for _ in range(env.n_steps):  # very stiff laterally: the chamfer contact exceeds the limit
        _, _, terminated, truncated, info = env.step(env.stiffness_to_action(np.eye(3) * 8000.0))
        if terminated or truncated:
            break
    assert info["failure"] == "force" and info["contact_force"] > env.task.force_limit


def test_vectorised_sync_async_and_subproc():
    for mode in ("sync", "async"):
        vec = gym.make_vec("PegInHole-v0", num_envs=2, vectorization_mode=mode)
        obs, _ = vec.reset(seed=0)
        assert obs.shape == (2, 37)
        for _ in range(3):
            obs, reward, *_ = vec.step(vec.action_space.sample())
        assert np.all(np.isfinite(obs))
        vec.close()
    # "envs:<id>" makes the worker import envs (and so register the ids) itself
    sub = SubprocVecEnv([lambda: gym.make("envs:PegInHoleScratch-v0")] * 2)
    sub.reset()
    obs, *_ = sub.step(np.zeros((2, 6), dtype=np.float32))
    assert obs.shape == (2, 25)
    sub.close()


def test_rgb_array_render_draws_the_ellipsoid():
    env = gym.make("PegInHole-v0", render_mode="rgb_array", width=160, height=120)
    env.reset(seed=0)
    try:
        frame = env.render()
    except Exception as error:  # no EGL/OSMesa: the set-up installs one; say what is missing
        pytest.fail(f"offscreen rendering failed (MUJOCO_GL backend missing?): {error}")
    assert frame.shape == (120, 160, 3) and frame.dtype == np.uint8
    assert frame.std() > 5  # not a blank image
    env.close()


@pytest.mark.slow
def test_hundred_thousand_random_steps_no_nan_no_memory_growth():
    import resource

    rng = np.random.default_rng(0)
    total = 0
    rss = []
    for mode in MODES:
        env = PegInHoleEnv(mode=mode)
        env.reset(seed=int(rng.integers(1 << 30)))
        while total < 25_000 * (MODES.index(mode) + 1):
            obs, reward, terminated, truncated, _ = env.step(env.action_space.sample())
            assert np.all(np.isfinite(obs)) and np.isfinite(reward)
            total += 1
            if terminated or truncated:
                env.reset()
            if total % 10_000 == 0:
                rss.append(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss)
    assert total == 100_000
    assert rss[-1] - rss[1] < 50_000  # kB: no growth beyond noise after warm-up
