"""How many of ``v4``'s explicit contact pairs reach MuJoCo's narrow phase, with and without the
pairs' broad phase (``envs.pair_broadphase``), and how long a collision pass takes each way.

At the end of every control step of expert episodes: the pairs that pass MuJoCo's own
bounding-sphere test (all an explicit pair gets), the pairs the broad phase keeps (their oriented
boxes within the pair's margin and its slack), the pairs with a contact, and ``mj_collision``'s
time with every pair and with the far ones dropped (the same poses; the contacts checked equal).

    python scripts/pair_counts.py
    python scripts/pair_counts.py --robot arm --episodes 10
"""

from __future__ import annotations

import argparse
import sys
import time

import gymnasium as gym
import mujoco
import numpy as np

import envs
from envs import pair_broadphase
from envs.robots import ROBOTS
from train.stored import DEFAULT_ROBOT


def touching_pairs(data: mujoco.MjData) -> set[tuple[int, int]]:
    """The geom pairs of the data's contacts (each sorted)."""
    return {tuple(sorted(int(g) for g in c.geom)) for c in data.contact[: data.ncon]}


def _collision_us(model: mujoco.MjModel, data: mujoco.MjData, repeats: int = 20) -> float:
    start = time.perf_counter()
    for _ in range(repeats):
        mujoco.mj_collision(model, data)
    return 1e6 * (time.perf_counter() - start) / repeats


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--robot", choices=sorted(ROBOTS), default=DEFAULT_ROBOT)
    parser.add_argument("--episodes", type=int, default=8)
    args = parser.parse_args(argv)
    if args.episodes < 1:
        parser.error("--episodes must be positive")
    env = gym.make(envs.env_id("v4", args.robot), mode="scratch")
    model, data = env.unwrapped.model, env.unwrapped.data
    pairs = pair_broadphase.table(model)
    own = model.pair_margin.copy()
    rows = []
    for seed in range(args.episodes):
        env.reset(seed=seed)
        done = False
        while not done:
            _, _, terminated, truncated, _ = env.step(env.unwrapped.reference_action("expert"))
            done = terminated or truncated
            mujoco.mj_kinematics(model, data)  # the poses the next physics step collides
            centres = data.geom_xpos[pairs[:, 0]] - data.geom_xpos[pairs[:, 1]]
            sphere = np.linalg.norm(centres, axis=1) <= model.geom_rbound[pairs].sum(axis=1) + own
            every_us = _collision_us(model, data)
            every = touching_pairs(data)
            arrays = pair_broadphase.arrays(model, data)
            pair_broadphase.remember(model.pair_margin, arrays[-1])
            pair_broadphase.prune(*arrays)
            kept = model.pair_margin == own
            pruned_us = _collision_us(model, data)
            pruned = touching_pairs(data)
            pair_broadphase.restore(model.pair_margin, arrays[-1])
            if pruned != every:
                raise AssertionError("the broad phase dropped a pair with a contact")
            rows.append((sphere.sum(), kept.sum(), len(every), every_us, pruned_us))
    mean = np.mean(rows, axis=0)
    print(
        f"{args.robot}, {args.episodes} expert episodes, {len(rows)} control steps, "
        f"{len(pairs)} pairs\n"
    )
    print("| pairs per step | passing the sphere test | kept by the broad phase | touching |")
    print("|---|---|---|---|")
    print(
        f"| mean (max) | {mean[0]:.1f} ({max(r[0] for r in rows)}) | {mean[1]:.1f} "
        f"({max(r[1] for r in rows)}) | {mean[2]:.1f} ({max(r[2] for r in rows)}) |"
    )
    print(
        f"\nmj_collision: {mean[3]:.1f} us with every pair, {mean[4]:.1f} us with the far ones "
        f"dropped ({mean[3] / mean[4]:.1f}x), the same contacts"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
