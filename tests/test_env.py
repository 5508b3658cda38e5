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
from envs import PegInHoleEnv, kernels, physics_loop
from envs.config import PriorConfig, override
from envs.episode_stream import EPISODES_PER_DRAW
from envs.modes import MODES
from envs.observation import (
    AXIAL_FORCE,
    OBSERVATION_STRUCTURE,
    PHASE,
    PRIOR,
    START,
    WRENCH,
    observation_size,
    observation_structure,
)
from envs.schedules import CONSTANT_SOURCES, STIFFNESS_SOURCES
from envs.tasks.peg_in_hole import sample_episode, sample_episodes
from human_prior.metrics import spd_log

MODE_IDS = {
    "residual": "PegInHoleResidual-v3",
    "prior": "PegInHolePrior-v3",
    "scratch": "PegInHoleScratch-v3",
    "diagonal": "PegInHoleDiagonal-v3",
}


@pytest.mark.parametrize("mode", MODES)
def test_gymnasium_and_sb3_checkers_pass(mode):
    env = gym.make("PegInHole-v3", mode=mode)
    gym_check_env(env.unwrapped, skip_render_check=True)
    sb3_check_env(PegInHoleEnv(mode=mode), warn=True)


def test_ids_are_registered_and_the_env_owns_its_time_limit():
    assert set(envs.ENV_IDS) >= {"PegInHole-v3", *MODE_IDS.values()}
    assert gym.make("PegInHole-v3").unwrapped.mode == "residual"
    for mode, env_id in MODE_IDS.items():
        env = gym.make(env_id)
        assert env.unwrapped.mode == mode
        assert env.spec.max_episode_steps is None  # no TimeLimit wrapper: one owner of the limit
    short = gym.make("PegInHole-v3", task=envs.TaskConfig(episode_seconds=0.5))
    short.reset(seed=0)
    steps = 0
    while True:
        _, _, terminated, truncated, info = short.step(np.zeros(6, dtype=np.float32))
        steps += 1
        if terminated or truncated:
            break
    assert steps == 10 and truncated and info["timeout"]


def test_conventions_of_gymnasium_mujoco_envs():
    env = gym.make("PegInHole-v3").unwrapped
    assert isinstance(env.model, mujoco.MjModel) and isinstance(env.data, mujoco.MjData)
    assert env.frame_skip == 16 and env.dt == pytest.approx(0.05)
    assert env.model.opt.integrator == mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    halved = PegInHoleEnv(physics_timestep=0.001)
    assert halved.frame_skip == 50 and halved.dt == pytest.approx(0.05)


def test_docstring_table_and_kernel_follow_the_observation_structure():
    """One layout: the docstring's rows, the kernel's writes and the structure's order agree."""
    rows = re.findall(r"^\s*\| (\d+)(?:-(\d+))? \|", PegInHoleEnv.__doc__, flags=re.M)
    fields = [(START[name], START[name] + size - 1) for name, size in OBSERVATION_STRUCTURE.items()]
    assert [(int(a), int(b or a)) for a, b in rows] == fields
    tip = np.array([1.0, 2.0, 3.0])
    out = np.zeros(observation_size(True))
    log_eigenvalues = np.array([0.5, 0.25, 0.125])
    kernels.observation(
        tip, np.zeros(3), np.array([4.0, 5.0, 6.0]), np.array([7.0, 8.0, 9.0]),
        np.arange(10.0, 16.0), np.zeros(6), tip + np.array([16.0, 17.0, 18.0]), 0.5,
        np.exp(log_eigenvalues), np.eye(3), np.arange(100.0, 112.0), out,
    )  # fmt: skip

    def field(name):
        return out[START[name] : START[name] + OBSERVATION_STRUCTURE[name]]

    np.testing.assert_array_equal(field("tip_position"), tip)
    np.testing.assert_array_equal(field("tip_velocity"), [4.0, 5.0, 6.0])
    np.testing.assert_array_equal(field("tool_rotation"), [7.0, 8.0, 9.0])
    np.testing.assert_array_equal(field("wrench"), np.arange(10.0, 16.0))
    assert out[AXIAL_FORCE] == 12.0  # the wrench's z force
    np.testing.assert_array_equal(field("reference_error"), [16.0, 17.0, 18.0])
    assert out[PHASE] == 0.5
    np.testing.assert_allclose(field("log_stiffness"), [0.5, 0, 0, 0.25, 0, 0.125], atol=1e-15)
    np.testing.assert_array_equal(
        np.r_[field("prior_log_eigenvalues"), field("prior_axes")], np.arange(100.0, 112.0)
    )


@pytest.mark.parametrize("mode", MODES)
def test_docstring_matches_spaces(mode):
    env = PegInHoleEnv(mode=mode)
    sees_prior = mode in ("residual", "prior")
    assert env.observation_space.shape == (observation_size(sees_prior),)
    assert env.observation_structure == observation_structure(sees_prior)
    assert sum(env.observation_structure.values()) == env.observation_space.shape[0]
    expected_action = {"residual": 6, "prior": 6, "scratch": 6, "diagonal": 3}[mode]
    assert env.action_space.shape == (expected_action,)
    assert PegInHoleEnv(
        mode="residual", residual_parameterization="eigen", residual_rotation=False
    ).action_space.shape == (3,)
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
    env = gym.make("PegInHoleScratch-v3")
    actions = np.random.default_rng(0).uniform(-1, 1, size=(50, 6))
    first = _rollout(env, 11, actions)
    np.testing.assert_array_equal(first, _rollout(env, 11, actions))
    assert not np.array_equal(first[:40], _rollout(env, 12, actions)[:40])


