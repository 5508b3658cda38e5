"""Where the episodes end: the tip's final depth and its distance from the hole's axis per outcome,
for the pure model and the expert replay on calibration episodes. A peg ending less than 3 mm deep
is in the entry's fillet (3 mm) if it is within 3.25 mm of the axis (the fillet's width at the
nominal clearance), and on the part's flat top face beside the hole if it is farther (the cable
dragged it there); a stall deeper than 3 mm would be a jam in the hole.

    python scripts/outcome_depths.py --version v4 --episodes 100
    python scripts/outcome_depths.py --version v4 --robot arm
"""

from __future__ import annotations

import argparse
import sys

import numpy as np

from agents.evaluation import evaluation_seeds
from agents.stiffness_choices import MapEntry, evaluate_entry_records
from envs.robots import ROBOTS
from envs.tasks.peg_in_hole.config import VERSIONS
from train.stored import DEFAULT_ROBOT

FILLET = 3e-3  # m, the entry's rounded edge (envs/assets/tasks/peg_in_hole.xml)
OFF_THE_FILLET = 3.25e-3  # m off the axis: the peg's edge past the fillet (0.25 mm clearance)
ENTRIES = (MapEntry("pure model", "prior", mode="residual"), MapEntry("expert", "expert"))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--robot", default=DEFAULT_ROBOT, choices=sorted(ROBOTS))
    parser.add_argument("--version", default="v4", choices=tuple(VERSIONS))
    parser.add_argument("--episodes", type=int, default=100, help="calibration episodes")
    args = parser.parse_args(argv)
    seeds = evaluation_seeds(args.episodes, "calibration")
    print(f"{args.robot} {args.version}, {args.episodes} calibration episodes\n")
    print(
        "| policy | outcome | episodes | final depth, median (range), mm "
        "| off the axis, median (range), mm | in the fillet | on the top face |"
    )
    print("|---|---|---|---|---|---|---|")
    for entry in ENTRIES:
        overrides = {"robot": args.robot, "task": VERSIONS[args.version]}
        _, records = evaluate_entry_records(entry, seeds, overrides)
        for outcome in sorted({r.outcome for r in records}):
            ended = [r for r in records if r.outcome == outcome]
            depths = np.array([r.final_depth for r in ended])
            offsets = np.array([r.final_offset for r in ended])
            shallow = depths < FILLET
            in_fillet, on_top = (
                shallow & (offsets <= OFF_THE_FILLET),
                shallow & (offsets > OFF_THE_FILLET),
            )
            print(
                f"| {entry.name} | {outcome} | {len(ended)} | {1e3 * np.median(depths):.1f} "
                f"({1e3 * depths.min():.1f}-{1e3 * depths.max():.1f}) "
                f"| {1e3 * np.median(offsets):.1f} ({1e3 * offsets.min():.1f}-"
                f"{1e3 * offsets.max():.1f}) | {in_fillet.mean():.0%} | {on_top.mean():.0%} |"
            )
    return 0


if __name__ == "__main__":
    sys.exit(main())
