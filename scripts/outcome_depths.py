"""Where the episodes end: the tip's final depth per outcome, for the pure model and the expert
replay on calibration episodes. A stall at 0-3 mm is a peg held in the entry's fillet (3 mm); one
deeper would be a jam in the hole.

    python scripts/outcome_depths.py --version v4 --episodes 100
    python scripts/outcome_depths.py --version v4 --robot arm
"""

from __future__ import annotations

import argparse
import sys

import numpy as np

from agents.evaluation import evaluate, evaluation_seeds
from agents.policies import ExpertReplayPolicy, PureModelPolicy
from envs.robots import ROBOTS
from envs.tasks.peg_in_hole.config import VERSIONS
from train.stored import DEFAULT_ROBOT

FILLET = 3e-3  # m, the entry's rounded edge (envs/assets/tasks/peg_in_hole.xml)
POLICIES = {"pure model": (PureModelPolicy, "residual"), "expert": (ExpertReplayPolicy, "scratch")}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--robot", default=DEFAULT_ROBOT, choices=sorted(ROBOTS))
    parser.add_argument("--version", default="v4", choices=tuple(VERSIONS))
    parser.add_argument("--episodes", type=int, default=100, help="calibration episodes")
    args = parser.parse_args(argv)
    seeds = evaluation_seeds(args.episodes, "calibration")
    print(f"{args.robot} {args.version}, {args.episodes} calibration episodes\n")
    print("| policy | outcome | episodes | final depth, median (range), mm | in the fillet |")
    print("|---|---|---|---|---|")
    for name, (factory, mode) in POLICIES.items():
        kwargs = {"mode": mode, "robot": args.robot, "task": VERSIONS[args.version]}
        _, records = evaluate(factory, kwargs, seeds, name)
        for outcome in sorted({r.outcome for r in records}):
            depths = np.array([1e3 * r.final_depth for r in records if r.outcome == outcome])
            print(
                f"| {name} | {outcome} | {len(depths)} | {np.median(depths):.1f} "
                f"({depths.min():.1f}-{depths.max():.1f}) | {np.mean(depths < 1e3 * FILLET):.0%} |"
            )
    return 0


if __name__ == "__main__":
    sys.exit(main())
