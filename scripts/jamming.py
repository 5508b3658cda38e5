"""What decides a stall in ``PegInHole-v4``: the outcomes of the same calibration episodes with the
floating peg's wrist rotational stiffness (its sprung hinges rx, ry; 100 N m/rad in the task), the
friction coefficient (each row one value for every episode) and the translational stiffness (the
expert replay, a laterally soft and a laterally stiff constant) varied one at a time.

    python scripts/jamming.py --episodes 100
    python scripts/jamming.py --episodes 100 --hole-tilt 0.02,0.03   # a tilted hole
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
from collections import Counter

import gymnasium as gym
import mujoco
import numpy as np

import envs  # noqa: F401  (registers the ids)
from agents.evaluation import evaluation_seeds, outcomes_text, run_episode
from agents.policies import ConstantStiffnessPolicy, ExpertReplayPolicy
from envs.tasks.peg_in_hole.config import VERSIONS

WRIST = (2.0, 20.0, 100.0, 500.0)  # N m/rad, the floating peg's rx and ry hinges (task: 100)
COEFFICIENTS = (0.1, 0.35, 0.6)
POLICIES = {
    "expert replay": lambda env: ExpertReplayPolicy(env),
    "constant, lateral 300 / axial 1500": lambda env: ConstantStiffnessPolicy(
        env, np.diag([300.0, 300.0, 1500.0])
    ),
    "constant, lateral 3000 / axial 1500": lambda env: ConstantStiffnessPolicy(
        env, np.diag([3000.0, 3000.0, 1500.0])
    ),
}


def outcomes(policy, wrist: float, mu: float, seeds: list[int], task) -> Counter:
    task = dataclasses.replace(task, friction=(mu, mu))
    env = gym.make("PegInHole-v4", mode="scratch", task=task)
    model = env.unwrapped.model
    for name in ("rx", "ry"):
        model.jnt_stiffness[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)] = wrist
    counts = Counter(run_episode(env, policy(env), seed).outcome for seed in seeds)
    env.close()
    return counts


def cell(counts: Counter, n: int) -> str:
    return f"{100 * counts['success'] / n:.0f}% ({outcomes_text(counts, ('success',))})"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--episodes", type=int, default=100, help="calibration episodes per cell")
    parser.add_argument("--hole-tilt", default=None, help="low,high rad (default: the task's)")
    args = parser.parse_args(argv)
    task = VERSIONS["v4"]
    if args.hole_tilt:
        tilt = tuple(float(v) for v in args.hole_tilt.split(","))
        task = dataclasses.replace(task, hole_tilt=tilt)
    seeds = evaluation_seeds(args.episodes, "calibration")
    print(f"floating peg v4, hole tilt {task.hole_tilt} rad, {args.episodes} calibration episodes")
    print("success (outcomes)\n")
    print("| policy | wrist (N m/rad) | " + " | ".join(f"mu {mu}" for mu in COEFFICIENTS) + " |")
    print("|---|---|" + "---|" * len(COEFFICIENTS))
    for name, policy in POLICIES.items():
        for wrist in WRIST:
            counts = [outcomes(policy, wrist, mu, seeds, task) for mu in COEFFICIENTS]
            cells = [cell(c, len(seeds)) for c in counts]
            print(f"| {name} | {wrist:g} | " + " | ".join(cells) + " |", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
