"""PegInHole-v4's friction on the env's own model (``scripts/contact_fidelity.py``: a peg pressed
against a wall of the hole with a known force and slid along it, or pushed at half the friction
limit), its ids, its episodes, its limits and its fields."""

from __future__ import annotations

import dataclasses
import re

import gymnasium as gym
import mujoco
import numpy as np
import pytest

import envs  # noqa: F401  (registers the ids)
from envs.tasks.peg_in_hole import PegInHoleEnv, TaskConfig, contact
from envs.tasks.peg_in_hole.config import VERSIONS
from scripts.contact_fidelity import creep, main, outside_bound, slide

GRID = [(mu, press, speed) for mu in (0.1, 0.6) for press in (3.0, 10.0) for speed in (0.05, 0.2)]


@pytest.mark.parametrize(("mu", "press", "speed"), GRID)
def test_sliding_contact_keeps_its_press_and_coulomb_friction(mu, press, speed):
    """What holds (docs/friction.md, "Contact fidelity", has the whole grid): the mean normal force
    within 2.5% of the press and the friction against the slip within 2% of ``mu N`` at every
    speed, in the steps that slide with the contact closed; at 0.05 m/s no physics step above the
    press by more than max(20%, 1 N) and the contact open in at most 1% of them. At 0.1-0.2 m/s
    the contact still overshoots (by up to 56%) and opens for single steps in the slide's first
    130 ms (not the wrist's rocking: a rigid wrist does the same): the bound here is v3's
    artefact's tenth, not the issue's max(20%, 1 N)."""
    run = slide(mu, press, speed)
    normals = run.normal[run.compared]
    assert normals.mean() == pytest.approx(press, rel=0.025)
    ratio = run.friction_ratio(mu)
    assert len(ratio) > 0.6 * len(normals)  # at 0.6 / 3 N / 0.2 m/s the contact is open in 7 of 32
    assert ratio.mean() == pytest.approx(1.0, rel=0.02)
    overshoot = normals.max() - press
    if speed <= 0.05:
        assert overshoot <= max(0.2 * press, 1.0)
        assert np.mean(normals < 0.5 * press) <= 0.01
    else:
        assert overshoot <= 0.5 * press + 1.0


@pytest.mark.parametrize(("mu", "speed"), [(0.35, 0.2), (0.6, 0.1), (0.6, 0.2)])
def test_constant_speed_sliding_keeps_the_bound_at_1_ms_not_at_the_tasks_step(mu, speed):
    """The slide's start and constant-speed sliding (docs/friction.md, "Why the contact opens"):
    with the speed reached over 90 ms and compared from 30 ms after it, the light, fast slides
    that open the contact at the task's 3.125 ms keep every physics step within max(20%, 1 N) of
    a 3 N press at 1 ms, to the hole's bottom."""
    rig = {"ramp": 0.09, "end": 0.0345}
    fine = slide(mu, 3.0, speed, physics_timestep=0.001, **rig)
    coarse = slide(mu, 3.0, speed, **rig)
    assert not outside_bound(fine.normal[fine.compared], 3.0).any()
    assert outside_bound(coarse.normal[coarse.compared], 3.0).any()


def test_the_friction_damping_is_what_keeps_sliding_friction_coulomb():
    """Why the pairs' friction damping is 5 and not lower, though a lower one ends the
    bounce sooner (docs/friction.md, "Why the contact opens"): at 0.5 a peg sliding at
    0.05 m/s under 10 N (``mu`` 0.6) is pushed on by its friction in some steps (the friction
    against the slip negative); at the task's 5 it opposes the slip with at least 0.92 ``mu N``
    in every step."""
    assert -contact.SOLREFFRICTION[1] == 5.0
    assert slide(0.6, 10.0, 0.05, friction_damping=0.5).friction_ratio(0.6).min() < 0.0
    assert slide(0.6, 10.0, 0.05).friction_ratio(0.6).min() >= 0.92


