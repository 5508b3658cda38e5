"""The run config tree (``train.run_config``): one default per value, taken from where each value
is defined; dotted overrides; bad values refused naming their path; a JSON round trip; and its
views (``train/ppo.py``'s flags, the study's ``RunSpec``, the tuning's settings)."""

from __future__ import annotations

import dataclasses
import json

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from agents.ppo import N_ENVS, ppo_settings
from envs import PegInHoleEnv
from envs.config import EnvConfig, ModeConfig, PriorConfig
from envs.tasks.peg_in_hole.config import DEFAULT_VERSION
from train import benchmark, ppo, tune
from train.learners import LEARNERS
from train.provenance import run_config as config_record
from train.run_config import (
    ARG_PATHS,
    DEFAULTS,
    STUDY_VERSION,
    RunConfig,
    arg_values,
    env_kwargs_of,
    from_args,
    from_dict,
    override,
    to_dict,
    value_at,
)
from train.study_runs import RunSpec


def test_defaults_are_the_sources_defaults():
    env = DEFAULTS.env
    assert (env.version, env.robot) == (DEFAULT_VERSION, EnvConfig.robot)
    assert (env.mode, env.stiffness_source) == (ModeConfig.name, PriorConfig.stiffness_source)
    for name in ("residual_parameterization", "residual_frame", "beta", "max_rotation"):
        assert getattr(env, name) == getattr(ModeConfig(), name), name
    assert DEFAULTS.ppo.settings() == ppo_settings()
    assert DEFAULTS.budget.n_envs == N_ENVS
    assert DEFAULTS.tuning.tuned and DEFAULTS.tuning.tuned_on == ""
    assert DEFAULTS.seed == 0


def test_the_views_defaults_are_the_trees():
    args = ppo.Args()
    for name, path in ARG_PATHS.items():
        assert getattr(args, name) == value_at(DEFAULTS, path), name
    study = benchmark.parse_args([])
    assert study.budget == DEFAULTS.budget.total_timesteps
    assert study.eval_interval == DEFAULTS.evaluation.curve_interval
    assert study.eval_episodes == DEFAULTS.evaluation.curve_episodes
    assert study.final_episodes == DEFAULTS.evaluation.final_episodes
    assert study.tuned == DEFAULTS.tuning.tuned and study.robot == DEFAULTS.env.robot
    tuning = tune.parse_args([])
    assert tuning.eval_interval == DEFAULTS.evaluation.curve_interval
    assert tuning.eval_episodes == DEFAULTS.evaluation.curve_episodes
    spec = RunSpec("residual", 0, 4096, 2048, 10)
    assert (spec.final_episodes, spec.n_envs) == (
        DEFAULTS.evaluation.final_episodes,
        DEFAULTS.budget.n_envs,
    )
    assert (spec.robot, spec.eval_set) == (DEFAULTS.env.robot, DEFAULTS.evaluation.episode_set)


@pytest.mark.parametrize(
    "path, value",
    [
        ("env.robot", "arm"),
        ("env.env_set", ("task.stiffness_gain=2.2",)),
        ("ppo.learning_rate", 1e-4),
        ("ppo.net_arch", {"pi": [32], "vf": [32, 32]}),
        ("evaluation.final_episodes", 50),
        ("evaluation.episode_set", "calibration"),
        ("budget.total_timesteps", 4096),
        ("seed", 7),
        ("tuning.tuned_on", "arm"),
    ],
)
def test_a_dotted_override_sets_one_value_of_a_section(path, value):
    config = override(DEFAULTS, {path: value})
    assert value_at(config, path) == value
    changed = [
        part.name
        for part in dataclasses.fields(RunConfig)
        if getattr(config, part.name) != getattr(DEFAULTS, part.name)
    ]
    assert changed == [path.partition(".")[0]]
    assert from_dict(json.loads(json.dumps(to_dict(config)))) == config  # JSON's round trip


