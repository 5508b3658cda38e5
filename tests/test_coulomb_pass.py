"""Coulomb's stop (``envs.tasks.peg_in_hole.coulomb_pass``, ``TaskConfig.coulomb_stop``): the step
is MuJoCo's own without the pass, the pass gives Coulomb's friction on a box (sticking, sliding,
stopping) where MuJoCo's no-slip pass brakes a slip at the friction rows' damping, and the task
and the rigs take it."""

from __future__ import annotations

import copy
import dataclasses
import math

import gymnasium as gym
import mujoco
import numpy as np
import pytest

import envs
from envs.tasks.peg_in_hole import coulomb_pass
from envs.tasks.peg_in_hole.config import VERSIONS, TaskConfig
from envs.tasks.peg_in_hole.contact import SOLIMP, SOLREF, SOLREFFRICTION
from scripts import contact_fidelity, friction_stop, whitney

G = 9.81
BOX = """
<mujoco>
  <option timestep="0.003125" integrator="implicitfast" cone="elliptic"
          noslip_iterations="{noslip}" gravity="{gx} 0 {gz}"/>
  <worldbody>
    <geom name="floor" type="plane" size="2 2 0.1"/>
    <body name="box" pos="0 0 0.02">
      <freejoint/>
      <geom name="box" type="box" size="0.05 0.05 0.02" mass="1.2" contype="0" conaffinity="0"/>
    </body>
  </worldbody>
  <contact>
    <pair geom1="box" geom2="floor" condim="3" friction="{mu} {mu} 0.005 0.0001 0.0001"
          solref="{solref}" solimp="{solimp}" solreffriction="{solreffriction}"/>
  </contact>
</mujoco>"""


def box(mu: float, theta: float = 0.0, noslip: int = 0) -> tuple[mujoco.MjModel, mujoco.MjData]:
    """A 1.2 kg box on a floor with ``v4``'s pair settings, gravity tilted by ``theta`` along x."""
    numbers = {
        name: " ".join(f"{v:g}" for v in values)
        for name, values in (
            ("solref", SOLREF),
            ("solimp", SOLIMP),
            ("solreffriction", SOLREFFRICTION),
        )
    }
    xml = BOX.format(
        mu=mu, gx=G * math.sin(theta), gz=-G * math.cos(theta), noslip=noslip, **numbers
    )
    model = mujoco.MjModel.from_xml_string(xml)
    return model, mujoco.MjData(model)


def run_on(mu: float, speed: float, step, noslip: int) -> float:
    """How far the settled box runs when set sliding at ``speed`` (m/s) along x."""
    model, data = box(mu, noslip=noslip)
    for _ in range(100):
        step(model, data)
    data.qvel[0], start = speed, data.qpos[0]
    for _ in range(2000):
        step(model, data)
        if abs(data.qvel[0]) < 1e-4:
            break
    return data.qpos[0] - start


def test_the_step_is_mujocos_own_without_the_pass(monkeypatch):
    """``coulomb_step`` is ``mj_step`` taken apart: with the pass a no-op, a pressed, sliding peg
    moves bit for bit as under ``mj_step`` (the no-slip pass off in both)."""
    runs = []
    for stepper in ("mj_step", "coulomb_step"):
        if stepper == "coulomb_step":
            monkeypatch.setattr(coulomb_pass, "contact_pass", lambda model, data: None)
        step = mujoco.mj_step if stepper == "mj_step" else coulomb_pass.coulomb_step
        env, actuators = contact_fidelity.pressed_peg(0.35, 5.0, start=0.01)
        model, data = env.model, env.data
        model.opt.noslip_iterations = 0
        for k in range(200):
            data.ctrl[actuators[2]] = -0.01 - 0.1 * (k + 1) * model.opt.timestep
            step(model, data)
        assert data.ncon > 0
        runs.append(np.concatenate((data.qpos, data.qvel, data.sensordata)))
    np.testing.assert_array_equal(runs[0], runs[1])


