"""The speed benchmarks run end to end: ``env_speed.py``'s ratio and breakdown, ``ppo_speed.py``'s
ratio are measured figures (not asserted fast: timings belong to the benchmarks, not to the
tests)."""

from __future__ import annotations

import re

import pytest

from benchmarks import env_speed, ppo_speed


@pytest.mark.parametrize(
    "robot, seeding", [("floating_peg", []), ("arm", []), ("floating_peg", ["--reseed"])]
)
def test_env_speed_prints_its_ratio_and_where_a_step_goes(robot, seeding, capsys):
    arguments = ["--robot", robot, "--episodes", "2", "--repeats", "1", "--breakdown", *seeding]
    assert env_speed.main(arguments) == 0
    out = capsys.readouterr().out
    assert ("seeded every episode" in out) == bool(seeding)
    ratio = float(re.search(r"ratio env / raw: ([0-9.]+)", out).group(1))
    assert 0.05 < ratio < 2.0
    parts = re.search(
        r"physics (\d+) us, the rest of step (\d+) us, resets (\d+) us \((\d+) us per episode "
        r"of ([0-9.]+) steps\)",
        out,
    )
    physics, rest, resets, per_episode, length = map(float, parts.groups())
    assert physics > 0 and rest > 0 and resets > 0
    assert per_episode == pytest.approx(resets * length, rel=0.05, abs=2)
    assert 1 <= length <= 50  # 2.5 s at 20 Hz at most


def test_ppo_speed_compares_the_env_with_a_null_env(capsys):
    ppo_speed.main(steps=512, n_envs=1)
    ratio = float(re.search(r"ratio env / null: ([0-9.]+)", capsys.readouterr().out).group(1))
    assert 0.0 < ratio < 2.0
