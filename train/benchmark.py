"""The benchmark: the study's command line (human-prior vs from-scratch impedance learning), which
says what a study runs and writes what it found.

Its learners (the four modes, the controls that separate what the prior informs from where it
starts a learner, two experiments) x seeds x a fixed budget of env steps, run by
``train.study_runs`` (each run's learning curve on fixed evaluation episodes and its final
evaluation on more of them); the non-learned rows (pure model, expert replay, another episode's
and the population-mean expert schedule, the best constant, a scripted force-triggered switch) on
the same final episodes; statistics with rliable (``train.analysis``: IQM, stratified bootstrap
CIs, probability of improvement for the pairs that answer a question, sample-efficiency curves,
steps to 50% and 80% success) and the report (``train.study_report``).

    python train/benchmark.py --out results/benchmark            # the whole study (README)
    python train/benchmark.py --learners residual scratch --seeds 2 --seeds-extra 1 \
        --budget 4096 --eval-interval 2048 --eval-episodes 10 --final-episodes 10
    python train/benchmark.py --ray-address auto        # every run becomes a Ray task
    python train/benchmark.py --robot arm --learners residual scratch --seeds 5 \
        --budget 150000 --out results/benchmark-arm     # the arm's short study
    python train/benchmark.py --version v4              # on the part with friction
                                                        # (results/benchmark-v4)

Re-running with the same --out skips finished runs and redoes runs that died half way.
Writes ``study.json`` (every run's curve and the statistics), ``report.md`` and PNG figures.

Exit codes: 0 done, 2 bad input (one line on stderr), 130 stopped by Ctrl-C, 143 stopped by
SIGTERM (the finished runs' curves are kept; the same command continues the study).
"""

from __future__ import annotations

import argparse
import os
import sys
import time

from envs.robots import ROBOTS
from envs.tasks.peg_in_hole.config import VERSIONS
from train.cli import (
    Parser,
    RunError,
    output_folder,
    positive_integers,
    refuse_another_version,
    run_cli,
    versioned_folder,
    write_json_atomic,
)
from train.learners import LEARNERS, STUDY, in_group
from train.run_config import DEFAULTS, STUDY_VERSION
from train.stored import DEFAULT_ROBOT
from train.study_runs import RunSpec, execute
from train.tuned_choices import tuned_on, tuned_where_stored

MAIN, CONTROLS, EXTRA = (in_group(group) for group in ("main", "control", "extra"))


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    parser = Parser(__doc__)
    parser.add_argument(
        "--learners",
        nargs="+",
        default=list(STUDY),
        choices=sorted(LEARNERS),
        help="what to train: the modes "
        + ", ".join(MAIN)
        + "; the controls "
        + ", ".join(CONTROLS)
        + "; the experiments "
        + ", ".join(EXTRA),
    )
    parser.add_argument("--seeds", type=int, default=10, help="seeds per learner (0 .. N-1)")
    parser.add_argument(
        "--seeds-extra",
        type=int,
        default=5,
        help="seeds of the experiments (" + ", ".join(EXTRA) + ")",
    )
    parser.add_argument(
        "--budget", type=int, default=DEFAULTS.budget.total_timesteps, help="env steps per run"
    )
    parser.add_argument(
        "--eval-interval",
        type=int,
        default=DEFAULTS.evaluation.curve_interval,
        help="env steps between curve evaluations",
    )
    parser.add_argument(
        "--eval-episodes",
        type=int,
        default=DEFAULTS.evaluation.curve_episodes,
        help="fixed evaluation episodes per curve point",
    )
    parser.add_argument(
        "--final-episodes",
        type=int,
        default=DEFAULTS.evaluation.final_episodes,
        help="fixed evaluation episodes at the end",
    )
    parser.add_argument(
        "--workers",
        type=int,
        default=os.cpu_count() or 1,
        help="local processes (default: one per core)",
    )
    parser.add_argument(
        "--ray-address",
        default=None,
        help="run every training as a Ray task on this cluster ('auto', "
        "'ray://host:10001', or 'local' to start one here)",
    )
    parser.add_robot_argument()
    parser.add_study_version_argument()
    parser.add_argument(
        "--tuned",
        action=argparse.BooleanOptionalAction,
        default=DEFAULTS.tuning.tuned,
        help="run each learner at its tuned PPO setting (train/tuned/[<version>/]<robot>.json, "
        "from train/tune.py) where the tuning's robot has one for it on the version, its runs "
        "tagged tuned; the others at the equal defaults of agents.ppo, untagged (as "
        "train/ppo.py); --no-tuned: every learner at the equal default noise and learning rate",
    )
    parser.add_argument(
        "--tuned-on",
        default=None,
        choices=sorted(ROBOTS),
        help="the robot whose tuning the learners take (default: --robot's own; another "
        "robot's choices tag the runs tuned-<robot>)",
    )
    parser.add_argument("--reps", type=int, default=20_000, help="bootstrap repetitions")
    parser.add_argument(
        "--out", default=None, help="results folder (results/benchmark[-<version>])"
    )
    args = parser.parse_args(argv)
    args.out = args.out or versioned_folder("results/benchmark", args.version)
    positive_integers(
        args,
        "seeds",
        "seeds_extra",
        "budget",
        "eval_interval",
        "eval_episodes",
        "final_episodes",
        "workers",
        "reps",
    )
    if len(set(args.learners)) != len(args.learners):
        raise RunError(f"--learners must not repeat a learner, got {' '.join(args.learners)}")
    from train.tune import TUNING_SEED0

    if max(args.seeds, args.seeds_extra) > TUNING_SEED0:
        raise RunError(
            f"--seeds and --seeds-extra must be at most {TUNING_SEED0}: the tuning seeds start "
            f"there, got {max(args.seeds, args.seeds_extra)}"
        )
    if args.tuned_on is not None and not args.tuned:
        raise RunError(f"--tuned-on {args.tuned_on} takes a tuning; it contradicts --no-tuned")
    if args.tuned_on is not None:
        tuned_on(args.tuned_on, args.version)  # another robot's choices, named: it must have them
    args.tuned_on = args.tuned_on or args.robot
    if args.eval_interval > args.budget:
        raise RunError(
            f"--eval-interval ({args.eval_interval}) must not exceed --budget ({args.budget})"
        )
    return args