def test_mujocos_no_slip_pass_brakes_a_slip_at_the_damping_over_d_max():
    """Why ``v4``'s slide let go runs on: each friction row's reference is ``-B v``, ``B`` the
    pairs' friction damping over their impedance (5 / 0.5), which MuJoCo's no-slip pass solves
    against (``efc_b = J qacc_smooth - aref``)."""
    env, _ = contact_fidelity.pressed_peg(0.35, 5.0, start=0.01)
    data = env.data
    rows = np.concatenate([[a + 1, a + 2] for a in data.contact.efc_address[: data.ncon]])
    assert len(rows) >= 8 and np.abs(data.efc_vel[rows]).max() > 0
    rate = -SOLREFFRICTION[1] / SOLIMP[0]
    np.testing.assert_allclose(data.efc_aref[rows], -rate * data.efc_vel[rows], rtol=1e-9)


@pytest.mark.parametrize(("mu", "theta"), [(0.35, 0.25), (0.6, 0.5), (0.35, 0.5), (0.6, 0.7)])
def test_a_box_on_a_slope_sticks_or_slides_as_coulomb_says(mu, theta):
    """Under ``tan(theta) < mu`` the box holds, creeping slower than the pass's tolerance (0.01
    mm/s, a fifth of the issue's creep bound); above it, it slides at
    ``g (sin(theta) - mu cos(theta))``."""
    model, data = box(mu, theta)
    for _ in range(64):
        coulomb_pass.coulomb_step(model, data)
    speed, position = data.qvel[0], data.qpos[0]
    for _ in range(64):
        coulomb_pass.coulomb_step(model, data)
    if math.tan(theta) < mu:
        seconds = 64 * model.opt.timestep
        assert abs(data.qpos[0] - position) / seconds < coulomb_pass.TOLERANCE
        assert abs(data.qvel[0]) < coulomb_pass.TOLERANCE
    else:
        acceleration = (data.qvel[0] - speed) / (64 * model.opt.timestep)
        coulomb = G * (math.sin(theta) - mu * math.cos(theta))
        assert acceleration == pytest.approx(coulomb, rel=0.02)


@pytest.mark.parametrize("mu", [0.1, 0.35, 0.6])
@pytest.mark.parametrize("speed", [0.1, 0.2])
def test_a_slide_let_go_stops_like_coulombs_with_the_pass_and_like_a_damper_without(mu, speed):
    """With the pass the box stops where Coulomb's friction stops it in the same discrete steps
    (the speed falls by ``mu g dt`` a step, the position follows the new speed; at 0.02-0.05 m/s,
    a stop of 1-4 steps, the contact's own first steps count as much). With MuJoCo's
    no-slip pass instead it runs on ``v (1 - B dt) / B``, whatever ``mu`` where ``B v < mu g``:
    its reference brakes
    the slip at ``B``, the friction damping over the pairs' impedance (5 / 0.5 = 10 1/s)."""
    dt = 0.003125
    coulomb, v = 0.0, speed
    while v - mu * G * dt > 0.0:
        v -= mu * G * dt
        coulomb += v * dt
    assert run_on(mu, speed, coulomb_pass.coulomb_step, 0) == pytest.approx(coulomb, rel=0.02)
    rate = -SOLREFFRICTION[1] / SOLIMP[0]
    if rate * speed < mu * G:  # the damper's braking inside the cone (else the cone caps it)
        damper = speed * (1 - rate * dt) / rate
        assert run_on(mu, speed, mujoco.mj_step, 5) == pytest.approx(damper, rel=0.02)


def test_the_task_takes_coulombs_stop_and_refuses_it_without_friction():
    with pytest.raises(ValueError, match="TaskConfig.coulomb_stop needs friction"):
        TaskConfig(coulomb_stop=True)
    with pytest.raises(ValueError, match="TaskConfig.coulomb_stop must be True or False, got 1"):
        dataclasses.replace(VERSIONS["v4"], coulomb_stop=1)
    env = gym.make(envs.env_id("v4", "floating_peg"), overrides={"task.coulomb_stop": True})
    unwrapped = env.unwrapped
    assert unwrapped.model.opt.noslip_iterations == 0  # the pass replaces MuJoCo's
    plain = gym.make(envs.env_id("v4", "floating_peg")).unwrapped
    assert plain.model.opt.noslip_iterations > 0 and not plain.task_config.coulomb_stop
    runs = []
    for _ in range(2):  # the same seed, the same episode
        env.reset(seed=7)
        rewards = [env.step(np.zeros(env.action_space.shape))[1] for _ in range(10)]
        runs.append((rewards, unwrapped.data.qpos.copy()))
    assert runs[0][0] == runs[1][0]
    np.testing.assert_array_equal(runs[0][1], runs[1][1])
    env.close()


