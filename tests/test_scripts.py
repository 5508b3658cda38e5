"""The docs' one-off measurement scripts that no other test runs, end to end on a few episodes:
each prints its table with the rows it promises (the figures themselves are the docs', measured
on their full episode sets)."""

from __future__ import annotations

import re

import pytest

from benchmarks import human_prior_speed
from scripts import (
    jamming,
    outcome_depths,
    prior_information,
    render_episode,
    sensitivity,
    timestep_convergence,
)


def test_jamming_tables_each_rotational_stiffness(capsys):
    assert jamming.main(["--episodes", "1"]) == 0
    out = capsys.readouterr().out
    for stiffness in jamming.WRIST["floating_peg"]:
        assert re.search(rf"\| {stiffness:g} \| \d+% ", out)


def test_outcome_depths_tables_each_outcome_of_each_policy(capsys):
    assert outcome_depths.main(["--episodes", "2"]) == 0
    out = capsys.readouterr().out
    assert "| off the axis, median (range), mm | in the fillet | on the top face |" in out
    for offset in re.findall(r"\| success \| \d+ \| [\d.]+ \([\d.-]+\) \| ([\d.]+) ", out):
        assert float(offset) < 1.0  # an inserted peg ends on the hole's axis
    rows = re.findall(r"\| (pure model|expert) \| (\w+) \| (\d+) \|", out)
    counts = {policy: 0 for policy, *_ in rows}
    for policy, _, episodes in rows:
        counts[policy] += int(episodes)
    assert counts == {"pure model": 2, "expert": 2}


def test_outcome_depths_pairs_a_change_episode_by_episode(capsys):
    """Without friction the pure model's peg is dragged off the hole where with friction it went
    in (docs/friction.md, "What friction does"): in the first 25 calibration episodes at least one
    insertion becomes a time-out, the tip farther off the axis than it ever got with friction."""
    assert outcome_depths.main(["--episodes", "25", "--set", "friction=0,0"]) == 0
    out = capsys.readouterr().out
    assert "What friction=0,0 moves, episode by episode" in out
    spread = r"([\d.]+) \([\d.]+-[\d.]+\)"
    rows = re.findall(
        rf"\| (pure model|expert) \| (\w+) -> (\w+) \| (\d+) \| {spread} \| {spread} ", out
    )
    assert all(before != after for _, before, after, *_ in rows)
    for policy in ("pure model", "expert"):
        assert sum(int(n) for name, _, _, n, *_ in rows if name == policy) <= 25
    dragged = [r for r in rows if r[:3] == ("pure model", "success", "timeout")]
    assert dragged and float(dragged[0][5]) > float(dragged[0][4])
    with pytest.raises(SystemExit):
        outcome_depths.main(["--set", "friction"])
    assert "--set must be name=value, name=low,high or name=true|false" in capsys.readouterr().err


def test_outcome_depths_traces_the_experts_stick_slip_at_the_entry(capsys):
    """At ``mu`` 0.6 the expert's episode 2000073 sticks on the fillet (the friction under ``mu N``)
    while the push builds, then breaks free and fails on the side load (docs/friction.md, "What
    friction does"); at its own coefficient it inserts."""
    assert outcome_depths.main(["--set", "friction=0.6,0.6", "--trace", "2000073"]) == 0
    out = capsys.readouterr().out
    assert out.rstrip().endswith("side_load")
    use = [float(row.split("|")[-2]) for row in out.splitlines() if row[2:3].isdigit()]
    assert min(use[-6:-2]) < 0.8 and use[-1] == 1.0  # stuck, then sliding when it fails
    assert outcome_depths.main(["--trace", "2000073"]) == 0
    assert capsys.readouterr().out.rstrip().endswith("success")


def test_prior_information_refuses_too_few_episodes_and_runs_on_ten(capsys):
    assert prior_information.main(["--episodes", "4"]) == 2
    assert "--episodes must be >= 10" in capsys.readouterr().err
    assert prior_information.main(["--episodes", "10", "--replayed-episodes", "1"]) == 0
    assert "|" in capsys.readouterr().out


def test_sensitivity_tables_the_references_under_each_variation(capsys):
    assert sensitivity.main(["--episodes", "2", "--workers", "1"]) == 0
    out = capsys.readouterr().out
    for row in ("pure model K_hat", "expert replay K_star", "best constant"):
        assert re.search(rf"\| {row} \| \d+% \(\d+-\d+\)", out)