def _episode_values(episode) -> np.ndarray:
    return np.r_[
        episode.hole_position,
        episode.hole_tilt,
        episode.tether_force,
        episode.clearance,
        episode.joint_friction,
        episode.partner_seed,
        episode.reference.ravel(),
        episode.reference_velocity.ravel(),
        episode.prior.eigenvalues.ravel(),
        episode.prior.axes.ravel(),
        episode.expert.matrices.ravel(),
    ]


def test_episode_k_is_the_kth_single_draw_from_the_seed_whatever_draws_from_np_random():
    """The env draws up to EPISODES_PER_DRAW episodes at a time from a copy of its generator, yet
    episode k after ``reset(seed=s)`` is the k-th of single draws from ``default_rng(s)``: a draw
    from ``np_random`` or a state restored in between moves nothing (the episodes come from the
    copy), and a reseed starts the stream again."""
    env = PegInHoleEnv()
    config = env.task_config
    single = np.random.default_rng(4)  # what reset(seed=4) seeds, drawn one episode at a time

    def check():
        one = sample_episode(single, config, env.dt, env.n_steps)
        np.testing.assert_allclose(_episode_values(env.episode), _episode_values(one), rtol=1e-12)
        assert env.episode.subject == one.subject

    env.reset(seed=4)
    # The env's generator moved to a stream of its own: its draws are not the episode's draws.
    assert env.np_random.uniform() != np.random.default_rng(4).uniform()
    check()
    for i in range(40):  # crosses batch boundaries
        if i == 5:  # someone draws from the env's generator between resets
            env.np_random.uniform()
        if i == 8:
            saved = env.np_random.bit_generator.state
        if i == 12:  # and restores an earlier state in place
            env.np_random.bit_generator.state = saved
        if i == 30:
            env.reset(seed=9)
            single = np.random.default_rng(9)
        else:
            env.reset()
        check()
    assert EPISODES_PER_DRAW < 18


def test_a_new_stream_draws_one_episode_then_a_batch(monkeypatch):
    """Evaluation reseeds every episode, so a new stream draws one episode (no unused
    demonstrations); training's unseeded resets then take them EPISODES_PER_DRAW at a time."""
    counts = []

    def counting(config, rng, dt, n_steps, count):
        counts.append(count)
        return sample_episodes(rng, config, dt, n_steps, count)

    monkeypatch.setattr(envs.TaskConfig, "sample_episodes", counting)
    env = PegInHoleEnv()
    env.reset(seed=1)
    env.reset(seed=2)
    for _ in range(EPISODES_PER_DRAW + 1):
        env.reset()
    assert counts == [1, 1, EPISODES_PER_DRAW, EPISODES_PER_DRAW]


def test_episodes_are_those_of_the_code_before_batched_draws():
    """Values pinned from the code that drew one episode per reset (commit 4ccea04), with that
    code's push lean (``v2`` maps the same uniform draw to a larger lean)."""
    env = PegInHoleEnv(task=override(envs.TaskConfig(), {"strategy.push_lean": (0.06, 0.14)}))
    env.reset(seed=123)
    pinned = {
        0: (0.005470555897444305, 0.0012983407583362866, 0.45663502208459583, 2618.3572491312893,
            -171.5869180313695, "C", 3990130875961256108),
        17: (0.013233901131852827, -0.0006874464362214997, 0.4573947980797621, 1395.2261698017132,
             -85.39977942249318, "D", 2812576182142882840),
    }  # fmt: skip
    for i in range(18):
        if i in pinned:
            e = env.episode
            *numbers, subject, partner = pinned[i]
            measured = (
                e.part_height, e.hole_position[0], e.strategy.touch_time,
                e.prior.eigenvalues[10, 0], e.expert.matrix(20)[0, 1],
            )  # fmt: skip
            np.testing.assert_allclose(measured, numbers, rtol=1e-12)
            assert (e.subject, e.partner_seed) == (subject, partner)
        env.reset()


def test_a_batch_of_episodes_leaves_the_generator_where_single_draws_do():
    config = envs.TaskConfig().with_robot_gain(1.9, "floating_peg")
    batch_rng, single_rng = np.random.default_rng(3), np.random.default_rng(3)
    batch = sample_episodes(batch_rng, config, 0.05, 50, 5)
    singles = [sample_episode(single_rng, config, 0.05, 50) for _ in range(5)]
    assert batch_rng.bit_generator.state == single_rng.bit_generator.state
    for one, drawn in zip(singles, batch, strict=True):
        np.testing.assert_allclose(_episode_values(drawn), _episode_values(one), rtol=1e-12)


