"""How many of ``v4``'s explicit contact pairs reach MuJoCo's narrow phase, with and without the
pairs' broad phase (``envs.pair_broadphase``), and how long a collision pass takes each way.

At the end of every control step of expert episodes: the pairs that pass MuJoCo's own
bounding-sphere test (all an explicit pair gets), the pairs whose oriented boxes lie within the
broad phase's reach (what it keeps of a pair that moved little), the pairs with a contact, and
``mj_collision``'s time with every pair and with the far ones dropped (same state, same contacts).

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


def _touching(data: mujoco.MjData) -> set[tuple[int, int]]:
    return {tuple(sorted(int(g) for g in c.geom)) for c in data.contact[: data.ncon]}


def _collision_us(model: mujoco.MjModel, data: mujoco.MjData, repeats: int = 20) -> float:
    start = time.perf_counter()
    for _ in range(repeats):
        mujoco.mj_collision(model, data)
    return 1e6 * (time.perf_counter() - start) / repeats


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--robot", choices=sorted(ROBOTS), default="floating_peg")
    parser.add_argument("--episodes", type=int, default=8)
    args = parser.parse_args(argv)
    if args.episodes < 1:
        parser.error("--episodes must be positive")
    env = gym.make(envs.env_id("v4", args.robot), mode="scratch")
    model, data = env.unwrapped.model, env.unwrapped.data
    pairs = pair_broadphase.table(model)
    geoms = pairs[:, :2].astype(int)
    own = pairs[:, pair_broadphase.MARGIN]
    rows = []
    for seed in range(args.episodes):
        env.reset(seed=seed)
        done = False
        while not done:
            _, _, terminated, truncated, _ = env.step(env.unwrapped.reference_action("expert"))
            done = terminated or truncated
            mujoco.mj_collision(model, data)  # the contacts of the poses in data
            distance = np.linalg.norm(
                data.geom_xpos[geoms[:, 0]] - data.geom_xpos[geoms[:, 1]], axis=1
            )
            sphere = distance <= model.geom_rbound[geoms].sum(axis=1) + own
            arrays = pair_broadphase.arrays(model, data)
            pair_broadphase.prune(*arrays)
            pair_broadphase.prune(*arrays)  # the same poses: as a pair that did not move
            kept = model.pair_margin != pairs[:, pair_broadphase.DROPPED]
            pruned_us = _collision_us(model, data)
            pruned_contacts = _touching(data)
            pair_broadphase.restore(arrays[0], arrays[5])
            every_us = _collision_us(model, data)
            if pruned_contacts != _touching(data):
                raise AssertionError("the broad phase dropped a pair with a contact")
            touching = len(_touching(data))
            rows.append((sphere.sum(), kept.sum(), touching, every_us, pruned_us))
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
