"""The env's config tree: one default per value, dotted overrides, the flat kwargs as aliases."""

from __future__ import annotations

import dataclasses
import inspect
import pickle

import numpy as np
import pytest

from envs import PegInHoleEnv
from envs.config import FLAT_PATHS, EnvConfig, from_flat, override, to_dict
from envs.tasks import TaskConfig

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
        if name != "task":  # None there: the tree's TaskConfig()
            assert default == value_at(EnvConfig(), path), name


def test_dotted_overrides_set_a_value_anywhere_in_the_tree():
    config = override(
        EnvConfig(),
        {"mode.beta": 2, "task.strategy.push_lean": [0.08, 0.12], "task.stiffness_gain": 3.0},
    )
    assert config.mode.beta == 2.0 and isinstance(config.mode.beta, float)
    assert config.task.strategy.push_lean == (0.08, 0.12) and config.task.stiffness_gain == 3.0
    assert EnvConfig().mode.beta == 1.0  # frozen: the default tree is unchanged
    assert override(EnvConfig(), {"mode.stiffness_range": [50, 5000]}).mode.stiffness_range == (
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
        override(EnvConfig(), {path: 1.0})


def test_the_parts_check_their_values():
    with pytest.raises(ValueError, match="stiffness_gain"):
        override(EnvConfig(), {"task.stiffness_gain": -1.0})
    with pytest.raises(ValueError, match="unknown env kwarg"):
        from_flat(EnvConfig(), bta=2.0)


def test_the_tree_round_trips_through_json_types():
    config = override(
        EnvConfig(),
        {"mode.name": "scratch", "mode.origin_stiffness": np.diag([500.0, 600.0, 700.0])},
    )
    assert override(EnvConfig(), to_dict(config)) == config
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
    base = override(EnvConfig(), {"mode.name": "scratch", "controller.damping_ratio": 0.8})
    env = PegInHoleEnv(config=base, prior_weight=0.3, overrides={"reward.prior_weight": 0.2})
    assert env.config.mode.name == "scratch" and env.mode == "scratch"  # mode at its default
    assert env.config.controller.damping_ratio == 0.8 and env.weights["prior"] == 0.2
    assert PegInHoleEnv(config=base, mode="diagonal").config.mode.name == "diagonal"
    task = dataclasses.replace(TaskConfig(), force_limit=35.0)
    assert PegInHoleEnv(task=task).task_config.force_limit == 35.0
    with pytest.raises(ValueError, match="config must be an EnvConfig"):
        PegInHoleEnv(config={"mode": {"beta": 2.0}})


def test_a_pickled_env_is_built_from_its_tree():
    env = PegInHoleEnv(overrides={"mode.name": "prior", "reward.force_weight": 0.25})
    copy = pickle.loads(pickle.dumps(env))
    assert copy.config == env.config and copy.weights["force"] == 0.25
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
        override(EnvConfig(), changes)