def _draws(env: PegInHoleEnv) -> np.ndarray:
    e = env.episode
    return np.r_[
        e.hole_position,
        e.hole_tilt,
        e.tether_force,
        e.clearance,
        e.joint_friction,
        e.reference.ravel(),
        e.prior.eigenvalues.ravel(),
        e.expert.matrices.ravel(),
        env.data.qpos,
    ]


def test_episode_draws_do_not_depend_on_the_mode_or_the_stiffness_source():
    """The same seed gives the same part, cable, operator and demonstration in every mode and for
    every control, so all of them are compared on identical evaluation episodes."""
    draws = []
    for mode in MODES:
        for source in STIFFNESS_SOURCES:
            constant = np.diag([900.0, 700.0, 2500.0]) if source in CONSTANT_SOURCES else None
            env = PegInHoleEnv(mode=mode, stiffness_source=source, constant_stiffness=constant)
            env.reset(seed=5)
            draws.append(_draws(env))
    for other in draws[1:]:
        np.testing.assert_array_equal(draws[0], other)


def test_controls_replace_the_schedules_not_the_episode():
    own, shuffled, mean = (PegInHoleEnv(mode="scratch", stiffness_source=s) for s in STIFFNESS)
    for env in (own, shuffled, mean):
        env.reset(seed=8)
    np.testing.assert_array_equal(shuffled.own_expert_stiffness, own.expert_stiffness)
    assert not np.allclose(shuffled.expert_stiffness, own.expert_stiffness)
    assert not np.allclose(shuffled.prior_stiffness, own.prior_stiffness)
    first_mean = mean.expert_stiffness
    mean.reset(seed=9)  # another episode, the same population mean
    np.testing.assert_array_equal(mean.expert_stiffness, first_mean)
    np.testing.assert_array_equal(shuffled.reference_path, own.reference_path)


STIFFNESS = ("own", "shuffled", "mean")


def test_a_constant_prior_is_the_residuals_base_at_every_step():
    """``stiffness_source="constant"``: ``a = 0`` commands the constant at every step, the
    observation shows it, the expert stays the episode's own; the constant is checked."""
    constant = np.array([[900.0, 150.0, 0.0], [150.0, 700.0, 40.0], [0.0, 40.0, 2500.0]])
    env = PegInHoleEnv(mode="residual", stiffness_source="constant", constant_stiffness=constant)
    own = PegInHoleEnv(mode="residual")
    first, _ = env.reset(seed=6)
    own.reset(seed=6)
    np.testing.assert_array_equal(env.expert_stiffness, own.expert_stiffness)
    for _ in range(5):
        obs, _, _, _, info = env.step(np.zeros(6))
        np.testing.assert_allclose(info["stiffness"], constant, rtol=1e-12, atol=1e-9)
        np.testing.assert_allclose(env.prior_stiffness, constant, rtol=1e-12, atol=1e-9)
        np.testing.assert_array_equal(obs[PRIOR:], first[PRIOR:])  # no time basis, no episode
    assert env.config.prior.constant_stiffness == tuple(map(tuple, constant))
    with pytest.raises(ValueError, match="prior.constant_stiffness must be given exactly when"):
        PegInHoleEnv(stiffness_source="constant")
    with pytest.raises(ValueError, match="prior.constant_stiffness must be given exactly when"):
        PegInHoleEnv(constant_stiffness=constant)
    with pytest.raises(ValueError, match="constant_stiffness must be symmetric positive definite"):
        PegInHoleEnv(stiffness_source="constant", constant_stiffness=-constant)
    with pytest.raises(ValueError, match="constant_stiffness must be a finite 3x3"):
        PegInHoleEnv(stiffness_source="constant", constant_stiffness=np.eye(2))
    with pytest.raises(ValueError, match="constant_stiffness must be a finite 3x3"):
        PegInHoleEnv(stiffness_source="constant", constant_stiffness=[[1.0, 2.0], [3.0]])
    lopsided = constant + np.triu(np.full((3, 3), 1e-3), 1)
    with pytest.raises(ValueError, match=r"constant_stiffness must be symmetric, got"):
        PegInHoleEnv(stiffness_source="constant", constant_stiffness=lopsided)
    held = PriorConfig("constant", constant_stiffness=constant).constant_stiffness
    assert held == tuple(map(tuple, constant.tolist())) and isinstance(held[0][0], float)


