"""The env's config tree: one default per value, dotted overrides, the flat kwargs as aliases."""

from __future__ import annotations

import dataclasses
import inspect
import pickle

import numpy as np
import pytest

from envs import PegInHoleEnv, TaskConfig
from envs.config import FLAT_PATHS, EnvConfig, from_flat, override, to_dict
from envs.schedules import ScheduleChoice
from envs.tasks.base import Task
from envs.tasks.peg_in_hole.env import DEFAULT

NOT_IN_THE_TREE = {"self", "config", "overrides", "render_mode", "width", "height"}


def value_at(config, path: str):
    for key in path.split("."):
        config = getattr(config, key)
    return config


def test_every_flat_kwarg_is_a_path_of_the_tree_with_the_trees_default():
    parameters = inspect.signature(PegInHoleEnv).parameters
    assert set(parameters) - NOT_IN_THE_TREE == set(FLAT_PATHS)
    for name, path in FLAT_PATHS.items():
        default = parameters[name].default
        if name != "task":  # None there: the default tree's TaskConfig()
            assert default == value_at(DEFAULT, path), name


def test_dotted_overrides_set_a_value_anywhere_in_the_tree():
    config = override(
        DEFAULT,
        {"mode.beta": 2, "task.strategy.push_lean": [0.08, 0.12], "task.stiffness_gain": 3.0},
    )
    assert config.mode.beta == 2.0 and isinstance(config.mode.beta, float)
    assert config.task.strategy.push_lean == (0.08, 0.12) and config.task.stiffness_gain == 3.0
    assert DEFAULT.mode.beta == 1.0  # frozen: the default tree is unchanged
    assert override(DEFAULT, {"mode.stiffness_range": [50, 5000]}).mode.stiffness_range == (
        50,
        5000,
    )  # JSON's lists as the tree's tuples


@pytest.mark.parametrize(
    "path, message",
    [
        ("mode.bta", "'bta' is not one of"),
        ("beta", "'beta' is not one of"),
        ("robot.x", "holds a value"),
    ],
)
def test_an_unknown_path_is_refused_by_name(path, message):
    with pytest.raises(ValueError, match=message):
        override(DEFAULT, {path: 1.0})


def test_the_parts_check_their_values():
    with pytest.raises(ValueError, match="stiffness_gain"):
        override(DEFAULT, {"task.stiffness_gain": -1.0})
    with pytest.raises(ValueError, match="unknown env kwarg"):
        from_flat(DEFAULT, bta=2.0)


def test_the_tree_round_trips_through_json_types():
    config = override(
        DEFAULT,
        {"mode.name": "scratch", "mode.origin_stiffness": np.diag([500.0, 600.0, 700.0])},
    )
    assert override(DEFAULT, to_dict(config)) == config
    assert to_dict(config)["mode"]["origin_stiffness"][1] == [0.0, 600.0, 0.0]


def test_flat_kwargs_overrides_and_a_config_build_the_same_env():
    by_flat = PegInHoleEnv(mode="residual", residual_parameterization="eigen", beta=2.0)
    by_path = PegInHoleEnv(overrides={"mode.residual_parameterization": "eigen", "mode.beta": 2.0})
    by_tree = PegInHoleEnv(config=by_path.config)
    assert by_flat.config == by_path.config == by_tree.config
    runs = []
    for env in (by_flat, by_path, by_tree):
        obs, _ = env.reset(seed=3)
        obs2, reward, *_ = env.step(np.full(6, 0.5, dtype=np.float32))
        runs.append(np.concatenate([obs, obs2, [reward]]))
        env.close()
    assert np.array_equal(runs[0], runs[1]) and np.array_equal(runs[0], runs[2])
    assert by_flat.action_mode.beta == 2.0


def test_precedence_config_then_flat_kwargs_not_at_their_default_then_overrides():
    base = override(DEFAULT, {"mode.name": "scratch", "controller.damping_ratio": 0.8})
    env = PegInHoleEnv(config=base, prior_weight=0.3, overrides={"reward.prior_weight": 0.2})
    assert env.config.mode.name == "scratch" and env.mode == "scratch"  # mode at its default
    assert env.config.controller.damping_ratio == 0.8 and env.config.reward.prior_weight == 0.2
    assert PegInHoleEnv(config=base, mode="diagonal").config.mode.name == "diagonal"
    task = dataclasses.replace(TaskConfig(), force_limit=35.0)
    assert PegInHoleEnv(task=task).task_config.force_limit == 35.0
    with pytest.raises(ValueError, match="config must be an EnvConfig"):
        PegInHoleEnv(config={"mode": {"beta": 2.0}})