def test_the_rigs_run_with_coulombs_stop(capsys):
    """The rigs' ``--coulomb-stop``: a slide let go runs as far as Coulomb's friction lets it
    (the task's contact runs on 1.2-19 times as far), and the other two print their tables."""
    released, ran = friction_stop.let_go(0.35, 0.05, coulomb_stop=True)
    _, reference = friction_stop.let_go(0.35, 0.05, coulomb=True)
    assert ran == pytest.approx(reference, rel=0.1)
    _, task = friction_stop.let_go(0.35, 0.05)
    assert task > 3 * reference
    arguments = ["--mu", "0.35", "--press", "3", "--speed", "0.1", "--coulomb-stop"]
    assert contact_fidelity.main(arguments) == 0
    assert "slides outside max(20%, 1 N)" in capsys.readouterr().out
    case = whitney.cases(0.1e-3, 2.0)[4]  # the stiff support at 0.02 rad, mu 0.35
    assert (case.support.name, case.tilt, case.mu) == ("stiff", 0.02, 0.35)
    assert whitney.simulate(case, coulomb_stop=True).outcome == "stall"  # the jam, as predicted
    assert whitney.simulate(case).outcome == "insert"  # the task's contact coasts through it


def test_the_plain_loop_runs_the_compiled_loops_episode():
    """``physics_loop.plain_loop(mj_step)``, the loop ``coulomb_stop`` runs with its own step, is
    ``v4``'s compiled loop as plain Python: the same episode, bit for bit."""

    runs = []
    for plain in (False, True):
        env = gym.make(envs.env_id("v4", "floating_peg"))
        task = env.unwrapped.task
        if plain:
            task.step_in_python(mujoco.mj_step)
        env.reset(seed=11)
        rng = np.random.default_rng(0)
        rewards = [env.step(rng.uniform(-1, 1, env.action_space.shape))[1] for _ in range(25)]
        runs.append((rewards, env.unwrapped.data.qpos.copy()))
        env.close()
    assert runs[0][0] == runs[1][0]
    np.testing.assert_array_equal(runs[0][1], runs[1][1])


def test_without_friction_coulombs_stop_changes_no_outcome():
    """The control: at a coefficient of 0 there is no friction to re-solve, so the task with
    Coulomb's stop ends its episodes as without it (up to round-off, which the pass's recomputed
    acceleration can carry into the next step's warm start)."""
    from agents.evaluation import evaluation_seeds
    from agents.stiffness_choices import MapEntry, evaluate_entry_records

    seeds = evaluation_seeds(4, "calibration")
    records = []
    for stop in (False, True):
        task = dataclasses.replace(VERSIONS["v4"], friction=(0.0, 0.0), coulomb_stop=stop)
        records.append(
            evaluate_entry_records(MapEntry("expert", "expert"), seeds, {"task": task})[1]
        )
    for plain, stopped in zip(*records, strict=True):
        assert plain.outcome == stopped.outcome
        assert stopped.final_depth == pytest.approx(plain.final_depth, abs=1e-4)


@pytest.mark.parametrize("robot", ["floating_peg", "arm"])
def test_the_step_matrix_is_the_integrators(robot):
    """The pass predicts the step's velocity with ``M - h D``, as ``implicitfast`` integrates it
    (``D`` MuJoCo's ``qDeriv``: the impedance's and the joints' damping)."""
    env = gym.make(envs.env_id("v4", robot)).unwrapped
    env.reset(seed=3)
    for _ in range(3):
        env.step(np.zeros(env.action_space.shape))
    model, data = env.model, env.data
    mujoco.mj_forward(model, data)
    matrix = coulomb_pass.step_matrix(model, data)
    mass, derivative = np.empty((model.nv, model.nv)), np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, data, mass)
    mujoco.mj_implicit(model, data)  # computes qDeriv at the same state
    mujoco.mju_sparse2dense(derivative, data.qDeriv, model.D_rownnz, model.D_rowadr, model.D_colind)
    assert np.abs(derivative).max() > 10.0
    np.testing.assert_allclose(matrix, mass - model.opt.timestep * derivative, atol=1e-12)