@pytest.mark.parametrize(
    "path, value, message",
    [
        ("budget.total_timesteps", -5, "budget.total_timesteps must be a positive integer, got -5"),
        ("budget.n_envs", 2.0, "budget.n_envs must be a positive integer"),
        ("evaluation.final_episodes", -1, "evaluation.final_episodes must be a non-negative"),
        ("evaluation.episode_set", "test", "evaluation.episode_set must be one of"),
        ("env.robot", "ur5", "env.robot must be one of"),
        ("env.beta", 0, "env.beta must be a positive number"),
        ("env.env_set", ("mode.beta",), "env.env_set must be PATH=VALUE"),
        ("ppo.gamma", 1.5, r"ppo.gamma must be a number in \(0, 1\]"),
        ("ppo.learning_rate", "fast", "ppo.learning_rate must be a number > 0"),
        ("tuning.tuned", "yes", "tuning.tuned must be one of"),
        ("seed", -1, "seed must be a non-negative integer"),
        ("seed", 10**6, r"seed must lie in \[0, 62500\)"),
        ("ppo.lr", 1e-3, "unknown config path 'ppo.lr'"),
        ("env.env_set", ("task.bogus=1",), "env: unknown config path 'task.bogus'"),
        ("env.env_set", ("task.force_limit=-3",), "env: task.force_limit: TaskConfig.force_limit"),
        ("env.stiffness_source", "constant", "env: .*constant_stiffness"),
    ],
)
def test_a_bad_value_is_refused_naming_its_path(path, value, message):
    with pytest.raises(ValueError, match=message):
        override(DEFAULTS, {path: value})


@settings(max_examples=40, deadline=None)
@given(
    section=st.sampled_from(
        [
            "budget.total_timesteps",
            "budget.n_envs",
            "budget.checkpoint_freq",
            "evaluation.eval_episodes",
            "evaluation.curve_interval",
            "evaluation.curve_episodes",
        ]
    ),
    value=st.one_of(st.integers(max_value=0), st.floats(), st.booleans(), st.text(max_size=3)),
)
def test_every_count_refuses_what_is_not_a_positive_integer(section, value):
    with pytest.raises(ValueError, match=f"^{section} must be a positive integer"):
        override(DEFAULTS, {section: value})


@settings(max_examples=30, deadline=None)
@given(
    lr=st.floats(1e-6, 1e-1),
    episodes=st.integers(0, 500),
    steps=st.integers(1, 10**7),
    seed=st.integers(0, 62_499),
    tuned=st.booleans(),
)
def test_any_tree_round_trips_through_json(lr, episodes, steps, seed, tuned):
    config = override(
        DEFAULTS,
        {
            "ppo.learning_rate": lr,
            "evaluation.final_episodes": episodes,
            "budget.total_timesteps": steps,
            "seed": seed,
            "tuning.tuned": tuned,
        },
    )
    assert from_dict(json.loads(json.dumps(to_dict(config)))) == config


def test_the_flags_are_paths_of_the_tree():
    args, _ = ppo.parse_args(["--seed", "3", "--eval-freq", "1024", "--robot", "arm"])
    config = from_args(args)
    assert (config.seed, config.evaluation.curve_interval, config.env.robot) == (3, 1024, "arm")
    assert arg_values(config) == {name: getattr(args, name) for name in ARG_PATHS}
    with pytest.raises(ppo.RunError, match="--total-timesteps must be a positive integer"):
        ppo.validate(ppo.Args(total_timesteps=0))


def test_a_new_runs_config_reads_back_the_same_args(tmp_path):
    argv = ["--mode", "scratch", "--seed", "5", "--env-set", "reward.force_weight=0.25"]
    args, settings_ = ppo.parse_args([*argv, "--out", str(tmp_path / "run"), "--no-tuned"])
    record = config_record(args, env_kwargs_of(args), settings_)
    assert from_dict(record["run_config"]) == from_args(args, settings_)
    path = tmp_path / "config.json"
    path.write_text(json.dumps(record))
    assert ppo.parse_args(["--config", str(path)]) == (args, settings_)
    record["args"]["seed"] = 6  # one section edited, not the tree: refused, not guessed
    path.write_text(json.dumps(record))
    with pytest.raises(ppo.RunError, match="args.seed is 6 but run_config's seed is 5"):
        ppo.parse_args(["--config", str(path)])
    record["args"]["seed"], record["run_config"]["budget"]["n_envs"] = 5, 0
    path.write_text(json.dumps(record))
    with pytest.raises(ppo.RunError, match="run_config: budget.n_envs must be a positive"):
        ppo.parse_args(["--config", str(path)])
    record["run_config"]["budget"]["n_envs"] = record["args"]["n_envs"]
    for section, key, value in [
        ("evaluation", "curve_episodes", 1),
        ("evaluation", "final_episodes", 7),
    ]:
        edited = json.loads(json.dumps(record))
        edited["run_config"][section][key] = value  # a value no flag of ppo.py sets: refused
        path.write_text(json.dumps(edited))
        with pytest.raises(ppo.RunError, match=f"run_config's {section}.{key} is {value}, but"):
            ppo.parse_args(["--config", str(path)])