def test_flattened_and_recentred_priors_split_the_human_schedule_into_level_and_shape():
    """``"flattened"``: the own ``K_hat``'s log-Euclidean time-average at every step;
    ``"recentred"``: its time course on the constant's level, so that its log-mean is the
    constant's and its deviations from the mean are the own prior's; ``a = 0`` commands either,
    and the expert stays the episode's own."""
    constant = np.array([[900.0, 150.0, 0.0], [150.0, 700.0, 40.0], [0.0, 40.0, 2500.0]])
    own = PegInHoleEnv(mode="residual")
    flat = PegInHoleEnv(mode="residual", stiffness_source="flattened")
    moved = PegInHoleEnv(mode="residual", stiffness_source="recentred", constant_stiffness=constant)
    for env in (own, flat, moved):
        env.reset(seed=11)
    logs = {
        name: spd_log(np.array([e.prior_schedule.matrix(k) for k in range(e.n_steps + 1)]))
        for name, e in (("own", own), ("flat", flat), ("moved", moved))
    }
    own_mean = logs["own"].mean(axis=0)
    np.testing.assert_allclose(
        logs["flat"], np.broadcast_to(own_mean, logs["flat"].shape), atol=1e-9
    )
    np.testing.assert_allclose(logs["moved"].mean(axis=0), spd_log(constant), atol=1e-9)
    np.testing.assert_allclose(
        logs["moved"] - logs["moved"].mean(axis=0), logs["own"] - own_mean, atol=1e-9
    )
    assert np.ptp(logs["own"][:, 2, 2]) > 0.1  # the own prior has a time course to move
    for env in (flat, moved):
        np.testing.assert_array_equal(env.expert_stiffness, own.expert_stiffness)
        _, _, _, _, info = env.step(np.zeros(6))
        np.testing.assert_allclose(info["stiffness"], env.prior_schedule.matrix(0), rtol=1e-9)
    with pytest.raises(ValueError, match="prior.constant_stiffness must be given exactly when"):
        PegInHoleEnv(stiffness_source="recentred")
    with pytest.raises(ValueError, match="prior.constant_stiffness must be given exactly when"):
        PegInHoleEnv(stiffness_source="flattened", constant_stiffness=constant)


def test_the_mean_time_course_on_a_constant_is_the_same_for_every_episode():
    """``"recentred-mean"``: the population mean's ``K_hat`` time course on the constant's level
    (the information control of ``"recentred"``): its log-mean is the constant's, its deviations
    the mean prior's, and it is the same schedule in every episode, with each episode's own
    expert."""
    from envs.schedules import population_mean

    constant = np.array([[900.0, 150.0, 0.0], [150.0, 700.0, 40.0], [0.0, 40.0, 2500.0]])
    env = PegInHoleEnv(
        mode="residual", stiffness_source="recentred-mean", constant_stiffness=constant
    )
    own = PegInHoleEnv(mode="residual")
    schedules = []
    for seed in (3, 4):
        env.reset(seed=seed)
        own.reset(seed=seed)
        schedules.append(env.prior_schedule.log_matrices())
        np.testing.assert_array_equal(env.expert_stiffness, own.expert_stiffness)
    np.testing.assert_array_equal(*schedules)
    mean_logs = population_mean(env.task_config, env.dt, env.n_steps)[0].log_matrices()
    np.testing.assert_allclose(schedules[0].mean(axis=0), spd_log(constant), atol=1e-9)
    np.testing.assert_allclose(
        schedules[0] - schedules[0].mean(axis=0), mean_logs - mean_logs.mean(axis=0), atol=1e-9
    )
    with pytest.raises(ValueError, match="prior.constant_stiffness must be given exactly when"):
        PegInHoleEnv(stiffness_source="recentred-mean")


def test_zero_residual_is_exactly_the_prior():
    env = PegInHoleEnv(mode="residual")
    env.reset(seed=3)
    for _ in range(10):
        prior = env.prior_stiffness
        _, _, _, _, info = env.step(np.zeros(6, dtype=np.float32))
        np.testing.assert_allclose(info["stiffness"], prior, rtol=1e-12)


def test_residual_scales_eigenvalues_by_exp_beta_a():
    env = PegInHoleEnv(
        mode="residual", residual_parameterization="eigen", residual_rotation=False, beta=0.7
    )
    env.reset(seed=3)
    action = np.array([1.0, -0.5, 0.25], dtype=np.float32)
    _, _, _, _, info = env.step(action)
    axes, eig = env.episode.prior.axes[0], env.episode.prior.eigenvalues[0]
    np.testing.assert_allclose(
        axes.T @ info["stiffness"] @ axes, np.diag(eig * np.exp(0.7 * action)), rtol=1e-6, atol=1e-9
    )


def test_scratch_origin_is_what_zero_commands():
    origin = np.array([[2000.0, 300.0, 0.0], [300.0, 1500.0, -100.0], [0.0, -100.0, 3000.0]])
    env = PegInHoleEnv(mode="scratch", origin_stiffness=origin)
    env.reset(seed=1)
    _, _, _, _, info = env.step(np.zeros(6, dtype=np.float32))
    np.testing.assert_allclose(info["stiffness"], origin, rtol=1e-9, atol=1e-6)
    np.testing.assert_allclose(env.stiffness_to_action(origin), 0.0, atol=1e-7)


