"""The explicit pairs' broad phase (``envs.pair_broadphase``): it drops only pairs that give no
contact, so ``v4``'s rollouts are bit-identical with it and without it, it leaves the model as it
found it, and it does drop most of the pairs the narrow phase would otherwise collide."""

from __future__ import annotations

import re

import gymnasium as gym
import mujoco
import numpy as np
import pytest

import envs
from envs import pair_broadphase, physics_loop


def _rollout(robot: str, policy: str, episodes: int) -> np.ndarray:
    env = gym.make(envs.env_id("v4", robot), mode="scratch")
    unwrapped, rng = env.unwrapped, np.random.default_rng(3)
    low, high = env.action_space.low, env.action_space.high
    rows = []
    for seed in range(episodes):
        env.reset(seed=seed)
        done = False
        while not done:
            if policy == "expert":
                action = unwrapped.reference_action("expert")
            elif policy == "uniform":
                action = rng.uniform(low, high).astype(np.float32)
            else:  # the box's corners
                action = np.where(rng.random(low.shape) < 0.5, low, high).astype(np.float32)
            obs, reward, terminated, truncated, info = env.step(action)
            rows.append(np.concatenate([obs, [reward, info["normal_force"]], unwrapped.data.qpos]))
            done = terminated or truncated
    return np.array(rows)


@pytest.mark.skipif(not physics_loop.COMPILED, reason="the plain-Python loop collides every pair")
@pytest.mark.parametrize("robot", ["floating_peg", "arm"])
@pytest.mark.parametrize("policy", ["expert", "uniform", "corners"])
def test_v4_rollouts_are_bit_identical_with_and_without_it(robot, policy, monkeypatch):
    pruned = _rollout(robot, policy, 3)
    monkeypatch.setattr(pair_broadphase, "ENABLED", False)
    every_pair = _rollout(robot, policy, 3)
    assert pruned.shape == every_pair.shape
    assert np.array_equal(pruned, every_pair)


def test_the_model_keeps_its_margins_outside_the_loop():
    env = gym.make("PegInHole-v4", mode="scratch")
    model = env.unwrapped.model
    before = model.pair_margin.copy()
    env.reset(seed=0)
    for _ in range(10):
        env.step(env.unwrapped.reference_action("expert"))
        assert np.array_equal(model.pair_margin, before)


def _pruned_margins(env) -> tuple[np.ndarray, np.ndarray]:
    """A step's pruning run twice on the same state (the first sees no last step and keeps all):
    the margins it set, and its table."""
    model, data = env.unwrapped.model, env.unwrapped.data
    arrays = pair_broadphase.arrays(model, data)
    pair_broadphase.prune(*arrays)
    pair_broadphase.prune(*arrays)  # the same poses: nothing moved
    margins = model.pair_margin.copy()
    pair_broadphase.restore(arrays[0], arrays[5])
    return margins, arrays[0]


def test_it_keeps_every_touching_pair_and_drops_most_others():
    """Over an expert episode: every pair with a contact keeps its margin, far pairs are dropped
    (MuJoCo's bounding-sphere test then refuses them: no contact from a dropped pair), and on
    average most of the 45 pairs are dropped."""
    env = gym.make("PegInHole-v4", mode="scratch")
    model, data = env.unwrapped.model, env.unwrapped.data
    env.reset(seed=2)
    kept, touching_steps = [], 0
    for _ in range(40):
        margins, table = _pruned_margins(env)
        dropped = margins == table[:, pair_broadphase.DROPPED]
        touching = {tuple(sorted(c.geom)) for c in data.contact[: data.ncon]}
        pairs = [tuple(sorted(p)) for p in table[:, :2].astype(int)]
        assert not any(dropped[i] for i, p in enumerate(pairs) if p in touching)
        touching_steps += bool(touching)
        model.pair_margin[:] = margins  # collide with the pruned margins: the same contacts
        mujoco.mj_collision(model, data)
        assert {tuple(sorted(c.geom)) for c in data.contact[: data.ncon]} == touching
        model.pair_margin[:] = table[:, pair_broadphase.MARGIN]
        kept.append(np.count_nonzero(~dropped))
        _, _, terminated, truncated, _ = env.step(env.unwrapped.reference_action("expert"))
        if terminated or truncated:
            break
    assert touching_steps > 5  # the episode reached the part
    assert np.mean(kept) < 0.5 * model.npair


def test_a_first_step_or_a_moving_pair_is_never_dropped():
    """With no last step to compare with (``last`` at infinity), or geoms that moved more than
    half the reach since it, every pair keeps its margin."""
    env = gym.make("PegInHole-v4", mode="scratch")
    env.reset(seed=0)
    model, data = env.unwrapped.model, env.unwrapped.data
    arrays = pair_broadphase.arrays(model, data)
    table = arrays[0]
    pair_broadphase.prune(*arrays)
    assert np.array_equal(model.pair_margin, table[:, pair_broadphase.MARGIN])
    arrays[6][:, :3] -= pair_broadphase.MOVED  # every geom moved sqrt(3) x half the reach
    pair_broadphase.prune(*arrays)
    assert np.array_equal(model.pair_margin, table[:, pair_broadphase.MARGIN])
    pair_broadphase.restore(table, arrays[5])


def test_pair_counts_tables_the_pairs_each_phase_passes(capsys):
    from scripts import pair_counts

    assert pair_counts.main(["--episodes", "1"]) == 0
    out = capsys.readouterr().out
    sphere, kept, touching = map(
        float,
        re.search(
            r"\| mean \(max\) \| ([0-9.]+) \(\d+\) \| ([0-9.]+) \(\d+\) \| ([0-9.]+) \(\d+\) \|",
            out,
        ).groups(),
    )
    assert touching <= kept < sphere <= 45
    assert re.search(r"mj_collision: [0-9.]+ us with every pair, [0-9.]+ us with the far", out)