@pytest.mark.parametrize(
    "spec",
    [
        RunSpec("residual", 2, 4096, 2048, 10, 20, tag="tuned", ppo=(("learning_rate", 1e-3),)),
        RunSpec("scratch-best-constant", 0, 4096, 2048, 10),
        RunSpec("residual-best-constant-observes-own", 1, 4096, 2048, 10),
        RunSpec(
            "residual-beta2",
            0,
            4096,
            2048,
            10,
            robot="arm",
            tag="tuned-floating_peg",
            ppo=(("learning_rate", 1e-4),),
        ),
        RunSpec(
            "scratch",
            1000,
            8192,
            2048,
            5,
            0,
            ppo=tune.setting(0.6, 1e-3)[1],
            tag="n0.6-lr0.001",
            eval_set="calibration",
        ),
    ],
    ids=lambda spec: spec.key,
)
def test_a_run_spec_is_a_view_of_the_tree_it_trains_with(spec):
    """What ``train_and_evaluate`` trains with (the spec's env kwargs, PPO settings, budget,
    curve and final evaluation) is what its tree holds."""
    config = spec.run_config()
    assert config.env.version == STUDY_VERSION == "v3"  # the study's task: the env class's own
    assert PegInHoleEnv.resolve_config(**env_kwargs_of(config.env)) == (
        PegInHoleEnv.resolve_config(**spec.env_kwargs())
    )
    assert config.ppo.settings() == ppo_settings(**spec.ppo_overrides())
    assert (config.budget.total_timesteps, config.budget.n_envs, config.seed) == (
        spec.budget,
        spec.n_envs,
        spec.seed,
    )
    curve = config.evaluation
    assert (curve.curve_interval, curve.curve_episodes, curve.final_episodes) == (
        spec.eval_interval,
        spec.eval_episodes,
        spec.final_episodes,
    )
    assert curve.episode_set == spec.eval_set
    assert config.tuning.tuned == spec.tag.startswith("tuned")
    assert from_dict(json.loads(json.dumps(to_dict(config)))) == config


def test_a_spec_with_a_bad_value_is_refused_by_the_tree():
    with pytest.raises(ppo.RunError, match="budget.total_timesteps must be a positive integer"):
        RunSpec("residual", 0, 0, 2048, 10)


def test_a_tuning_setting_is_dotted_ppo_overrides():
    changes = tune.setting_overrides(0.6, 1e-3)
    assert set(changes) == {"ppo.noise_log_stiffness", "ppo.noise_rotation", "ppo.learning_rate"}
    config = override(DEFAULTS, changes)
    assert config.ppo.noise_log_stiffness == 0.6 and config.ppo.learning_rate == 1e-3
    assert dict(tune.setting(0.6, 1e-3)[1]) == {k[4:]: v for k, v in changes.items()}
    with pytest.raises(ValueError, match="ppo.learning_rate must be a number > 0"):
        tune.setting_overrides(0.6, -1.0)


def test_every_learners_tree_trains_on_its_own_env():
    """Each study learner's tree gives the env its spec gives (on each robot it is defined for)."""
    for name in LEARNERS:
        for robot in ("floating_peg", "arm"):
            try:
                spec = RunSpec(name, 0, 4096, 2048, 10, robot=robot)
            except ppo.RunError:  # a learner on the default robot's best constant
                continue
            tree = spec.run_config()
            assert PegInHoleEnv.resolve_config(**env_kwargs_of(tree.env)) == (
                PegInHoleEnv.resolve_config(**spec.env_kwargs())
            ), spec.key
            assert tree.ppo.settings() == ppo_settings(**spec.ppo_overrides()), spec.key
