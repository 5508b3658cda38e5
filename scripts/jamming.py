"""What decides a stall in ``PegInHole-v4``: the outcomes of the same calibration episodes with the
wrist's rotational stiffness (the floating peg's sprung hinges rx, ry, 100 N m/rad in the task;
the arm's fixed rotational impedance of the tool, actuators r1, r2, 150 N m/rad), the friction
coefficient (each row one value for every episode) and the translational stiffness (the expert
replay, a laterally soft and a laterally stiff constant) varied one at a time.

    python scripts/jamming.py --episodes 100
    python scripts/jamming.py --episodes 100 --hole-tilt 0.02,0.03   # a tilted hole
    python scripts/jamming.py --episodes 60 --robot arm
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
from collections import Counter

import gymnasium as gym
import mujoco
import numpy as np

from agents.evaluation import evaluation_seeds, outcomes_text, run_episode
from agents.policies import ConstantStiffnessPolicy, ExpertReplayPolicy
from envs import env_id
from envs.robots import ROBOTS
from envs.tasks.peg_in_hole.config import VERSIONS
from train.stored import DEFAULT_ROBOT

# N m/rad: the rotational stiffnesses tried per robot (the task's: floating peg 100, arm 150)
WRIST = {"floating_peg": (2.0, 20.0, 100.0, 500.0), "arm": (2.0, 20.0, 150.0, 500.0)}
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


def set_wrist(model: mujoco.MjModel, robot: str, stiffness: float) -> None:
    """The rotational stiffness about the two axes across the hole: the floating peg's hinges rx,
    ry; the arm's rotational impedance r1, r2 (an affine bias ``-k theta - c omega``)."""
    if robot == "arm":
        for name in ("r1", "r2"):
            actuator = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, name)
            model.actuator_biasprm[actuator, 1] = -stiffness
        return
    for name in ("rx", "ry"):
        model.jnt_stiffness[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)] = stiffness


def outcomes(policy, robot: str, wrist: float, mu: float, seeds: list[int], task) -> Counter:
    task = dataclasses.replace(task, friction=(mu, mu))
    env = gym.make(env_id("v4", robot), mode="scratch", task=task)
    set_wrist(env.unwrapped.model, robot, wrist)
    counts = Counter(run_episode(env, policy(env), seed).outcome for seed in seeds)
    env.close()
    return counts


def cell(counts: Counter, n: int) -> str:
    return f"{100 * counts['success'] / n:.0f}% ({outcomes_text(counts, ('success',))})"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--episodes", type=int, default=100, help="calibration episodes per cell")
    parser.add_argument("--hole-tilt", default=None, help="low,high rad (default: the task's)")
    parser.add_argument("--robot", default=DEFAULT_ROBOT, choices=sorted(ROBOTS))
    args = parser.parse_args(argv)
    task = VERSIONS["v4"]
    if args.hole_tilt:
        tilt = tuple(float(v) for v in args.hole_tilt.split(","))
        task = dataclasses.replace(task, hole_tilt=tilt)
    seeds = evaluation_seeds(args.episodes, "calibration")
    print(f"{args.robot} v4, hole tilt {task.hole_tilt} rad, {args.episodes} calibration episodes")
    print("success (outcomes)\n")
    print("| policy | wrist (N m/rad) | " + " | ".join(f"mu {mu}" for mu in COEFFICIENTS) + " |")
    print("|---|---|" + "---|" * len(COEFFICIENTS))
    for name, policy in POLICIES.items():
        for wrist in WRIST[args.robot]:
            counts = [outcomes(policy, args.robot, wrist, mu, seeds, task) for mu in COEFFICIENTS]
            cells = [cell(c, len(seeds)) for c in counts]
            print(f"| {name} | {wrist:g} | " + " | ".join(cells) + " |", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