@pytest.mark.parametrize("robot", ["floating_peg", "arm"])
def test_in_the_task_a_contact_inside_its_cone_sticks_and_friction_never_pushes(robot, monkeypatch):
    """On the task's own episodes (the expert and the pure model, the impedance's damping
    integrated implicitly), measured on the velocity the integrator made: after each step a
    contact the pass left inside its cone slips under ``TOLERANCE`` (0.01 mm/s), and one on its
    cone slips against its friction (within the same tolerance); none does work on its slip."""
    from agents.evaluation import evaluation_seeds, run_episode
    from agents.stiffness_choices import MapEntry, policy_factory

    pass_ = coulomb_pass.contact_pass
    seen, departures, powers = {}, [], []

    def recorded(model, data):
        sweeps = pass_(model, data)
        contacts, force = data.contact, data.efc_force
        jacobian = data.efc_J.reshape(data.nefc, model.nv)
        seen["rows"] = []
        for i in range(data.ncon):
            n = contacts.efc_address[i]
            if contacts.dim[i] == 3 and n >= 0 and force[n] > 0.0:
                limit = contacts.friction[i, 0] * force[n]
                seen["rows"].append(
                    (jacobian[n + 1 : n + 3].copy(), force[n + 1 : n + 3].copy(), limit)
                )
        return sweeps

    def step(model, data):
        coulomb_pass.coulomb_step(model, data)
        for rows, friction, limit in seen.pop("rows", []):
            slip = rows @ data.qvel
            powers.append(friction @ slip)
            size, speed = np.hypot(*friction), np.hypot(*slip)
            if size < limit * (1 - 1e-9):
                departures.append(speed)
            elif speed > 0.0:
                departures.append(speed * 0.5 * (1 + friction @ slip / (size * speed)))

    monkeypatch.setattr(coulomb_pass, "contact_pass", recorded)
    for entry, episodes in (
        (MapEntry("expert", "expert"), 3),
        (MapEntry("pure", "prior", mode="residual"), 2),
    ):
        env = gym.make(
            envs.env_id("v4", robot),
            mode=entry.mode,
            stiffness_source=entry.source,
            overrides={"task.coulomb_stop": True},
        )
        env.unwrapped.task.step_in_python(step)
        policy = policy_factory(entry)(env)
        for seed in evaluation_seeds(episodes, "calibration"):
            run_episode(env, policy, seed)
    assert len(departures) > 500
    assert max(departures) < coulomb_pass.TOLERANCE * 1.01
    assert max(powers) < 1e-4  # W: at most a tolerance's slip against a few newtons


def test_without_friction_the_pass_solves_the_normal_rows_as_mujocos_solver():
    """The normal rows are MuJoCo's own soft constraint: at a coefficient of 0 (no friction to
    re-solve, no coupling to remove) the pass, started from nothing, finds the solver's normal
    forces on the pressed peg."""
    env, _ = contact_fidelity.pressed_peg(0.0, 5.0, start=0.01)
    model, data = env.model, env.data
    mujoco.mj_forward(model, data)
    rows = data.contact.efc_address[: data.ncon]
    solver = data.efc_force[rows].copy()
    assert data.ncon >= 4 and solver.sum() == pytest.approx(5.0, rel=0.05)
    data.efc_force[:] = 0.0
    assert coulomb_pass.contact_pass(model, data) > 1
    np.testing.assert_allclose(data.efc_force[rows], solver, atol=5e-3)  # N: the tolerance's
    assert data.efc_force[rows].sum() == pytest.approx(solver.sum(), abs=1e-3)


