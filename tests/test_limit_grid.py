"""``scripts/limit_grid.py``: the success it counts offline under a limit is the env's own with that
limit on, episode for episode."""

from __future__ import annotations

import re

import gymnasium as gym
import numpy as np
import pytest

import envs
from agents.evaluation import evaluation_seeds, run_episode
from agents.stiffness_choices import MapEntry, constant_entry, policy_factory
from scripts import limit_grid

OVERRIDES = {"task.coulomb_stop": True, "task.stiffness_gain": 2.6}


@pytest.mark.parametrize(
    "entry",
    [MapEntry("expert", "expert"), constant_entry("stiff", np.diag([6000.0, 6000.0, 6000.0]))],
)
def test_the_offline_count_is_the_envs_with_the_limits_on(entry):
    seeds = evaluation_seeds(8, "calibration")
    offline = limit_grid.recorded_episodes("floating_peg", entry, seeds, OVERRIDES)
    env = gym.make(
        envs.env_id("v4", "floating_peg"),
        mode=entry.mode,
        stiffness_source=entry.source,
        overrides=OVERRIDES,
    )
    config = env.unwrapped.task.config
    limits = (config.force_limit, config.lateral_force_limit, config.normal_force_limit)
    policy = policy_factory(entry)(env)
    online = [run_episode(env, policy, seed).success for seed in seeds]
    counted = [limit_grid.success_under([e], limits, 1) == 1.0 for e in offline]
    assert counted == online
    if entry.kind == "constant":
        assert not all(online)  # the limits end some of these episodes


def test_a_window_reads_the_mean_and_the_script_prints_its_grid(capsys):
    loads = np.array([[10.0, 0.0, 0.0], [50.0, 0.0, 0.0], [10.0, 0.0, 0.0], [10.0, 0.0, 0.0]])
    np.testing.assert_allclose(limit_grid.peak(loads, 1), [50.0, 0.0, 0.0])
    np.testing.assert_allclose(limit_grid.peak(loads, 2), [30.0, 0.0, 0.0])
    episode = {"success": True, "loads": loads}
    assert limit_grid.success_under([episode], (40.0, 10.0, 60.0), 1) == 0.0
    assert limit_grid.success_under([episode], (40.0, 10.0, 60.0), 2) == 1.0
    arguments = ["--episodes", "1", "--net", "40", "--side", "10", "--window-ms", "3.125", "12.5"]
    assert limit_grid.main(arguments) == 0
    out = capsys.readouterr().out
    assert len(re.findall(r"^\| (3\.125|12\.5) \| 40 / 10 \|", out, re.M)) == 2
    with pytest.raises(SystemExit):
        limit_grid.main(["--side", "0"])
    assert "--side must be positive" in capsys.readouterr().err