def test_timestep_convergence_compares_each_policy_at_two_timesteps(capsys):
    assert timestep_convergence.main(["--episodes", "2"]) == 0
    out = capsys.readouterr().out
    for policy in ("expert replay", "best constant"):
        assert re.search(rf"\| {policy} \| 3.125 \| [0-9.]+% \|.*\| \d+ \([0-9.]+%\) \|", out)
        assert re.search(rf"\| {policy} \| 1.5625 \| [0-9.]+% \|.*\| - \|", out)


def test_render_episode_writes_a_strip_of_three_frames(tmp_path, capsys):
    from PIL import Image

    out = tmp_path / "strip.png"
    argv = ["--robot", "floating_peg", "--width", "64", "--height", "48", "--out", str(out)]
    assert render_episode.main(argv) == 0
    assert Image.open(out).size == (3 * 64, 48)
    assert re.search(r"frames \[0, \d+, \d+\] of \d+", capsys.readouterr().out)


def test_human_prior_speed_prints_its_ratios(capsys):
    argv = ["--configurations", "2000", "--naive-samples", "20", "--no-naive-identification"]
    assert human_prior_speed.main(argv) == 0
    out = capsys.readouterr().out
    assert re.search(r"ratio: [0-9,]+x", out)
    assert re.search(r"identify \(42 samples, 8 starts\): +[0-9.]+ ms", out)


def test_calibrate_tries_another_pair_contact_and_refuses_it_without_pairs(capsys):
    from envs.tasks.peg_in_hole import PegInHoleEnv
    from envs.tasks.peg_in_hole.config import VERSIONS
    from scripts import calibrate

    model = PegInHoleEnv(task=VERSIONS["v4"]).model
    calibrate.pair_contact("320:1:0.3")(model)
    assert (model.pair_solref[:, 1] == -320.0).all()
    assert (model.pair_solreffriction[:, 1] == -1.0).all()
    assert (model.pair_solimp[:, :2] == 0.3).all()
    with pytest.raises(ValueError, match="impedance must lie in"):
        calibrate.pair_contact("320:1:1.5")
    with pytest.raises(SystemExit):
        calibrate.main(["--version", "v3", "--pair-contact", "320:5"])
    assert "v3 has none" in capsys.readouterr().err
    args = ["--version", "v4", "--episodes", "2", "--workers", "1", "--pair-contact", "320:5"]
    assert calibrate.main(args) == 0
    out = capsys.readouterr().out
    row = re.search(r"\| pairs 320:5 \| .*", out).group()
    assert re.search(r"gain rule \(at least 90%\): as it is \d of 2 .*; pairs 320:5 \d of 2", out)
    # each cell paired with the task as it is on the same two episodes
    assert len(re.findall(r"\d+% \([^)]*\) \[-(\d) \+(\d)\]", row)) == 5
    fresh = PegInHoleEnv(task=VERSIONS["v4"]).model  # the patch ends with the script
    assert (fresh.pair_solref[:, 1] == -160.0).all()


def test_calibrate_tries_coulombs_contact_and_refuses_it_without_friction(capsys):
    from scripts import calibrate

    with pytest.raises(SystemExit):
        calibrate.main(["--version", "v3", "--coulomb-stop"])
    assert "TaskConfig.coulomb_stop needs friction" in capsys.readouterr().err
    args = ["--version", "v4", "--episodes", "2", "--workers", "1", "--coulomb-stop"]
    assert calibrate.main(args) == 0
    out = capsys.readouterr().out
    row = re.search(r"\| Coulomb's contact \| .*", out).group()
    assert len(re.findall(r"\d+% \([^)]*\) \[-(\d) \+(\d)\]", row)) == 5
    assert re.search(r"as it is \d of 2 .*; Coulomb's contact \d of 2", out)
    both = "coulomb_stop=true force_limit=1e9"  # one row of two changes
    assert (
        calibrate.main(["--version", "v4", "--episodes", "2", "--workers", "1", "--set", both]) == 0
    )
    row = re.search(rf"\| {both} \| .*", capsys.readouterr().out).group()
    assert not re.search(r"[(,] ?force \d", row)  # no net-force failure with its limit off
