"""How close each action space gets to the expert, without training: the action that commands the
expert's ``K_star(t)`` in the mode (``stiffness_to_action``, the mode's exact inverse, clipped to
``[-1, 1]`` by the env where ``K_star`` lies outside the bounds), replayed on the evaluation
episodes. A ceiling on what a learner in that action space can reach.

``--bounds`` first measures the correction the log-Euclidean residual must express,
``F^T (log K_star - log K_hat) F`` over every control step of calibration episodes (never the
evaluation ones), in the prior's axes and in the task frame: the percentiles its default bounds
(1.7 on the diagonal, 1.2 off it) were chosen from.

``--sources`` measures, for each prior the residual can start from (the episode's own ``K_hat``,
another episode's, the population mean's, the best constant), how far it is from the episode's
own ``K_star`` (``||log K_star - log K_prior||_F`` per control step) and how much of that a
correction that depends on the phase alone leaves (the correction's mean over episodes at each
step, subtracted), in the task frame and in the prior's axes: what a residual that ignores the
episode would keep.

    python scripts/residual_reach.py --episodes 200 --bounds --sources
"""

from __future__ import annotations

import argparse
import math
import sys

import numpy as np

import envs  # noqa: F401  (registers the ids)
from agents.evaluation import evaluate, evaluation_seeds, outcomes_text
from agents.policies import (
    ConstantStiffnessPolicy,
    ExpertReplayPolicy,
    PureModelPolicy,
    ScheduleReplayPolicy,
)
from envs.modes import RESIDUAL_FRAMES, LogEuclideanResidualMode
from envs.robots import ROBOTS
from envs.schedules import (
    CONSTANT_SOURCES,
    STIFFNESS_SOURCES,
    constant_schedule,
    flattened_schedule,
    recentred_schedule,
    stiffness_schedules,
)
from envs.tasks.peg_in_hole import PegInHoleEnv
from envs.tasks.peg_in_hole.config import VERSIONS
from human_prior.metrics import spd_log
from train.cli import RunError
from train.learner_record import THE_BEST_CONSTANT, with_the_best_constant
from train.stored import DEFAULT_ROBOT, TOP_VERSION, best_constant

LOG_EUCLIDEAN = {"mode": "residual", "residual_parameterization": "log_euclidean"}
EIGEN = {"mode": "residual", "residual_parameterization": "eigen"}
ACTION_SPACES = {
    "scratch (full authority: K_star exactly)": {"mode": "scratch"},
    "residual, eigen, beta 1, rotation 0.6 (v2's default)": EIGEN,
    "residual, eigen, beta 2, rotation 1.2": EIGEN | {"beta": 2.0, "max_rotation": 1.2},
    "residual, eigen, beta 1, no rotation": EIGEN | {"residual_rotation": False},
    "residual, log-Euclidean, prior's axes, bounds 1.7 / 1.2": LOG_EUCLIDEAN,
    "residual, log-Euclidean, task frame, bounds 1.7 / 1.2": LOG_EUCLIDEAN
    | {"residual_frame": "task"},
    "residual, log-Euclidean, prior's axes, on the best constant (not K_hat)": LOG_EUCLIDEAN
    | {"stiffness_source": "constant", "constant_stiffness": THE_BEST_CONSTANT},
    "residual, log-Euclidean, prior's axes, on K_hat's time-average (flattened)": LOG_EUCLIDEAN
    | {"stiffness_source": "flattened"},
    "residual, log-Euclidean, prior's axes, on K_hat's time course at the best constant's level "
    "(recentred)": LOG_EUCLIDEAN
    | {"stiffness_source": "recentred", "constant_stiffness": THE_BEST_CONSTANT},
    "diagonal (task-frame gains)": {"mode": "diagonal"},
}
PERCENTILES = (50, 90, 99, 99.5)