def test_contact_fidelity_refuses_bad_settings_and_traces_a_slide(capsys):
    for flags, message in (
        (["--normal-damping", "-1"], "normal damping must be >= 0, got -1.0"),
        (["--impedance", "1"], "impedance must lie in (0, 1), got 1.0"),
        (["--end", "0.04"], "0 < start < end <= 0.0345 m"),
        (["--press", "3", "0"], "--press must be positive, got [3.0, 0.0]"),
        (["--mu", "-0.1"], "--mu must be >= 0, got [-0.1]"),
    ):
        with pytest.raises(SystemExit):
            main(flags)
        assert message in capsys.readouterr().err
    with pytest.raises(ValueError, match="friction damping must be >= 0"):
        contact.set_pair_contact(PegInHoleEnv(task=VERSIONS["v4"]).model, friction_damping=-2.0)
    assert main(["--trace", "0.35", "3", "0.2"]) == 0
    rows = [line for line in capsys.readouterr().out.splitlines() if line[2:3].isdigit()]
    assert len(rows) == int((0.030 - 0.004) / 0.2 / 0.003125)
    assert {int(row.split("|")[-2]) for row in rows} & {0}  # the contact opens in some step
    assert main(["--mu", "0.6", "--press", "3", "5", "--speed", "0.2"]) == 0
    out = capsys.readouterr().out
    assert "| 0.6 | 5 | 0.2 |" in out
    assert "in a physics step: 2 of 2 " in out  # both leave the bound at 3.125 ms


def test_friction_against_the_slip_reads_the_friction_on_the_peg():
    """The rig's friction, measured per contact against the peg's slip there, against the
    generalized force the contacts put on the slide's axis (the wall's normals are across it):
    equal while the peg slides down the wall."""
    from scripts.contact_fidelity import friction_against_slip, pressed_peg

    env, actuators = pressed_peg(0.35, 5.0, start=0.012)
    model, data = env.model, env.data
    z = model.jnt_dofadr[model.joint("z").id]
    checked = 0
    for k in range(40):
        data.ctrl[actuators[2]] = -0.012 - 0.1 * k * model.opt.timestep
        mujoco.mj_step(model, data)
        normal, _ = env.task.contact_load()
        if k >= 10 and normal > 0.0 and data.qvel[z] < -0.05:
            assert friction_against_slip(env) == pytest.approx(data.qfrc_constraint[z], rel=0.02)
            checked += 1
    assert checked > 20


@pytest.mark.parametrize("mu", [0.1, 0.6])
def test_no_creep_at_half_the_friction_limit_and_a_slide_above_it(mu):
    """Pressed with 5 N, pushed along the wall at half ``mu N`` the peg creeps < 0.05 mm/s and
    stays off the next wall; the control, 1.5 ``mu N``, slides it there (0.25-0.3 mm)."""
    rate, moved = creep(mu, 5.0, 0.5)
    assert abs(rate) < 0.05e-3 and moved < 0.15e-3
    _, moved = creep(mu, 5.0, 1.5)
    assert moved > 0.25e-3


def test_v4_ids_add_friction_and_v3_stays_frictionless():
    v3, v4 = gym.make("PegInHole-v3").unwrapped, gym.make("PegInHoleArm-v4").unwrapped
    assert v3.model.npair == 0 and v3.model.opt.noslip_iterations == 0
    assert v4.model.npair > 0 and v4.model.opt.noslip_iterations > 0
    assert v4.config.robot == "arm"
    assert v4.task_config == VERSIONS["v4"].with_robot_gain(2.6, "arm")
    _, info = v3.reset(seed=1)
    v4.reset(seed=1)
    low, high = VERSIONS["v4"].friction
    assert low <= v4.task.friction_coefficient <= high
    assert np.all(v4.model.pair_friction[:, :2] == v4.task.friction_coefficient)
    _, _, _, _, info = v4.step(np.zeros(v4.action_space.shape))
    assert {"normal_force", "friction_coefficient", "friction_use"} <= set(info)
    v3.close()
    v4.close()


def test_v4_arm_takes_its_recalibrated_gain_and_a_given_gain_wins():
    """v4's arm scales the human stiffness by 3.4 (its calibration), not the arm's 2.6: the same
    episode's K_star and K_hat, scaled by 3.4 / 2.6; the floating peg keeps its 1.9, v3 its gains,
    and a ``task.stiffness_gain`` given wins."""
    gains = {
        ("PegInHoleArm-v4", None): 3.4,
        ("PegInHole-v4", None): 1.9,
        ("PegInHoleArm-v3", None): 2.6,
        ("PegInHoleArm-v4", 2.0): 2.0,
    }
    for (env_id, given), gain in gains.items():
        overrides = {} if given is None else {"overrides": {"task.stiffness_gain": given}}
        env = gym.make(env_id, **overrides).unwrapped
        assert env.task_config.stiffness_gain == gain, env_id
        env.close()
    v3 = PegInHoleEnv(mode="scratch", robot="arm")
    v4 = PegInHoleEnv(mode="scratch", robot="arm", task=VERSIONS["v4"])
    v3.reset(seed=5)
    v4.reset(seed=5)
    for schedule in ("expert", "prior"):
        scaled = getattr(v3.episode, schedule).matrices * (3.4 / 2.6)
        np.testing.assert_allclose(getattr(v4.episode, schedule).matrices, scaled, rtol=1e-9)


