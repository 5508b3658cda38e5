"""The explicit pairs' broad phase (``envs.pair_broadphase``): on the poses about to be collided it
drops only pairs whose geoms lie farther apart than their margin, so ``v4``'s rollouts are
bit-identical with it and without it (at the task's timestep and a coarser one, in every action
mode, under impacts), the margins the loop found are the ones it leaves, and it does drop most
of the pairs the narrow phase would otherwise collide."""

from __future__ import annotations

import re

import gymnasium as gym
import mujoco
import numpy as np
import pytest

import envs
from envs import pair_broadphase, physics_loop
from scripts.pair_counts import touching_pairs

compiled = pytest.mark.skipif(
    not physics_loop.COMPILED, reason="the plain-Python loop collides every pair"
)


def _actions(env, policy: str, rng: np.random.Generator, step: int) -> np.ndarray:
    low, high = env.action_space.low, env.action_space.high
    if policy == "expert":
        return env.unwrapped.reference_action("expert")
    if policy == "uniform":
        return rng.uniform(low, high).astype(np.float32)
    if policy == "corners":
        return np.where(rng.random(low.shape) < 0.5, low, high).astype(np.float32)
    # "bang": 4 control steps at the box's low end, 4 at its high end (an impact a switch)
    return (low if step // 4 % 2 == 0 else high).astype(np.float32)


def _rollout(
    robot: str, mode: str, policy: str, episodes: int, integrator=None, **kwargs
) -> np.ndarray:
    env = gym.make(envs.env_id("v4", robot), mode=mode, **kwargs)
    unwrapped, rng = env.unwrapped, np.random.default_rng(3)
    if integrator is not None:  # a caller's change after the build
        unwrapped.model.opt.integrator = integrator
    rows = []
    for seed in range(episodes):
        env.reset(seed=seed)
        done, step = False, 0
        while not done:
            obs, reward, terminated, truncated, info = env.step(_actions(env, policy, rng, step))
            data = unwrapped.data
            rows.append(np.concatenate([obs, [reward, info["normal_force"]], data.qpos, data.qvel]))
            done, step = terminated or truncated, step + 1
    return np.array(rows)


@compiled
@pytest.mark.parametrize(
    "robot, mode, policy, kwargs",
    [
        ("floating_peg", "scratch", "expert", {}),
        ("floating_peg", "residual", "bang", {}),
        ("floating_peg", "residual", "corners", {"physics_timestep": 0.00625}),
        ("arm", "scratch", "uniform", {}),
        ("arm", "diagonal", "bang", {"physics_timestep": 0.00625}),
    ],
)
def test_v4_rollouts_are_bit_identical_with_and_without_it(
    robot, mode, policy, kwargs, monkeypatch
):
    pruned = _rollout(robot, mode, policy, 4, **kwargs)
    monkeypatch.setattr(pair_broadphase, "ENABLED", False)
    every_pair = _rollout(robot, mode, policy, 4, **kwargs)
    assert pruned.shape == every_pair.shape
    assert np.array_equal(pruned, every_pair)


@pytest.mark.parametrize("policy", ["expert", "bang"])
def test_a_dropped_pair_lies_beyond_its_margin_and_the_contacts_are_the_same(policy):
    """At every control step's end of a few episodes, on the next step's poses: each dropped
    pair's geoms lie farther apart than its margin (MuJoCo's own distance), the contacts with
    the far pairs dropped are those with every pair, and most pairs are dropped."""
    env = gym.make("PegInHole-v4", mode="residual")
    model, data = env.unwrapped.model, env.unwrapped.data
    rng, kept, touched = np.random.default_rng(0), [], 0
    for seed in range(5):
        env.reset(seed=seed)
        done, step = False, 0
        while not done:
            *_, terminated, truncated, _ = env.step(_actions(env, policy, rng, step))
            done, step = terminated or truncated, step + 1
            mujoco.mj_kinematics(model, data)
            mujoco.mj_collision(model, data)
            every = touching_pairs(data)
            arrays = pair_broadphase.arrays(model, data)
            pair_broadphase.remember(model.pair_margin, arrays[-1])
            pair_broadphase.prune(*arrays)
            dropped = model.pair_margin != arrays[-1]
            mujoco.mj_collision(model, data)
            assert touching_pairs(data) == every
            pair_broadphase.restore(model.pair_margin, arrays[-1])
            for p in np.flatnonzero(dropped):
                g1, g2 = model.pair_geom1[p], model.pair_geom2[p]
                distance = mujoco.mj_geomDistance(model, data, g1, g2, 0.01, None)
                assert distance > model.pair_margin[p]
            kept.append(np.count_nonzero(~dropped))
            touched += bool(every)
    assert touched >= 5  # the episodes reached the part
    assert np.mean(kept) < 0.25 * model.npair


def test_the_loop_leaves_the_margins_it_found():
    """A caller's own pair margins are kept: used by the pairs the broad phase keeps, and
    the model's after every step (not the ones the env was built with)."""
    env = gym.make("PegInHole-v4", mode="scratch")
    model = env.unwrapped.model
    env.reset(seed=0)
    model.pair_margin[:] = 5e-4
    for _ in range(10):
        env.step(env.unwrapped.reference_action("expert"))
        assert np.all(model.pair_margin == 5e-4)


def test_rk4_the_override_flag_or_enabled_off_leave_no_pairs_to_prune(monkeypatch):
    """RK4 collides at its intermediate stages too, whose poses the broad phase never saw, and
    the override flag replaces every margin: the broad phase stands aside for both, checked at
    every control step (a caller may switch them after the build)."""
    model = gym.make("PegInHole-v4").unwrapped.model
    assert pair_broadphase.usable(model)
    assert pair_broadphase.table(model).shape == (model.npair, 2)
    model.opt.enableflags |= mujoco.mjtEnableBit.mjENBL_OVERRIDE
    assert not pair_broadphase.usable(model)
    model.opt.enableflags &= ~int(mujoco.mjtEnableBit.mjENBL_OVERRIDE)
    model.opt.integrator = mujoco.mjtIntegrator.mjINT_RK4
    assert not pair_broadphase.usable(model)
    monkeypatch.setattr(pair_broadphase, "ENABLED", False)
    assert pair_broadphase.table(model).shape == (0, 2)


@compiled
def test_an_rk4_rollout_is_the_same_with_and_without_it(monkeypatch):
    rk4 = mujoco.mjtIntegrator.mjINT_RK4
    pruned = _rollout("arm", "residual", "bang", 6, integrator=rk4)
    monkeypatch.setattr(pair_broadphase, "ENABLED", False)
    assert np.array_equal(pruned, _rollout("arm", "residual", "bang", 6, integrator=rk4))


def test_pair_counts_tables_the_pairs_each_phase_passes(capsys):
    from scripts import pair_counts

    assert pair_counts.main(["--episodes", "1"]) == 0
    out = capsys.readouterr().out
    row = r"\| mean \(max\) \| ([0-9.]+) \(\d+\) \| ([0-9.]+) \(\d+\) \| ([0-9.]+) \(\d+\) \|"
    sphere, kept, touching = map(float, re.search(row, out).groups())
    assert touching <= kept < sphere <= 45
    assert re.search(r"mj_collision: [0-9.]+ us with every pair, [0-9.]+ us with the far", out)
