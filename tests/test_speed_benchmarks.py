"""The speed benchmarks run end to end: ``env_speed.py``'s ratio and breakdown, ``ppo_speed.py``'s
and ``friction_speed.py``'s ratios and ``coulomb_pass_time.py``'s times are measured figures (not
asserted fast: timings belong to the benchmarks, not to the tests)."""

from __future__ import annotations

import re

import pytest

from benchmarks import coulomb_pass_time, env_speed, friction_speed, ppo_speed, study_speed
from envs.tasks.peg_in_hole import coulomb_compiled


@pytest.mark.parametrize(
    "robot, seeding", [("floating_peg", []), ("arm", []), ("floating_peg", ["--reseed"])]
)
def test_env_speed_prints_its_ratio_and_where_a_step_goes(robot, seeding, capsys):
    arguments = ["--robot", robot, "--episodes", "2", "--repeats", "1", "--breakdown", *seeding]
    assert env_speed.main(arguments) == 0
    out = capsys.readouterr().out
    assert ("seeded every episode" in out) == bool(seeding)
    ratio, pairs = re.search(r"ratio env / raw: ([0-9.]+) \(pairs: ([0-9., ]+)\)", out).groups()
    assert [float(ratio)] == [float(pair) for pair in pairs.split(", ")]  # one pass: its own ratio
    assert float(ratio) > 0
    parts = re.search(
        r"physics (\d+) us, the rest of step (\d+) us, resets (\d+) us \((\d+) us per episode "
        r"of ([0-9.]+) steps\)",
        out,
    )
    physics, rest, resets, per_episode, length = map(float, parts.groups())
    assert physics > 0 and rest > 0 and resets > 0
    assert per_episode == pytest.approx(resets * length, rel=0.05, abs=2)
    assert 1 <= length <= 50  # 2.5 s at 20 Hz at most


def test_env_speed_reports_mj_steps_stages_at_the_timestep_asked(capsys):
    arguments = ["--episodes", "2", "--repeats", "1", "--stages", "--physics-timestep", "0.0025"]
    assert env_speed.main(arguments) == 0
    out = capsys.readouterr().out
    assert "20 physics steps of 2.5 ms per env step" in out
    stages = dict(re.findall(r"\| ([a-z_: ()]+) \| ([0-9.]+) \|", out))
    total = float(stages.pop("mj_step"))
    assert len(stages) == 9 and all(float(value) >= 0 for value in stages.values())
    assert 0 < sum(map(float, stages.values())) <= total * 1.05  # stages within the step


def test_ppo_speed_compares_the_env_with_a_null_env(capsys):
    assert ppo_speed.main(["--steps", "512", "--n-envs", "2"]) == 0
    out = capsys.readouterr().out
    env, null = (
        float(re.search(rf"PPO on {name}.*:\s+([0-9,]+) frames/s", out).group(1).replace(",", ""))
        for name in ("PegInHole-v3", "a null env")
    )
    ratio = float(re.search(r"ratio env / null: ([0-9.]+)", out).group(1))
    assert env > 0 and null > 0
    assert ratio == pytest.approx(env / null, abs=0.01)  # the ratio of the two printed rates


def test_ppo_speed_times_v4_against_v3_side_by_side(capsys):
    arguments = ["--steps", "256", "--n-envs", "2", "--versions", "--rounds", "2"]
    assert ppo_speed.main(arguments) == 0
    out = capsys.readouterr().out
    rows = re.findall(r"\| (\d) \| ([0-9,]+) \| ([0-9,]+) \| ([0-9.]+) \|", out)
    assert [row[0] for row in rows] == ["0", "1"]
    ratios = [float(row[3]) for row in rows]
    median = float(re.search(r"over v3's: ([0-9.]+) \(median of 2\)", out).group(1))
    assert median == pytest.approx(sum(ratios) / 2, abs=0.01)


def test_ppo_speed_times_v4_at_a_finer_step_beside_v3_and_refuses_it_alone(capsys):
    real, _ = ppo_speed.venvs(2, None, "v4", 0.0015625)
    env = real.venv.envs[0].unwrapped
    assert env.model.opt.timestep == 0.0015625 and env.task_config.friction != (0.0, 0.0)
    arguments = ["--steps", "256", "--n-envs", "2", "--versions", "--rounds", "1"]
    assert ppo_speed.main([*arguments, "--physics-timestep", "0.0015625"]) == 0
    out = capsys.readouterr().out
    assert "| v4 at 1.5625 ms frames/s |" in out
    assert re.search(r"v4 at 1.5625 ms's training time per frame over v3's: [0-9.]+", out)
    for bad, message in (
        (["--versions", "--physics-timestep", "0"], "must be positive, got 0.0"),
        (["--physics-timestep", "0.001"], "--physics-timestep goes with --versions"),
    ):
        with pytest.raises(SystemExit):
            ppo_speed.main(bad)
        assert message in capsys.readouterr().err


