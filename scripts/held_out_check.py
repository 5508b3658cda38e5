"""The stiffness map's reference rows and the stored best constant once more, on fresh-set
episodes that no map, calibration or probe has used: the fresh set's seeds from ``--first`` on
(a map's fresh set is its first 300). The check for a calibration whose held-out episodes were
looked at before its map (docs/friction.md, "Calibration").

    python scripts/held_out_check.py --robot arm
    python scripts/held_out_check.py --robot floating_peg --first 300 --episodes 300
"""

from __future__ import annotations

import argparse
import sys

import numpy as np

from agents.evaluation import SET_SIZE, evaluation_seeds, results_table
from agents.stiffness_choices import constant_entry, evaluate_entries, reference_entries
from envs.robots import ROBOTS
from envs.tasks.peg_in_hole.config import DEFAULT_VERSION, VERSIONS
from train.cli import RunError
from train.stored import BEST_CONSTANTS_DIR, DEFAULT_ROBOT, best_constant, stored_path


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--robot", default=DEFAULT_ROBOT, choices=sorted(ROBOTS))
    parser.add_argument("--version", default=DEFAULT_VERSION, choices=tuple(VERSIONS))
    parser.add_argument("--first", type=int, default=300, help="the first fresh-set index used")
    parser.add_argument("--episodes", type=int, default=300)
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args(argv)
    if args.first < 0 or args.episodes < 1 or args.first + args.episodes > SET_SIZE:
        parser.error(f"--first and --episodes must pick seeds within the set's {SET_SIZE}")
    seeds = evaluation_seeds(args.first + args.episodes, "fresh")[args.first :]
    try:
        best = np.array(best_constant(args.robot, args.version))
    except RunError as error:
        parser.error(str(error))
    entries = reference_entries() + [constant_entry("best constant #1 (CMA-ES)", best)]
    task = {"robot": args.robot, "task": VERSIONS[args.version]}
    summaries = evaluate_entries(entries, seeds, args.workers, task)
    last = args.first + args.episodes - 1
    print(f"{args.robot} {args.version}, fresh-set episodes {args.first}-{last}")
    print(f"(the best constant: {stored_path(BEST_CONSTANTS_DIR, args.robot, args.version)})\n")
    print(results_table(summaries))
    return 0


if __name__ == "__main__":
    sys.exit(main())