def tuning_tag(tuned: bool, tuned_on: str, robot: str) -> str:
    """A run's key names its PPO settings: ``tuned`` for the robot's own tuning,
    ``tuned-<robot>`` for another robot's choices, nothing at the equal defaults."""
    if not tuned:
        return ""
    return "tuned" if tuned_on == robot else f"tuned-{tuned_on}"


def run_settings(args: argparse.Namespace) -> dict[str, tuple[tuple, str]]:
    """Each learner's PPO settings over its record's and the tag of its runs' keys: its tuned
    setting where the tuning's robot has one for it (``tuning_tag``), else the equal defaults
    (no tag; every learner with ``--no-tuned``)."""
    tag = tuning_tag(args.tuned, args.tuned_on, args.robot)
    settings = {}
    for learner in args.learners:
        ppo = tuned_where_stored(learner, args.tuned_on, args.version) if args.tuned else None
        settings[learner] = ((), "") if ppo is None else (ppo, tag)
    return settings


def references(
    episodes: int, workers: int, robot: str = DEFAULT_ROBOT, version: str = STUDY_VERSION
) -> dict[str, float]:
    """The non-learned rows on the final evaluation's episodes of ``version``'s task (its own
    best constant)."""
    from agents.evaluation import evaluation_seeds
    from agents.stiffness_choices import evaluate_entries
    from train.learners import non_learned_entries

    names = {
        "pure model K_hat": "pure model",
        "expert replay K_star": "expert replay",
        "expert replay, another episode's K_star": "expert, another episode's K_star",
        "expert replay, population-mean K_star": "expert, population-mean K_star",
        "scripted force-triggered switch": "scripted force-triggered switch",
        "best constant": "best constant (stiffness map)",
    }
    env = {"robot": robot, "task": VERSIONS[version]}
    summaries = evaluate_entries(
        non_learned_entries(robot, version), evaluation_seeds(episodes), workers, env
    )
    return {names[s.policy]: s.success_rate for s in summaries}


def run(argv: list[str] | None) -> int:
    args = parse_args(argv)
    out = output_folder(args.out)
    refuse_another_version(out, "study.json", args.version)
    per_learner = run_settings(args)
    untuned = [learner for learner, (ppo, _) in per_learner.items() if args.tuned and not ppo]
    if untuned:
        print(
            f"at the equal defaults (no tuned setting on {args.tuned_on}, {args.version}): "
            + " ".join(untuned)
        )
    specs = [
        RunSpec(
            learner,
            seed,
            args.budget,
            args.eval_interval,
            args.eval_episodes,
            args.final_episodes,
            robot=args.robot,
            ppo=per_learner[learner][0],
            tag=per_learner[learner][1],
            version=args.version,
        )
        for learner in args.learners
        for seed in range(args.seeds_extra if LEARNERS[learner].group == "extra" else args.seeds)
    ]
    started = time.time()

    def report_progress(spec, record):
        print(
            f"  {spec.key}: final success {record['final']['success_rate']:.2f} "
            f"({record['wall_time_s']:.0f} s)",
            flush=True,
        )

    address = args.ray_address
    if address == "local":
        import ray

        ray.init(num_cpus=args.workers, include_dashboard=False, log_to_driver=False)
    print(f"{len(specs)} runs ({'Ray' if address else f'{args.workers} local workers'})")
    records = execute(specs, out, args.workers, address, on_done=report_progress)

    from train.analysis import analyse
    from train.study_report import markdown_report, write_figures

    refs = references(args.final_episodes, args.workers, args.robot, args.version)
    report = analyse(records, refs, tuple(args.learners), args.reps)
    settings = vars(args) | {"wall_time_s": time.time() - started}
    write_json_atomic(
        out / "study.json", {"settings": settings, "statistics": report, "runs": records}
    )
    text = markdown_report(report, settings)
    (out / "report.md").write_text(text)
    write_figures(report, out)
    print(text)
    return 0


def main(argv: list[str] | None = None) -> int:
    return run_cli(lambda: run(argv))


if __name__ == "__main__":
    sys.exit(main())