def test_the_task_is_a_parameter_of_the_tree():
    """``EnvConfig`` holds a task's config (an ``envs.tasks.base.Task``) and has no task of its
    own; the env's default tree holds peg-in-hole's, and the env refuses another task's tree."""

    @dataclasses.dataclass(frozen=True)
    class OtherTask(Task):
        episode_seconds: float = 1.0
        stiffness_gain: float | None = None

        def sample_episodes(self, rng, control_dt, n_steps, count):
            raise NotImplementedError

    with pytest.raises(TypeError, match="task"):
        EnvConfig()
    with pytest.raises(ValueError, match="EnvConfig.task must be a task's config"):
        EnvConfig(task={"force_limit": 35.0})
    assert EnvConfig(task=TaskConfig()) == DEFAULT == PegInHoleEnv.default_config
    with pytest.raises(ValueError, match="PegInHoleEnv's task must be a TaskConfig, got OtherTask"):
        PegInHoleEnv(config=EnvConfig(task=OtherTask()))


def test_a_pickled_env_is_built_from_its_tree():
    env = PegInHoleEnv(overrides={"mode.name": "prior", "reward.force_weight": 0.25})
    copy = pickle.loads(pickle.dumps(env))
    assert copy.config == env.config and copy.config.reward.force_weight == 0.25
    env.close()
    copy.close()


@pytest.mark.parametrize(
    "changes, message",
    [
        (
            {"task.strategy.push_lean": 0.1},
            "StrategyConfig.push_lean must be a \\(low, high\\) range",
        ),
        ({"task.tether_force": 3.0}, "TaskConfig.tether_force must be a \\(low, high\\) range"),
        ({"task.force_limit": [1.0, 2.0]}, "TaskConfig.force_limit must be a number"),
    ],
)
def test_a_value_of_the_wrong_shape_is_refused_by_name(changes, message):
    with pytest.raises(ValueError, match=message):
        override(DEFAULT, changes)


@pytest.mark.parametrize(
    ("flat", "message"),
    [
        ({"robot": "ur5"}, "robot must be one of"),
        ({"control_dt": 0.051}, "whole number of physics_timestep"),
        ({"mode": "scratch", "observed_prior": "mean"}, "observed_prior needs a mode"),
        ({"stiffness_source": "recentred"}, "constant_stiffness must be given"),
        ({"stiffness_range": (500.0, 50.0)}, "ModeConfig.stiffness_range must be"),
    ],
)
def test_resolve_refuses_values_that_do_not_combine(flat, message):
    """The whole tree is checked once it is set, without building an env (``train/ppo.py``
    validates a run's tree this way before any work)."""
    with pytest.raises(ValueError, match=message):
        PegInHoleEnv.resolve_config(**flat)


def test_overrides_may_pass_through_a_combination_that_does_not_hold():
    """One dotted value at a time: 10 ms / 3.125 ms is no whole number, 10 ms / 2.5 ms is."""
    config = PegInHoleEnv.resolve_config(
        overrides={"controller.control_dt": 0.01, "controller.physics_timestep": 0.0025}
    )
    assert config.controller.frame_skip == 4


def _choice(env: PegInHoleEnv) -> ScheduleChoice:
    return ScheduleChoice(
        env.config.prior, env.task_config, env.dt, env.n_steps, env.action_mode.observes_prior
    )


def test_the_schedules_follow_the_prior_config():
    own = PegInHoleEnv()
    own.reset(seed=5)
    episode, steps = own.episode, own.n_steps + 1
    schedules = _choice(own).for_episode(episode)
    np.testing.assert_array_equal(schedules.prior.eigenvalues, episode.prior.eigenvalues)
    np.testing.assert_array_equal(schedules.expert.matrices, episode.expert.matrices)
    assert schedules.observed.shape == (steps, 12)
    np.testing.assert_array_equal(schedules.observed[:, :3], np.log(episode.prior.eigenvalues))

    observing = _choice(PegInHoleEnv(observed_prior="mean")).for_episode(episode)
    mean = _choice(PegInHoleEnv(stiffness_source="mean")).for_episode(episode)
    np.testing.assert_array_equal(observing.prior.eigenvalues, episode.prior.eigenvalues)
    np.testing.assert_array_equal(observing.observed, mean.observed)  # sees the mean's fields
    assert not np.allclose(observing.observed, schedules.observed)

    blind = _choice(PegInHoleEnv(observed_prior="none")).for_episode(episode)
    np.testing.assert_array_equal(blind.observed, np.zeros((steps, 12)))
    assert _choice(PegInHoleEnv(mode="scratch")).for_episode(episode).observed.shape == (steps, 0)

    constant = np.diag([800.0, 1500.0, 3000.0])
    on_constant = _choice(
        PegInHoleEnv(stiffness_source="constant", constant_stiffness=constant)
    ).for_episode(episode)
    for k in (0, steps - 1):
        np.testing.assert_allclose(on_constant.prior.matrix(k), constant, rtol=1e-12)
    np.testing.assert_array_equal(on_constant.expert.matrices, episode.expert.matrices)  # own
