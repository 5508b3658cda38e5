"""The physics timestep's convergence check, episode by episode: the expert replay and a constant
stiffness (the version's best constant) on the same calibration episodes at the chosen timestep
and at finer ones; the share of episodes whose outcome (success, force, side_load, normal_force,
stall, timeout) changes. The requirement for a timestep: at most 5% of the episodes change outcome
against the finer one, for both policies. The pure model is shown beside them (the check does not
require it): its stalls and time-outs trade places more often, its successes barely.

    python scripts/timestep_convergence.py --version v4 --episodes 200
    python scripts/timestep_convergence.py --version v4 --robot arm --episodes 100
"""

from __future__ import annotations

import argparse
import json
import sys
from collections import Counter
from pathlib import Path

import numpy as np

from agents.evaluation import evaluation_seeds, outcomes_text
from agents.stiffness_choices import MapEntry, constant_entry, evaluate_entry_records
from envs.robots import ROBOTS
from envs.tasks.peg_in_hole.config import VERSIONS
from train import stored
from train.cli import RunError
from train.stored import DEFAULT_ROBOT

TIMESTEPS = (0.003125, 0.0015625, 0.00078125)  # s: the env's, then halved (16, 32, 64 per step)


def best_constant(robot: str, version: str, path: str | None) -> np.ndarray:
    """The constant compared: ``--constant`` (a stiffness map's best_constant.json), else the
    version's stored best constant (``train.stored.best_constant``, which refuses a robot without
    a map on the version rather than take another version's)."""
    if path is None:
        return np.array(stored.best_constant(robot, version))
    record = json.loads(Path(path).read_text())
    if record.get("version", stored.TOP_VERSION) != version:
        print(f"(the constant is {path}'s, a {record.get('version', stored.TOP_VERSION)} map's)")
    return np.array(record["stiffness"])


def changes(first: list[str], second: list[str], only: str | None = None) -> int:
    """Episodes whose outcome differs between two runs (``only``: whether it is that outcome)."""
    if only is None:
        return sum(a != b for a, b in zip(first, second, strict=True))
    return sum((a == only) != (b == only) for a, b in zip(first, second, strict=True))


def share(n: int, episodes: int) -> str:
    return f"{n} ({100 * n / episodes:.1f}%)"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--robot", default=DEFAULT_ROBOT, choices=sorted(ROBOTS))
    parser.add_argument("--version", default="v4", choices=tuple(VERSIONS))
    parser.add_argument("--episodes", type=int, default=200, help="calibration episodes")
    parser.add_argument("--finest", type=int, default=2, help="timesteps compared (2 or 3)")
    parser.add_argument(
        "--constant", default=None, help="a best_constant.json (default: the version's stored one)"
    )
    args = parser.parse_args(argv)
    if args.finest not in (2, 3):
        parser.error(f"--finest must be 2 or 3, got {args.finest}")
    try:
        stiffness = best_constant(args.robot, args.version, args.constant)
    except RunError as error:
        parser.error(str(error))
    entries = (
        MapEntry("expert replay", "expert"),
        constant_entry("best constant", stiffness),
        MapEntry("pure model (beside)", "prior", mode="residual"),
    )
    seeds = evaluation_seeds(args.episodes, "calibration")
    timesteps = TIMESTEPS[: args.finest]
    print(f"{args.robot} {args.version}, {args.episodes} calibration episodes\n")
    print(
        "| policy | timestep (ms) | success | outcomes | outcome changed against the next finer "
        "| success changed | outcome changed against the finest |"
    )
    print("|---|---|---|---|---|---|---|")
    for entry in entries:
        outcomes = {}
        for dt in timesteps:
            overrides = {
                "robot": args.robot,
                "task": VERSIONS[args.version],
                "physics_timestep": dt,
            }
            _, records = evaluate_entry_records(entry, seeds, overrides)
            outcomes[dt] = [r.outcome for r in records]
        for coarse, fine in zip(timesteps, [*timesteps[1:], None], strict=True):
            counts = Counter(outcomes[coarse])
            changed = flipped = finest = "-"
            if fine is not None:
                changed = share(changes(outcomes[coarse], outcomes[fine]), len(seeds))
                flipped = share(changes(outcomes[coarse], outcomes[fine], "success"), len(seeds))
                finest = share(changes(outcomes[coarse], outcomes[timesteps[-1]]), len(seeds))
            print(
                f"| {entry.name} | {1e3 * coarse:g} "
                f"| {100 * counts['success'] / len(seeds):.1f}% | "
                + outcomes_text(counts, ("success",))
                + f" | {changed} | {flipped} | {finest} |",
                flush=True,
            )
    return 0


if __name__ == "__main__":
    sys.exit(main())