def test_native_actuators_give_the_analytic_impedance_force():
    """MuJoCo's actuator force equals K (x_ref - x) + D (xdot_ref - xdot) with D critically
    damped for the effective mass: D = V diag(2 sqrt(lambda m)) V^T."""
    env = PegInHoleEnv(mode="scratch")
    env.reset(seed=0)
    rng = np.random.default_rng(1)
    mass = env.robot.constant_mass
    for k in range(5):
        eig, axes = env.action_to_stiffness(rng.uniform(-1, 1, 6), k)
        env.data.qvel[:3] = rng.normal(0, 0.05, 3)
        env.controller.apply(eig, axes, env.reference_path[k], env.reference_velocity[k])
        mujoco.mj_forward(env.model, env.data)
        K = axes @ np.diag(eig) @ axes.T
        D = axes @ np.diag(2 * np.sqrt(eig * mass)) @ axes.T
        x = env.robot.tip
        expected = K @ (env.reference_path[k] - x) + D @ (
            env.reference_velocity[k] - env.data.qvel[:3]
        )
        np.testing.assert_allclose(env.data.qfrc_actuator[:3], expected, rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(env.controller.damping_matrix(), D, rtol=1e-12)


def test_the_stiffest_gain_is_critically_damped_and_stable():
    """At the top of the range (8000 N/m) a 5 mm step of the reference in free space converges
    like a critically damped system: no overshoot beyond 1% of the step, within 3% after 5
    time constants, no blow-up (omega dt = 0.25 at the 3.125 ms physics step)."""
    env = PegInHoleEnv(mode="scratch", task=override(envs.TaskConfig(), {"tether_force": (0, 0)}))
    env.reset(seed=0)
    model, data = env.model, env.data
    start = env.robot.tip.copy()
    target = start + np.array([0.005, 0.0, 0.0])
    env.controller.apply(np.full(3, 8000.0), np.eye(3), target, np.zeros(3))
    omega = np.sqrt(8000.0 / env.robot.constant_mass)
    xs = []
    for _ in range(int(5 / omega / model.opt.timestep)):
        mujoco.mj_step(model, data)
        xs.append(env.robot.tip[0] - start[0])
    xs = np.array(xs)
    assert not env.physics_unstable
    assert xs.max() < 0.005 * 1.01
    assert abs(xs[-1] - 0.005) < 0.005 * 0.03 + 1.0 / 8000.0  # plus the joint-friction band


def test_reward_terms_add_up_and_are_reported():
    env = gym.make("PegInHolePrior-v3")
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


def test_reward_terms_follow_the_docstrings_formulas():
    """Each term with its weight: progress per success depth, the force ratio squared and capped
    at 2, the success bonus, the failure penalty, the prior's log-distance (0 without one)."""
    from envs.config import RewardConfig
    from envs.rewards import log_distance, reward_terms

    weights = RewardConfig(progress_weight=2.0, force_weight=0.5, prior_weight=0.1)
    terms = reward_terms(weights, 0.004, 0.02, 3.0, True, False, 1.5)
    assert terms == pytest.approx(
        {
            "reward_progress": 2.0 * 0.2,
            "reward_success": 5.0,
            "reward_force": -0.5 * 4.0,  # the ratio 3 capped at 2
            "reward_failure": 0.0,
            "reward_prior": -0.15,
        }
    )
    calm = reward_terms(weights, -0.002, 0.02, 0.5, False, True)
    assert calm["reward_force"] == pytest.approx(-0.125)
    assert calm["reward_failure"] == -5.0 and calm["reward_prior"] == 0.0
    assert calm["reward_progress"] == pytest.approx(-0.2)
    axes = np.eye(3)
    assert log_distance(np.full(3, np.e), axes, np.ones(3), axes) == pytest.approx(np.sqrt(3))


def test_prior_penalty_vanishes_at_the_prior():
    env = PegInHoleEnv(mode="prior")
    env.reset(seed=4)
    _, _, _, _, info = env.step(env.stiffness_to_action(env.prior_stiffness))
    assert info["reward_prior"] == pytest.approx(0.0, abs=1e-5)


def test_scratch_observation_carries_no_prior_and_the_same_state():
    residual, scratch = PegInHoleEnv(mode="residual"), PegInHoleEnv(mode="scratch")
    obs_r, _ = residual.reset(seed=2)
    obs_s, _ = scratch.reset(seed=2)
    np.testing.assert_array_equal(obs_s[: PHASE + 1], obs_r[: PHASE + 1])  # the same physics state
    shuffled = PegInHoleEnv(mode="residual", stiffness_source="shuffled")
    obs_shuffled, _ = shuffled.reset(seed=2)
    assert not np.allclose(obs_shuffled[PRIOR:], obs_r[PRIOR:])  # the prior part is the prior's
    np.testing.assert_array_equal(obs_shuffled[: PHASE + 1], obs_r[: PHASE + 1])
    for env in (residual, scratch):  # the wrist force sees the cable's pull after the tare
        obs, *_ = env.step(np.zeros(env.action_space.shape, dtype=np.float32))
        np.testing.assert_allclose(
            obs[WRENCH : WRENCH + 2], -env.episode.tether_force[:2], atol=0.5
        )


def test_nan_action_raises_and_out_of_range_is_clipped():
    env = PegInHoleEnv(mode="scratch")
    env.reset(seed=0)
    for bad in (np.nan, np.inf):
        with pytest.raises(ValueError, match="action must be finite"):
            env.step(np.array([bad, 0, 0, 0, 0, 0]))
    a, b = PegInHoleEnv(mode="scratch"), PegInHoleEnv(mode="scratch")
    a.reset(seed=1)
    b.reset(seed=1)
    big = np.array([5.0, -7.0, 3.0, 2.0, -2.0, 9.0])
    np.testing.assert_array_equal(a.step(big)[0], b.step(np.clip(big, -1, 1))[0])


@pytest.mark.parametrize(
    ("mode", "wrong"), [("residual", (3,)), ("diagonal", (6,)), ("scratch", (1, 6))]
)
def test_an_action_of_another_shape_raises_naming_the_shape_and_the_mode(mode, wrong):
    env = PegInHoleEnv(mode=mode)
    env.reset(seed=0)
    expected = re.escape(f"shape {env.action_space.shape} in mode '{mode}', got shape {wrong}")
    with pytest.raises(ValueError, match=expected):
        env.step(np.zeros(wrong))
    env.step(np.zeros(env.action_space.shape))  # the env is still usable


@pytest.mark.parametrize(
    ("kwargs", "fragment"),
    [
        ({"mode": "bogus"}, "mode"),
        ({"robot": "bogus"}, "robot"),
        ({"stiffness_source": "bogus"}, "stiffness_source"),
        ({"stiffness_range": (10.0, 5.0)}, "stiffness_range"),
        ({"beta": -1.0, "residual_parameterization": "eigen"}, "beta"),
        ({"beta": 2.0}, "eigen residual's option"),
        ({"residual_frame": "world"}, "residual_frame"),
        ({"control_dt": 0.05, "physics_timestep": 0.003}, "whole number"),
        ({"physics_timestep": 0.0}, "physics_timestep"),
        ({"damping_ratio": 0.0}, "damping_ratio"),
        ({"render_mode": "human"}, "render_mode"),
        ({"mode": "scratch", "origin_stiffness": np.eye(3) * 1e5}, "origin"),
        ({"task": "config"}, "task"),
    ],
)
def test_bad_constructor_arguments(kwargs, fragment):
    with pytest.raises(ValueError, match=fragment):
        PegInHoleEnv(**kwargs)


def test_task_config_validation():
    with pytest.raises(ValueError, match="registration_error"):
        envs.TaskConfig(registration_error=(3e-3, 1e-3))
    with pytest.raises(ValueError, match="force_limit"):
        envs.TaskConfig(force_limit=float("nan"))
    with pytest.raises(ValueError, match="episode_seconds"):
        envs.TaskConfig(episode_seconds=0.0)
    with pytest.raises(ValueError, match="clearance"):
        envs.TaskConfig(clearance=(0.0, 1e-3))
    with pytest.raises(ValueError, match="subjects"):
        override(envs.TaskConfig(), {"strategy.subjects": ("Z",)})
    from_json = envs.TaskConfig(tether_force=[1.0, 2.0])  # a list, as read from config.json
    assert from_json.tether_force == (1.0, 2.0) and hash(from_json)
    for gain in (0.0, -1.0, float("inf"), "2", True):
        with pytest.raises(ValueError, match="stiffness_gain"):
            envs.TaskConfig(stiffness_gain=gain)
    assert envs.TaskConfig(stiffness_gain=np.float32(2.0)).stiffness_gain == 2.0
    with pytest.raises(ValueError, match="stiffness_gain is None"):
        sample_episode(np.random.default_rng(0), envs.TaskConfig(), 0.05, 50)


def test_each_robot_replays_the_human_stiffness_at_its_own_gain():
    """Teleimpedance scales the operator's stiffness per robot: the env resolves ``None`` to the
    robot's gain, an explicit gain wins, and the schedules scale with it exactly."""
    for robot, gain in (("floating_peg", 1.9), ("arm", 2.6)):
        assert PegInHoleEnv(robot=robot).task_config.stiffness_gain == gain
    own = PegInHoleEnv(mode="scratch", task=envs.TaskConfig(stiffness_gain=3.8))
    default = PegInHoleEnv(mode="scratch")
    own.reset(seed=5)
    default.reset(seed=5)
    np.testing.assert_allclose(
        own.episode.expert.matrices, 2.0 * default.episode.expert.matrices, rtol=1e-12
    )
    np.testing.assert_allclose(
        own.episode.prior.eigenvalues, 2.0 * default.episode.prior.eigenvalues, rtol=1e-12
    )


def test_physics_blow_up_truncates_with_flag_and_finite_observation():
    env = PegInHoleEnv(mode="scratch")
    env.reset(seed=0)
    env.data.qvel[:] = 1e12  # beyond MuJoCo's limits: it warns and resets
    obs, reward, terminated, truncated, info = env.step(np.zeros(6))
    assert truncated and info["physics_unstable"]
    assert np.all(np.isfinite(obs)) and np.isfinite(reward)


def _run(env, policy):
    while True:
        _, _, terminated, truncated, info = env.step(policy())
        if terminated or truncated:
            return info


def test_success_and_failure_come_from_physics():
    env = PegInHoleEnv(mode="scratch")
    config = env.task_config
    seen = set()
    for seed in range(8):
        env.reset(seed=seed)
        info = _run(env, lambda: env.reference_action("expert"))
        if info["is_success"]:
            assert info["depth"] >= config.success_depth
            seen.add("success")
    assert "success" in seen
    for seed in range(8):  # stiff across the hole: the registration error presses on the wall
        env.reset(seed=seed)
        info = _run(env, lambda: env.stiffness_to_action(np.diag([8000.0, 8000.0, 3000.0])))
        if info["failure"] == "side_load":
            assert info["lateral_force"] > config.lateral_force_limit
            seen.add("side_load")
    assert "side_load" in seen
    stiff_z = override(config, {"force_limit": 8.0})
    env = PegInHoleEnv(mode="scratch", task=stiff_z)
    env.reset(seed=0)
    info = _run(env, lambda: env.stiffness_to_action(np.eye(3) * 3000.0))
    assert info["failure"] == "force" and info["contact_force"] > stiff_z.force_limit


def test_limits_are_checked_at_every_physics_step():
    """The compiled loop and the plain-Python one give the same outcome and the same peak, and the
    peak is the maximum over the physics steps, not the value at the control step's end."""
    env = PegInHoleEnv(mode="scratch")
    env.reset(seed=3)
    policy = lambda: env.reference_action("expert")  # noqa: E731
    spec = mujoco.mjtState.mjSTATE_INTEGRATION
    state = np.empty(mujoco.mj_stateSize(env.model, spec))
    task = env.task
    for _ in range(40):
        action = policy()
        k = env.control_step
        eig, axes = env.action_to_stiffness(action, k)
        env.controller.apply(eig, axes, env.reference_path[k], env.reference_velocity[k])
        mujoco.mj_getState(env.model, env.data, state, spec)
        compiled = physics_loop.advance(
            *task.loop_addresses,
            env.frame_skip,
            task.contact_force,
            task.contact_forces,
            env.robot.tip,
            task.hole_frame,
            task.end_limits,
            env.robot.actuator_torque,
            env.robot.torque_limit,
            env.controller.ctrl,
            env.controller.ctrl_step,
            task.loop_pairs,
        )
        mujoco.mj_setState(env.model, env.data, state, spec)
        forces = []
        for _ in range(compiled[0]):
            mujoco.mj_step(env.model, env.data)
            forces.append(np.linalg.norm(task.contact_force))
        assert compiled[2] == pytest.approx(max(forces) ** 2, rel=1e-9, abs=1e-12)
        mujoco.mj_setState(env.model, env.data, state, spec)
        _, _, terminated, truncated, info = env.step(action)
        assert info["contact_force"] == pytest.approx(max(forces), rel=1e-6, abs=1e-9)
        if terminated or truncated:
            break


def _steps_as_a_vector_env(mode: str) -> None:
    vec = gym.make_vec("PegInHole-v3", num_envs=2, vectorization_mode=mode)
    obs, _ = vec.reset(seed=0)
    assert obs.shape == (2, observation_size(True))
    for _ in range(3):
        obs, reward, *_ = vec.step(vec.action_space.sample())
    assert np.all(np.isfinite(obs))
    vec.close()


def test_vectorised_sync():
    _steps_as_a_vector_env("sync")


@pytest.mark.integration
def test_vectorised_async_and_subproc():
    _steps_as_a_vector_env("async")
    # "envs:<id>" makes the worker import envs (and so register the ids) itself
    sub = SubprocVecEnv([lambda: gym.make("envs:PegInHoleScratch-v3")] * 2)
    sub.reset()
    obs, *_ = sub.step(np.zeros((2, 6), dtype=np.float32))
    assert obs.shape == (2, observation_size(False))
    sub.close()


def test_rgb_array_render_draws_the_ellipsoid():
    env = gym.make("PegInHole-v3", render_mode="rgb_array", width=160, height=120)
    env.reset(seed=0)
    frame = env.render()  # a missing GL library raises a RuntimeError that says what to install
    assert frame.shape == (120, 160, 3) and frame.dtype == np.uint8
    assert frame.std() > 5  # not a blank image
    env.close()


@pytest.mark.slow
def test_hundred_thousand_random_steps_no_nan_no_memory_growth():
    import resource

    rng = np.random.default_rng(0)
    rss = []
    for mode in MODES:
        env = PegInHoleEnv(mode=mode)
        env.reset(seed=int(rng.integers(1 << 30)))
        for step in range(25_000):
            obs, reward, terminated, truncated, _ = env.step(env.action_space.sample())
            assert np.all(np.isfinite(obs)) and np.isfinite(reward)
            if terminated or truncated:
                env.reset()
            if step % 10_000 == 0:
                rss.append(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss)
    assert rss[-1] - rss[1] < 50_000  # kB: no growth beyond noise after warm-up


@pytest.mark.parametrize("robot", ["floating_peg", "arm"])
def test_calibrate_undo_peg_restores_the_square_edged_box(robot, tmp_path):
    """``scripts/calibrate.py --undo peg`` must measure ``v1``'s peg: its patch of a loaded
    ``v2`` model gives the box (size, position and the bounding volumes MuJoCo's broad phase
    reads) of a model compiled with one 20 x 20 x 60 mm box, and no rounded edge collides."""
    import shutil

    from envs.mjcf import ASSETS, compose
    from scripts.calibrate import square_peg

    assets = tmp_path / "assets"
    shutil.copytree(ASSETS, assets)
    robot_xml = assets / "robots" / f"{robot}.xml"
    text = robot_xml.read_text()
    text = re.sub(r'\s*<geom type="capsule" size="0\.0015"[^/]*/>', "", text)
    text = re.sub(
        r'<geom name="peg" type="box" size="0\.01 0\.01 0\.02925" pos="0 0 [0-9.]+"',
        '<geom name="peg" type="box" size="0.01 0.01 0.03" pos="0 0 0.03"',
        text,
    )
    robot_xml.write_text(text)
    square = compose("peg_in_hole", robot, assets)
    patched = compose("peg_in_hole", robot, ASSETS)
    square_peg(patched)
    box = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "peg") for m in (square, patched)]
    for field in ("geom_size", "geom_pos", "geom_aabb", "geom_rbound"):
        np.testing.assert_allclose(
            getattr(patched, field)[box[1]], getattr(square, field)[box[0]], atol=1e-12
        )
    body = patched.geom_bodyid[box[1]]
    others = [g for g in range(patched.ngeom) if patched.geom_bodyid[g] == body and g != box[1]]
    assert others and not patched.geom_contype[others].any()
    assert not patched.geom_conaffinity[others].any()