def on_task(env_kwargs: dict, robot: str, version: str) -> dict:
    """``env_kwargs`` on ``robot`` and task ``version``, ``THE_BEST_CONSTANT`` made the best
    constant of the robot's map on that version (``train.stored.best_constant``, which refuses a
    robot without one)."""
    kwargs = env_kwargs | {"robot": robot, "task": VERSIONS[version]}
    if THE_BEST_CONSTANT not in kwargs.values():  # a robot without a map needs none
        return kwargs
    return with_the_best_constant(kwargs, best_constant(robot, version))


def corrections(
    n_episodes: int, frame: str, first: int = 0, version: str = TOP_VERSION
) -> tuple[np.ndarray, np.ndarray]:
    """|diagonal| and |off-diagonal| components of ``F^T (log K_star - log K_hat) F`` at every
    control step of ``n_episodes`` calibration episodes from the ``first`` on (both schedules in
    robot units: the gain cancels in the difference, so the figures hold for either robot)."""
    mode = LogEuclideanResidualMode(frame=frame)
    env = PegInHoleEnv(mode="scratch", task=VERSIONS[version])
    rows = []
    for seed in evaluation_seeds(first + n_episodes, "calibration")[first:]:
        env.reset(seed=seed)
        prior, expert = env.episode.prior, env.episode.expert
        rows += [
            mode.correction(expert.matrix(k), prior.eigenvalues[k], prior.axes[k])
            for k in range(len(expert))
        ]
    rows = np.abs(np.array(rows))
    return rows[:, :3].ravel(), rows[:, 3:].ravel()


def print_bounds(n_episodes: int, version: str) -> None:
    print(f"|correction| over every control step of {n_episodes} calibration episodes\n")
    print("| frame | part | " + " | ".join(f"{p}th percentile" for p in PERCENTILES) + " |")
    print("|---|---|" + "---|" * len(PERCENTILES))
    for frame in RESIDUAL_FRAMES:
        parts = zip(
            ("diagonal", "off-diagonal"),
            corrections(n_episodes, frame, version=version),
            strict=True,
        )
        for part, values in parts:
            cells = " | ".join(f"{np.percentile(values, p):.2f}" for p in PERCENTILES)
            print(f"| {frame} | {part} | {cells} |")
    print()


def source_gaps(
    n_episodes: int, source: str, robot: str = DEFAULT_ROBOT, version: str = TOP_VERSION
) -> dict[str, np.ndarray]:
    """``log K_star - log K_prior`` at every control step of ``n_episodes`` calibration episodes,
    ``(episodes, steps, 3, 3)``, in the task frame and in the prior's axes, for the prior of
    ``source`` (``"constant"``, ``"recentred"``: on the best constant of the robot's map on
    ``version``) against each episode's own ``K_star``."""
    kwargs = {"mode": "residual", "stiffness_source": source}
    if source in CONSTANT_SOURCES:
        kwargs["constant_stiffness"] = THE_BEST_CONSTANT
    env = PegInHoleEnv(**on_task(kwargs, robot, version))
    task, prior_axes = [], []
    for seed in evaluation_seeds(n_episodes, "calibration"):
        env.reset(seed=seed)
        prior = env.prior_schedule
        gap = spd_log(env.episode.expert.matrices) - prior.log_matrices()
        task.append(gap)
        prior_axes.append(np.swapaxes(prior.axes, -1, -2) @ gap @ prior.axes)
    return {"task frame": np.array(task), "prior's axes": np.array(prior_axes)}


def print_source_gaps(n_episodes: int, robot: str, version: str) -> None:
    print(
        f"log K_star - log K_prior over every control step of {n_episodes} calibration episodes "
        "(Frobenius norm, log-units: median (90th percentile))\n"
    )
    print("| prior | frame | gap to the own K_star | left after the best phase-only correction |")
    print("|---|---|---|---|")
    for source in STIFFNESS_SOURCES:
        for frame, gap in source_gaps(n_episodes, source, robot, version).items():
            left = gap - gap.mean(axis=0, keepdims=True)  # the phase-only correction removed
            cells = [np.linalg.norm(x, axis=(-2, -1)) for x in (gap, left)]
            text = " | ".join(f"{np.median(c):.2f} ({np.percentile(c, 90):.2f})" for c in cells)
            print(f"| {source} | {frame} | {text} |")
    print()