def test_v4_episode_is_v3_episode_with_a_coefficient():
    """The coefficient has a generator of its own: the v3 draws are untouched."""
    v3 = PegInHoleEnv(mode="scratch")
    v4 = PegInHoleEnv(mode="scratch", task=VERSIONS["v4"])
    coefficients = set()
    for seed in range(3):
        v3.reset(seed=seed)
        v4.reset(seed=seed)
        np.testing.assert_array_equal(v3.episode.reference, v4.episode.reference)
        np.testing.assert_array_equal(v3.episode.hole_position, v4.episode.hole_position)
        assert v3.episode.friction_coefficient == 0.0
        coefficients.add(v4.episode.friction_coefficient)
    assert len(coefficients) == 3


def test_summed_normal_force_limit_ends_the_episode():
    """A squeeze the net force does not show: a low summed-normal limit ends a stiff descent."""
    task = dataclasses.replace(VERSIONS["v4"], normal_force_limit=2.0, stall_seconds=None)
    env = PegInHoleEnv(mode="scratch", task=task)
    env.reset(seed=0)
    info, done = {}, False
    while not done:
        _, _, terminated, truncated, info = env.step(env.stiffness_to_action(np.eye(3) * 3000.0))
        done = terminated or truncated
    assert info["failure"] == "normal_force" and info["normal_force"] > 2.0


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("friction", (0.6, 0.1)),
        ("friction", (-0.1, 0.2)),
        ("normal_force_limit", 0.0),
        ("stall_seconds", 3.0),
        ("stall_seconds", float("nan")),
        ("stall_progress", 0.0),
        ("robot_gains", (("armm", 3.0),)),
        ("robot_gains", (("arm", 0.0),)),
        ("robot_gains", (("arm", 3.0), ("arm", 3.4))),
    ],
)
def test_v4_fields_refuse_bad_values(field, value):
    with pytest.raises(ValueError, match=f"TaskConfig.{field}"):
        TaskConfig(**{"friction": (0.1, 0.6), field: value})


@pytest.mark.parametrize("field", ["normal_force_limit", "stall_seconds"])
def test_v4_limits_need_the_frictional_contact(field):
    """Both read v4's per-contact sensor, which only the frictional model has."""
    with pytest.raises(ValueError, match=f"TaskConfig.{field} needs friction"):
        TaskConfig(**{field: 0.5})


def test_fuzzing_v4_finds_nothing_non_finite():
    """A short ``scripts/fuzz.py`` run (the docs' has 100k steps per robot): every mode, actions in
    the box, at its corners and zero."""
    from scripts.fuzz import fuzz

    result = fuzz("v4", "floating_peg", 600, seed=1)
    assert result["steps"] == 600 and result["episodes"] >= 12
    assert result.get("non-finite", 0) == 0 and result.get("unstable", 0) == 0


def test_a_v4_run_records_its_task_in_its_env_kwargs():
    """``train/ppo.py --version v4``: the run's env kwargs (what its evaluation, its reference rows
    and ``evaluate_runs.py`` rebuild the env from) make the v4 task, through JSON and back."""
    import json

    from envs.tasks.peg_in_hole.config import version_overrides
    from train.ppo import Args
    from train.provenance import run_config
    from train.run_config import env_kwargs_of

    assert version_overrides("v3") == {}
    kwargs = json.loads(json.dumps(env_kwargs_of(Args(version="v4", robot="arm"))))
    config = PegInHoleEnv.resolve_config(**kwargs)
    assert config.task == VERSIONS["v4"] and config.robot == "arm"
    assert run_config(Args(version="v4", robot="arm"), kwargs, None)["env_id"] == "PegInHoleArm-v4"
    with pytest.raises(ValueError, match="version must be one of"):
        version_overrides("v9")