@pytest.mark.parametrize(("mu", "press", "speed"), [(0.35, 3.0, 0.2), (0.6, 3.0, 0.1)])
def test_a_fast_slide_keeps_its_press_with_coulombs_contact(mu, press, speed):
    """With the normal rows re-solved on their own the slide no longer pushes the contact open:
    every step from the slide's start on the wall, its acceleration included, within max(20%, 1
    N) of the press. The control: ``v4``'s contact, where the elliptic cone couples the slip to
    the normal, leaves that bound in the same slide."""
    bounded = {}
    for stop in (False, True):
        run = contact_fidelity.slide(mu, press, speed, start=0.01, coulomb_stop=stop)
        bounded[stop] = not contact_fidelity.outside_bound(run.normal, press).any()
        if stop:
            assert np.all(run.friction_ratio(mu) == pytest.approx(1.0, abs=0.05))
    assert bounded == {False: False, True: True}


def sliding_state(mu: float, press: float, speed: float, step: int):
    """The pressed peg's model and its data ``step`` physics steps into a slide on the wall with
    Coulomb's contact (a copy: the slide goes on with its own)."""
    got = {}

    def keep(k, env):
        if k == step:
            got["model"], got["data"] = env.model, copy.deepcopy(env.data)

    contact_fidelity.slide(mu, press, speed, start=0.01, coulomb_stop=True, trace=keep, end=0.02)
    return got["model"], got["data"]


def test_the_wrist_sensor_reads_the_pass_forces():
    """The observation's wrench (``ft_force``) reads the pass's contact forces, not the solver's:
    ``mj_forward`` leaves its constraint-side body forces computed, and the step recomputes them
    after the pass (the review found the sensor 1.2 N off here without that)."""
    model, state = sliding_state(0.6, 3.0, 0.2, 2)
    sensor = model.sensor("ft_force")
    rows = slice(sensor.adr[0], sensor.adr[0] + 3)
    stepped = copy.deepcopy(state)
    coulomb_pass.coulomb_step(model, stepped)
    recomputed = copy.deepcopy(state)
    mujoco.mj_forward(model, recomputed)
    solver = recomputed.sensordata[rows].copy()
    coulomb_pass.contact_pass(model, recomputed)
    mujoco.mj_rnePostConstraint(model, recomputed)  # the body forces from the pass's forces
    mujoco.mj_sensorAcc(model, recomputed)
    np.testing.assert_allclose(stepped.sensordata[rows], recomputed.sensordata[rows], atol=1e-9)
    assert np.abs(stepped.sensordata[rows] - solver).max() > 0.5


def test_the_normal_rows_are_mujocos_own_with_the_friction_coupled_in():
    """An independent check of the normal solve, friction on: MuJoCo's PGS solver, on the same
    state with the contacts frictionless (``condim`` 1) and the pass's friction forces applied as
    a generalized force, finds the pass's normal forces (the review's check)."""
    model, data = sliding_state(0.6, 3.0, 0.2, 3)
    mujoco.mj_forward(model, data)
    assert coulomb_pass.contact_pass(model, data) > 0
    rows = data.contact.efc_address[: data.ncon]
    friction = np.concatenate((rows + 1, rows + 2))
    jacobian = data.efc_J.reshape(data.nefc, model.nv)
    frictionless = copy.deepcopy(model)
    frictionless.pair_dim[:] = 1
    frictionless.opt.solver = mujoco.mjtSolver.mjSOL_PGS
    frictionless.opt.iterations, frictionless.opt.tolerance = 20_000, 1e-14
    other = mujoco.MjData(frictionless)
    other.qpos[:], other.qvel[:], other.ctrl[:], other.act[:] = (
        data.qpos,
        data.qvel,
        data.ctrl,
        data.act,
    )
    other.qfrc_applied[:] = data.qfrc_applied + jacobian[friction].T @ data.efc_force[friction]
    mujoco.mj_forward(frictionless, other)
    assert other.ncon == data.ncon >= 4
    pgs = other.efc_force[other.contact.efc_address[: other.ncon]]
    np.testing.assert_allclose(data.efc_force[rows], pgs, atol=5e-3)  # N, of 3 N
    assert data.efc_force[rows].sum() == pytest.approx(pgs.sum(), abs=1e-3)