def test_ppo_speed_times_coulombs_contact_beside_v3_and_refuses_it_alone(capsys):
    from envs.tasks.peg_in_hole import coulomb_compiled

    real, _ = ppo_speed.venvs(2, None, "v4", None, coulomb_stop=True)
    task = real.venv.envs[0].unwrapped.task
    assert task.config.coulomb_stop
    if coulomb_compiled.AVAILABLE:
        assert task._advance is coulomb_compiled.advance
    arguments = ["--steps", "256", "--n-envs", "2", "--versions", "--rounds", "1"]
    assert ppo_speed.main([*arguments, "--coulomb-stop"]) == 0
    out = capsys.readouterr().out
    assert f"| {ppo_speed.COULOMB_STOP} frames/s |" in out
    assert re.search(f"{ppo_speed.COULOMB_STOP}'s training time per frame over v3's: [0-9.]+", out)
    with pytest.raises(SystemExit):
        ppo_speed.main(["--coulomb-stop"])
    assert "--coulomb-stop goes with --versions" in capsys.readouterr().err


def test_friction_speed_times_v3_v4_and_v4_with_every_pair(capsys):
    arguments = ["--episodes", "1", "--repeats", "1", "--every-pair"]
    assert friction_speed.main(arguments) == 0
    out = capsys.readouterr().out
    for version in ("`v3`", "`v4`", f"`{friction_speed.EVERY_PAIR}`"):
        assert f"| {version} | " in out
    assert re.search(r"v4 / v3 steps per second: [0-9.]+", out)
    assert re.search(r"v4 / v4 with every pair collided: [0-9.]+", out)


def test_friction_speed_prices_coulombs_stop(capsys):
    arguments = ["--episodes", "1", "--repeats", "1", "--coulomb-stop"]
    assert friction_speed.main(arguments) == 0
    out = capsys.readouterr().out
    assert f"| `{friction_speed.COULOMB_STOP}` | " in out
    assert re.search(r"v4 / v4 with Coulomb's stop steps per second: [0-9.]+", out)


def test_friction_speed_prices_a_finer_timestep_and_refuses_a_bad_one(capsys):
    arguments = ["--episodes", "1", "--repeats", "1", "--physics-timestep", "0.0015625"]
    assert friction_speed.main(arguments) == 0
    out = capsys.readouterr().out
    assert "| `v4 at 1.5625 ms` | " in out
    assert re.search(r"v4 / v4 at 1.5625 ms steps per second: [0-9.]+", out)
    with pytest.raises(SystemExit):
        friction_speed.main(["--physics-timestep", "-0.001"])
    assert "--physics-timestep must be positive, got -0.001" in capsys.readouterr().err


@pytest.mark.slow
def test_ppo_speed_undoes_each_learner_change_on_its_own(capsys):
    assert ppo_speed.main(["--steps", "512", "--n-envs", "2", "--ablate"]) == 0
    out = capsys.readouterr().out
    for label in ppo_speed.LEARNER_CHANGES:
        assert f"| {label} |" in out
    curve_point = r"a curve point \(50 episodes, median of 2\): [0-9.]+ s .* [0-9.]+ s through"
    assert re.search(curve_point, out)


@pytest.mark.integration
@pytest.mark.slow
def test_study_speed_times_runs_alone_and_in_pairs_against_another_checkout(capsys, tmp_path):
    """``--old`` here is this very checkout (any tree with ``train/study_runs.py`` will do)."""
    root = study_speed.ROOT
    arguments = ["--old", str(root), "--budget", "512", "--eval-interval", "512"]
    arguments += ["--eval-episodes", "1", "--final-episodes", "1"]
    assert study_speed.main(arguments) == 0
    out = capsys.readouterr().out
    rows = re.findall(r"\| (old|new) \| ([12]) \| (\d+) \| ([0-9,]+) \| (\d+) \| 16 \|", out)
    assert sorted((code, count) for code, count, *_ in rows) == [
        ("new", "1"), ("new", "2"), ("old", "1"), ("old", "2")
    ]  # fmt: skip
    assert re.search(r"speed-up, 2 at once: [0-9.]+x", out)
    with pytest.raises(SystemExit):
        study_speed.main(["--old", str(tmp_path)])  # not a checkout


@pytest.mark.skipif(not coulomb_compiled.AVAILABLE, reason="needs numba")
def test_coulomb_pass_time_times_the_pass_warm_and_cold(capsys):
    assert coulomb_pass_time.main(["--episodes", "1"]) == 0
    out = capsys.readouterr().out
    for start in ("cold, from MuJoCo's forces", "warm, as in the task"):
        number = r" [0-9.]+ \|"
        assert re.search(rf"\| {start} \| \d+ \|" + 4 * number + r" \d+ \|", out)
    with pytest.raises(SystemExit):
        coulomb_pass_time.main(["--episodes", "0"])