@pytest.mark.parametrize("robot", ["floating_peg", "arm"])
def test_the_geometry_python_uses_is_the_compiled_models(robot):
    """``PEG_HALF_WIDTH``, the hole's wall faces and depth and the timestep are read from the MJCF:
    they equal what MuJoCo compiled, for both robots."""
    from envs.config import XML_TIMESTEP
    from envs.tasks.peg_in_hole.config import HOLE_DEPTH, NOMINAL_HALF_GAP, PEG_HALF_WIDTH

    env = PegInHoleEnv(robot=robot, physics_timestep=XML_TIMESTEP)
    model, data = env.model, env.data
    mujoco.mj_resetData(model, data)
    body_pos = model.body_pos[env.task.hole_id].copy()
    model.body_pos[env.task.hole_id] = 0.0
    mujoco.mj_forward(model, data)
    wall = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "wall_px")
    inner_face = data.geom_xpos[wall] - model.geom_size[wall] * np.array([1.0, 0.0, 1.0])
    assert inner_face[0] == pytest.approx(NOMINAL_HALF_GAP, abs=1e-12)
    assert -inner_face[2] == pytest.approx(HOLE_DEPTH, abs=1e-12)
    peg = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "peg")
    assert model.geom_size[peg, 0] == PEG_HALF_WIDTH == 0.01
    assert model.opt.timestep == XML_TIMESTEP
    model.body_pos[env.task.hole_id] = body_pos