def test_the_stall_needs_its_whole_window_of_held_pushing_without_depth():
    """0.5 s at 50 ms: the 10th consecutive held push with < 0.1 mm of depth since the step before
    the first stalls; a step that does not push, or 0.1 mm of depth, starts the count again."""
    from envs.tasks.peg_in_hole.stall import StallCheck

    check = StallCheck(VERSIONS["v4"], 0.05)
    assert check.window == 10
    check.reset(0.001)
    assert not any(check.update(0.001, True) for _ in range(9))
    assert check.update(0.001 + 0.99e-4, True)  # the 10th: 0.099 mm in 0.5 s
    check.reset(0.001)
    for _ in range(9):
        check.update(0.001, True)
    check.update(0.001, False)  # released: the count starts again
    assert not any(check.update(0.001, True) for _ in range(9))
    assert check.update(0.001, True)
    check.reset(0.0)
    depths = 0.0101e-3 * np.arange(1, 11)  # 0.101 mm over the window: progress, not a stall
    assert not any(check.update(d, True) for d in depths)
    # held: a sliding peg (the cable dragging it across the top face) is not stalled
    assert StallCheck.pushing(2e-3, 5.0, 1.0, 1e-3)
    assert not StallCheck.pushing(2e-3, 5.0, 1.0, 20e-3)
    assert not StallCheck.pushing(0.5e-3, 5.0, 1.0, 1e-3)  # no push
    assert not StallCheck.pushing(2e-3, 0.5, 1.0, 1e-3)  # no contact to speak of
    assert not StallCheck.pushing(2e-3, 5.0, 0.5, 1e-3)  # friction not what holds it


def test_tilted_peg_against_whitney_on_a_stiff_and_a_compliant_support():
    """``scripts/whitney.py`` (docs/friction.md, "Tilted peg against Whitney's conditions", has
    the whole grid and why it agrees in 11 of 18): at 0.04 rad and 0.1 mm the rigid analysis puts
    two-point contact at 9.5 mm; the stiff support (1000 N m/rad) stalls past it, short of 20 mm
    (the walls give about 7 um/N, so deeper than the rigid 9.5 mm), the compliant one (2 N m/rad)
    inserts; at 0.01 rad there is no two-point contact before 20 mm and both insert. What does not
    hold is pinned too: at 0.02 rad the stiff support the rigid analysis jams inserts through the
    walls' give."""
    from scripts.whitney import (
        COMPLIANT,
        STIFF,
        Case,
        geometry_of,
        predict,
        required_push,
        simulate,
    )

    env = PegInHoleEnv(mode="scratch", task=VERSIONS["v4"])
    geometry = geometry_of(env)
    env.close()
    stiff, compliant = Case(0.04, 0.1e-3, 0.35, STIFF), Case(0.04, 0.1e-3, 0.35, COMPLIANT)
    prediction = predict(stiff, geometry)
    assert prediction.outcome == "stall" and prediction.two_point == pytest.approx(9.5e-3, abs=1e-4)
    result = simulate(stiff)
    assert result.outcome == "stall" and prediction.two_point < result.depth < 0.02
    assert simulate(compliant).outcome == "insert"
    for support in (STIFF, COMPLIANT):
        case = Case(0.01, 0.1e-3, 0.35, support)
        assert predict(case, geometry).outcome == "insert" and simulate(case).outcome == "insert"
    shallow = Case(0.02, 0.1e-3, 0.35, STIFF)
    assert predict(shallow, geometry).outcome == "stall" and simulate(shallow).outcome == "insert"
    # the largest push the compliant support needs, mu K theta^2 / (2 (D - d)) at l = 2 h_2
    case = Case(0.04, 0.1e-3, 0.6, COMPLIANT)
    needed = max(required_push(h, case, geometry) for h in np.linspace(5e-3, 15e-3, 101))
    assert needed == pytest.approx(0.6 * 2.0 * 0.04**2 / (2 * 0.2e-3), rel=0.1)


def test_a_slowing_peg_jams_where_the_friction_rows_brake_like_coulombs_friction():
    """docs/friction.md, "Tilted peg against Whitney's conditions": at a 2 N push the stiff
    support at 0.02 rad and ``mu`` 0.35, which the rigid analysis jams at 14.5 mm, slides through
    with the task's friction rows (a damper below the cone: under ``mu N`` while it slows) and
    jams, at ``mu N``, with their damping raised from 5 to 50."""
    from scripts.whitney import STIFF, Case, simulate

    case = Case(0.02, 0.1e-3, 0.35, STIFF, 2.0)
    task = simulate(case)
    assert task.outcome == "insert" and task.sliding_friction < 0.5
    braked = simulate(case, friction_damping=50.0)
    assert braked.outcome == "stall" and 0.0145 < braked.depth < 0.018
    assert braked.sliding_friction == pytest.approx(1.0, abs=0.05)