def human_schedule(source: str, level=None, flatten: bool = False):
    """``schedule(env)`` for ``ScheduleReplayPolicy``: the prior of ``source`` (own, shuffled,
    mean) for the env's episode; flattened to its time-average; or its time course moved onto
    another level: ``"own"`` the episode's own ``K_hat``'s time-average, a 3x3 that constant's."""

    def schedule(env) -> np.ndarray:
        def prior_of(name: str):
            return stiffness_schedules(env.episode, name, env.task_config, env.dt, env.n_steps)[0]

        prior = prior_of(source)
        if flatten:
            prior = flattened_schedule(prior)
        elif isinstance(level, str):
            prior = recentred_schedule(prior, flattened_schedule(prior_of(level)))
        elif level is not None:
            prior = recentred_schedule(prior, constant_schedule(level, env.n_steps))
        return prior.matrices

    return schedule


# The ``--shapes`` rows: (name, source of the time course, its level); level None keeps the
# source's own, "flat" is the own prior's time-average, "C" the (scaled) best constant's.
SHAPE_ROWS = (
    ("K_hat: own level, own time course (the pure model)", "own", None),
    ("own level, no time course", "own", "flat"),
    ("own level, the population mean's time course", "mean", "own"),
    ("own level, another episode's time course", "shuffled", "own"),
    ("C: C's level, no time course", None, "C"),
    ("C's level, own time course", "own", "C"),
    ("C's level, the population mean's time course", "mean", "C"),
    ("C's level, another episode's time course", "shuffled", "C"),
    ("expert replay K_star", None, None),
)
SHAPE_DIFFERENCES = (  # (first, second) row indices
    (5, 4),
    (5, 6),
    (5, 7),
    (6, 4),
    (7, 4),
    (0, 2),
    (0, 3),
    (0, 1),
)


def shape_policy(source: str | None, level, constant: np.ndarray):
    """The policy factory of one ``SHAPE_ROWS`` row."""
    if source is None:
        if level == "C":
            return lambda env: ConstantStiffnessPolicy(env, constant)
        return ExpertReplayPolicy
    if level is None:
        return PureModelPolicy
    levels = {"C": constant, "own": "own", "flat": None}
    schedule = human_schedule(source, levels[level], flatten=level == "flat")
    return lambda env: ScheduleReplayPolicy(env, schedule)


def print_shapes(
    n_episodes: int, robot: str, level_scale: float = 1.0, version: str = TOP_VERSION
) -> None:
    """Each base the residual can start from, replayed without correction (full authority: the
    schedule is commanded as it is within scratch's eigenvalue range, [30, 8000] N/m, clipped
    outside it), on the evaluation episodes and the fresh set: the human prior split into its
    level and its time course, and the time course's controls on two levels (the own prior's and
    ``C``, ``level_scale`` times the robot's best constant)."""
    constant = level_scale * np.array(best_constant(robot, version))
    sets = {"evaluation": n_episodes, "fresh": n_episodes}
    print(
        f"Each base replayed as it is ({robot} {version}, scratch mode; C = {level_scale:g} x the "
        "best constant), success (95% CI)\n"
    )
    print("| schedule | " + " | ".join(f"{n} {name} episodes" for name, n in sets.items()) + " |")
    print("|---|" + "---|" * len(sets))
    successes = {}  # (row, set) -> per-episode success, the same episodes in every row
    for name, source, level in SHAPE_ROWS:
        policy = shape_policy(source, level, constant)
        cells = []
        for episode_set, n in sets.items():
            env_kwargs = on_task({"mode": "scratch"}, robot, version)
            summary, records = evaluate(policy, env_kwargs, evaluation_seeds(n, episode_set), name)
            successes[name, episode_set] = np.array([r.success for r in records], dtype=float)
            cells.append(success_cell(summary))
        print(f"| {name} | " + " | ".join(cells) + " |", flush=True)
    names = [row[0] for row in SHAPE_ROWS]
    print("\nPaired differences on the same episodes, points (95% bootstrap CI over episodes)\n")
    print("| difference | " + " | ".join(f"{name} episodes" for name in sets) + " |")
    print("|---|" + "---|" * len(sets))
    for first, second in SHAPE_DIFFERENCES:
        cells = [
            paired_difference_cell(successes[names[first], s], successes[names[second], s])
            for s in sets
        ]
        print(f"| {names[first]} - {names[second]} | " + " | ".join(cells) + " |")
    print()