def test_observed_prior_shows_another_source_while_the_own_prior_is_corrected():
    """``observed_prior="mean"``: the observation's prior part is the population mean's, the
    stiffness commanded is still a correction of the episode's own prior."""
    own = PegInHoleEnv(mode="residual")
    mean = PegInHoleEnv(mode="residual", stiffness_source="mean")
    observing = PegInHoleEnv(mode="residual", observed_prior="mean")
    obs_own, _ = own.reset(seed=4)
    obs_mean, _ = mean.reset(seed=4)
    obs, _ = observing.reset(seed=4)
    np.testing.assert_array_equal(obs[PRIOR:], obs_mean[PRIOR:])
    np.testing.assert_array_equal(obs[:PRIOR], obs_own[:PRIOR])
    assert not np.allclose(obs[PRIOR:], obs_own[PRIOR:])
    _, _, _, _, info = observing.step(np.zeros(6))
    _, _, _, _, info_own = own.step(np.zeros(6))
    np.testing.assert_array_equal(info["stiffness"], info_own["stiffness"])  # a = 0: own K_hat
    blind = PegInHoleEnv(mode="residual", observed_prior="none")
    obs_blind, _ = blind.reset(seed=4)
    np.testing.assert_array_equal(obs_blind[PRIOR:], 0.0)
    np.testing.assert_array_equal(obs_blind[:PRIOR], obs_own[:PRIOR])
    with pytest.raises(ValueError, match="PriorConfig.observed_prior must be one of"):
        PegInHoleEnv(observed_prior="bogus")
    with pytest.raises(ValueError, match="observed_prior needs a mode that observes the prior"):
        PegInHoleEnv(mode="scratch", observed_prior="mean")


def test_the_model_is_composed_from_the_scene_a_robot_and_a_task():
    """``mjcf.compose``: one model per robot and task from their own MJCF files (no file per
    pair); a robot or a task without its file is a ValueError naming it."""
    from envs.mjcf import compose

    for robot in ("floating_peg", "arm"):
        model = compose("peg_in_hole", robot)
        for name in ("peg", "wall_px", "floor"):  # the robot's, the task's, the scene's
            assert mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, name) >= 0
    with pytest.raises(ValueError, match="robots/hexapod.xml"):
        compose("peg_in_hole", "hexapod")
    with pytest.raises(ValueError, match="tasks/gear.xml"):
        compose("gear", "arm")