def test_calibrate_says_the_experts_count_against_the_gain_rule_unrounded():
    """The table rounds to whole percent, so the floating peg's 179 of 200 read 90%; the rule's
    line gives the count and says it is under 90% (docs/friction.md, "Calibration")."""
    from scripts.calibrate import gain_rule_line

    line = gain_rule_line([("as it is", 179), ("gain 3.4", 180)], 200)
    assert "as it is 179 of 200 (89.5%, under)" in line
    assert "gain 3.4 180 of 200 (90.0%, meets)" in line


def test_the_held_out_check_tables_the_references_on_unused_fresh_episodes(capsys):
    """``scripts/held_out_check.py``: the map's reference rows and the version's stored best
    constant on fresh-set seeds past the map's own (docs/friction.md, "Calibration")."""
    from scripts.held_out_check import main

    assert main(["--robot", "arm", "--first", "300", "--episodes", "2", "--workers", "1"]) == 0
    said = capsys.readouterr().out
    assert (
        "arm v4, fresh-set episodes 300-301" in said and "train/best_constants/v4/arm.json" in said
    )
    assert said.count("| expert replay K_star |") == 1 and "best constant #1 (CMA-ES)" in said
    with pytest.raises(SystemExit):
        main(["--first", "-1"])


def test_a_slide_let_go_runs_on_at_the_friction_dampings_rate_not_coulombs():
    """docs/friction.md, "A slide let go": with the drive let go, Coulomb's friction (applied
    explicitly) stops the peg in v^2 / (2 mu N / M); the task's contact, whose friction rows are a
    damper of about 10 1/s below the cone, lets it run about v / 10 1/s whatever the coefficient,
    and a friction damping of 50 brings it back to Coulomb's distance."""
    from scripts.friction_stop import PRESS, let_go

    mass = PegInHoleEnv(task=VERSIONS["v4"]).model.body("handle").subtreemass[0]
    for mu in (0.35, 0.6):
        speed, reference = let_go(mu, 0.05, coulomb=True)
        assert reference == pytest.approx(speed**2 / (2 * mu * PRESS / mass), rel=0.2)
        _, ran = let_go(mu, 0.05)
        assert ran == pytest.approx(speed / 10.0, rel=0.1) and ran > 4 * reference
        _, stiff = let_go(mu, 0.05, friction_damping=50.0)
        assert stiff == pytest.approx(reference, rel=0.2)


def test_recording_every_physics_step_keeps_the_episodes(monkeypatch):
    """friction_stop.py's per-physics-step view runs the same episodes as the env's own loop."""
    from agents.stiffness_choices import MapEntry, evaluate_entry_records
    from scripts.friction_stop import record_every_physics_step

    entry, seeds = MapEntry("expert", "expert"), [2_000_000 + i for i in range(6)]
    _, plain = evaluate_entry_records(entry, seeds, {"task": VERSIONS["v4"]})
    calls, make = [], envs.make

    def recording_make(**kwargs):
        env = make(**kwargs)
        record_every_physics_step(env.unwrapped.task, lambda: calls.append(1))
        return env

    monkeypatch.setattr(envs, "make", recording_make)
    _, stepped = evaluate_entry_records(entry, seeds, {"task": VERSIONS["v4"]})
    assert [(r.outcome, r.final_depth) for r in stepped] == [
        (r.outcome, r.final_depth) for r in plain
    ]
    assert len(calls) > 16 * len(plain)  # every physics step was seen


def test_the_tasks_sliding_contacts_are_tabled_with_their_share_under_coulomb(capsys):
    from scripts.friction_stop import main as friction_stop

    assert friction_stop(["--task-episodes", "2"]) == 0
    shares = r"\| (expert|pure model) \| (\d+) \| (\d+)% \| (\d+)% \| (\d+)% \|"
    rows = re.findall(shares, capsys.readouterr().out)
    assert [name for name, *_ in rows] == ["expert", "pure model"]
    for _, n, at, under, along in rows:  # every sliding contact in one of the three, rounded
        assert int(n) > 0 and 98 <= int(at) + int(under) + int(along) <= 102
    with pytest.raises(SystemExit):
        friction_stop(["--task-episodes", "-1"])
    assert "--task-episodes must be >= 0, got -1" in capsys.readouterr().err