def paired_difference_cell(first: np.ndarray, second: np.ndarray, reps: int = 10_000) -> str:
    """Mean of ``first - second`` over the same episodes, in points, with a percentile bootstrap
    CI that resamples episodes (seeded: the same figures every time)."""
    difference = first - second
    draws = np.random.default_rng(0).integers(0, len(difference), (reps, len(difference)))
    low, high = np.percentile(difference[draws].mean(axis=1), [2.5, 97.5])
    return f"{100 * difference.mean():+.1f} ({100 * low:+.1f} to {100 * high:+.1f})"


def success_cell(summary) -> str:
    low, high = summary.success_ci_low, summary.success_ci_high
    return f"{100 * summary.success_rate:.0f}% ({100 * low:.0f}-{100 * high:.0f})"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--episodes", type=int, default=200)
    parser.add_argument("--robot", default=DEFAULT_ROBOT, choices=sorted(ROBOTS))
    parser.add_argument(
        "--version",
        default=TOP_VERSION,
        choices=tuple(VERSIONS),
        help=f"the task version (default {TOP_VERSION}, the study's; v4: the part with friction)",
    )
    parser.add_argument("--bounds", action="store_true", help="measure the correction first")
    parser.add_argument(
        "--sources", action="store_true", help="each prior's gap to the own K_star first"
    )
    parser.add_argument(
        "--shapes",
        action="store_true",
        help="each base replayed first: the human prior's level and time course apart",
    )
    parser.add_argument(
        "--no-reach", action="store_true", help="only the tables asked for first, not the reach"
    )
    parser.add_argument(
        "--level-scale",
        type=float,
        default=1.0,
        help="--shapes: C, the level the time courses are moved onto, is this times the best "
        "constant",
    )
    args = parser.parse_args(argv)
    if args.episodes < 1:
        print(f"error: --episodes must be positive, got {args.episodes}", file=sys.stderr)
        return 2
    if not (math.isfinite(args.level_scale) and args.level_scale > 0):
        print(
            f"error: --level-scale must be a positive number, got {args.level_scale}",
            file=sys.stderr,
        )
        return 2
    if args.shapes or args.sources or not args.no_reach:  # these build on the best constant
        try:
            best_constant(args.robot, args.version)
        except RunError as error:
            parser.error(str(error))
    if args.bounds:
        print_bounds(args.episodes, args.version)
    if args.sources:
        print_source_gaps(args.episodes, args.robot, args.version)
    if args.shapes:
        print_shapes(args.episodes, args.robot, args.level_scale, args.version)
    if args.no_reach:
        return 0
    seeds = evaluation_seeds(args.episodes)
    print(
        f"K_star commanded in each action space, {args.robot} {args.version}, {args.episodes} "
        "evaluation episodes\n"
    )
    print("| action space | expert's action: success (95% CI) | outcomes | the base (a = 0) |")
    print("|---|---|---|---|")
    for name, env_kwargs in ACTION_SPACES.items():
        env_kwargs = on_task(env_kwargs, args.robot, args.version)
        summary, _ = evaluate(ExpertReplayPolicy, env_kwargs, seeds, name)
        outcomes = outcomes_text(summary.outcomes)
        base = "—"
        if env_kwargs["mode"] == "residual":  # the prior in use, uncorrected
            base = success_cell(evaluate(PureModelPolicy, env_kwargs, seeds, name)[0])
        print(f"| {name} | {success_cell(summary)} | {outcomes} | {base} |", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
