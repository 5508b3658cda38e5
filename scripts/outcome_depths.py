"""Where the episodes end: the tip's final depth and its distance from the hole's axis per outcome,
for the pure model and the expert replay on calibration episodes. A peg ending less than 3 mm deep
is in the entry's fillet (3 mm) if it is within 3.25 mm of the axis (the fillet's width at the
nominal clearance), and on the part's flat top face beside the hole if it is farther (the cable
dragged it there); a stall deeper than 3 mm would be a jam in the hole.

With ``--set NAME=VALUE[,HIGH]`` (a ``TaskConfig`` field, as ``calibrate.py`` takes it) the same
episodes are run with that change too, and a second table pairs them: per policy, the episodes
whose outcome the change moves, grouped by the two outcomes, with how far off the axis the tip got
(its largest distance over the episode) and where it ended, in the task and with the change.

    python scripts/outcome_depths.py --version v4 --episodes 100
    python scripts/outcome_depths.py --version v4 --robot arm
    python scripts/outcome_depths.py --version v4 --episodes 200 --set friction=0,0
    python scripts/outcome_depths.py --set friction=0.6,0.6 --trace 2000073   # one episode

``--trace SEED`` prints one episode of the expert (``--policy``) instead, control step by control
step, with ``--set``'s change if given: the depth, the distance from the axis, the side load and
the summed normal force (each the step's peak) and the friction's use at the step's end (1: the
friction at ``mu N``, sliding; below: sticking).
"""

from __future__ import annotations

import argparse
import sys
from collections import defaultdict

import numpy as np

import envs
from agents.evaluation import EpisodeRecord, evaluation_seeds, tip_offset
from agents.stiffness_choices import MapEntry, evaluate_entry_records, policy_factory
from envs.config import override
from envs.robots import ROBOTS
from envs.tasks.peg_in_hole.config import VERSIONS
from train.cli import parse_setting
from train.stored import DEFAULT_ROBOT

FILLET = 3e-3  # m, the entry's rounded edge (envs/assets/tasks/peg_in_hole.xml)
OFF_THE_FILLET = 3.25e-3  # m off the axis: the peg's edge past the fillet (0.25 mm clearance)
ENTRIES = (MapEntry("pure model", "prior", mode="residual"), MapEntry("expert", "expert"))


def spread(values_m: list[float]) -> str:
    """Median (range) in mm."""
    mm = 1e3 * np.array(values_m)
    return f"{np.median(mm):.1f} ({mm.min():.1f}-{mm.max():.1f})"


def where_they_end(name: str, records: list[EpisodeRecord]) -> None:
    """The first table's rows of one policy: per outcome, the final depth and offset."""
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
            f"| {name} | {outcome} | {len(ended)} | {spread(list(depths))} "
            f"| {spread(list(offsets))} | {in_fillet.mean():.0%} | {on_top.mean():.0%} |"
        )


def what_the_change_moves(
    name: str, task: list[EpisodeRecord], changed: list[EpisodeRecord]
) -> None:
    """The second table's rows of one policy: the episodes whose outcome the change moves."""
    moved = defaultdict(list)
    for a, b in zip(task, changed, strict=True):
        if a.outcome != b.outcome:
            moved[(a.outcome, b.outcome)].append((a, b))
    for (before, after), pairs in sorted(moved.items(), key=lambda item: -len(item[1])):
        a, b = zip(*pairs, strict=True)
        print(
            f"| {name} | {before} -> {after} | {len(pairs)} "
            f"| {spread([r.largest_offset for r in a])} | {spread([r.largest_offset for r in b])} "
            f"| {spread([r.final_offset for r in b])} | {spread([r.final_depth for r in b])} |"
        )


def trace(entry: MapEntry, seed: int, env_kwargs: dict) -> None:
    """One episode of ``entry``, control step by control step."""
    env = envs.make(mode=entry.mode, **env_kwargs)
    try:
        policy, unwrapped = policy_factory(entry)(env), env.unwrapped
        observation, _ = env.reset(seed=seed)
        print(
            "| step | depth (mm) | off the axis (mm) | side load (N) | summed normal force (N) "
            "| friction use |"
        )
        print("|---|---|---|---|---|---|")
        done = False
        while not done:
            action, _ = policy.predict(observation, deterministic=True)
            observation, _, terminated, truncated, info = env.step(action)
            offset = tip_offset(unwrapped)
            print(
                f"| {info['step']} | {1e3 * info['depth']:.2f} | {1e3 * offset:.2f} "
                f"| {info['lateral_force']:.1f} | {info['normal_force']:.1f} "
                f"| {info['friction_use']:.2f} |"
            )
            done = terminated or truncated
        print(f"\n{info['failure'] or ('success' if info['is_success'] else 'timeout')}")
    finally:
        env.close()


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--robot", default=DEFAULT_ROBOT, choices=sorted(ROBOTS))
    parser.add_argument("--version", default="v4", choices=tuple(VERSIONS))
    parser.add_argument("--episodes", type=int, default=100, help="calibration episodes")
    parser.add_argument("--set", default=None, help="name=value[,high]: the change paired")
    parser.add_argument("--trace", type=int, default=None, help="one episode's seed, step by step")
    parser.add_argument(
        "--policy", default="expert", choices=[e.name for e in ENTRIES], help="--trace's policy"
    )
    args = parser.parse_args(argv)
    if args.episodes < 1:
        parser.error(f"--episodes must be positive, got {args.episodes}")
    task = VERSIONS[args.version]
    try:
        changed_task = None if args.set is None else override(task, dict([parse_setting(args.set)]))
    except (TypeError, ValueError) as error:
        parser.error(str(error))
    if args.trace is not None:
        entry = next(e for e in ENTRIES if e.name == args.policy)
        trace(entry, args.trace, {"robot": args.robot, "task": changed_task or task})
        return 0
    seeds = evaluation_seeds(args.episodes, "calibration")
    records = {}
    for entry in ENTRIES:
        overrides = {"robot": args.robot, "task": task}
        records[entry.name] = evaluate_entry_records(entry, seeds, overrides)[1]
    print(f"{args.robot} {args.version}, {args.episodes} calibration episodes\n")
    print(
        "| policy | outcome | episodes | final depth, median (range), mm "
        "| off the axis, median (range), mm | in the fillet | on the top face |"
    )
    print("|---|---|---|---|---|---|---|")
    for name, ended in records.items():
        where_they_end(name, ended)
    if changed_task is None:
        return 0
    print(f"\nWhat {args.set} moves, episode by episode (the task -> with {args.set}):\n")
    print(
        "| policy | outcome | episodes | farthest off the axis, the task, mm "
        f"| farthest off the axis, {args.set}, mm | off the axis at the end, {args.set}, mm "
        f"| final depth, {args.set}, mm |"
    )
    print("|---|---|---|---|---|---|---|")
    for entry in ENTRIES:
        overrides = {"robot": args.robot, "task": changed_task}
        what_the_change_moves(
            entry.name, records[entry.name], evaluate_entry_records(entry, seeds, overrides)[1]
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
