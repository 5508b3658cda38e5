"""Tuning: each learner's initial exploration noise and learning rate, chosen with the same budget
for every learner, on seeds and episodes of their own, by a rule fixed before the runs. The study
then runs every learner at its choice on fresh seeds (``train/benchmark.py --tuned``).

    python train/tune.py --workers 2                          # the README's tuning
    python train/tune.py --learners residual scratch --seeds 2 --budget 4096 \
        --eval-interval 2048 --eval-episodes 5 --noise 0.15 1.2 --learning-rates 1e-3
    python train/tune.py --version v4 --workers 2             # v4's tuning (results/tuning-v4)

The protocol (written before the runs; the README's "Tuning" section):

- Seeds: ``TUNING_SEED0 + i`` (1000, 1001, ...); a run of seed s trains on episode streams
  16 s .. 16 s + 15, disjoint from those of the study's seeds (0 .. 999).
- Episodes: the learning curve on the first ``--eval-episodes`` calibration episodes
  (2,000,000 + i). A tuning run never sees an evaluation episode (it has no final evaluation).
- Stage 1: the initial noise, ``--noise`` log-stiffness units (the rotation, or the couplings of
  the log-Euclidean residual, ``ROTATION_SHARE`` times that: the default's 0.18 / 0.3), at the
  default learning rate. Stage 2: ``--learning-rates`` at stage 1's chosen noise.
- Score of a setting: the IQM over its seeds of each run's mean success over ``SCORED_POINTS``
  curve evaluations (at the end and one interval before: two points halve the binomial noise of
  one). (With 3 seeds rliable's IQM trims nothing: it is their mean.)
- Choice: the highest score over both stages; a tie goes to the setting tried first (stage 1 in
  the order of ``--noise``, then stage 2 in the order of ``--learning-rates``).

Writes ``tuning.json`` (the protocol, every run's score, each setting's score and the choice),
``tuned.json`` (the choices, to be copied to ``train/tuned/<robot>.json``, or
``train/tuned/<version>/<robot>.json`` for a version other than v3) and ``tuning.md``;
re-running with the same ``--out`` skips finished runs.

Exit codes: 0 done, 2 bad input (one line on stderr), 130 / 143 stopped by Ctrl-C / SIGTERM (the
finished runs are kept; the same command continues).
"""

from __future__ import annotations

import argparse
import shlex
import sys
import time
from typing import Any

import numpy as np

from train.cli import (
    Parser,
    RunError,
    flag,
    output_folder,
    positive,
    positive_integers,
    refuse_another_version,
    run_cli,
    versioned_folder,
    write_json_atomic,
)
from train.learners import LEARNERS, TUNED_LEARNERS
from train.run_config import DEFAULTS, override
from train.study_runs import RunSpec, execute

TUNING_SEED0 = 1000
"""Tuning seeds are ``TUNING_SEED0 + i``: no study seed (0 .. 999) shares their episode streams."""
ROTATION_SHARE = DEFAULTS.ppo.noise_rotation / DEFAULTS.ppo.noise_log_stiffness
"""The rotation's (or the couplings') initial noise per unit of the log-stiffness noise."""
SCORED_POINTS = 2
"""How many curve evaluations, one interval apart and the last at the end, score a run."""


def setting_overrides(noise: float, learning_rate: float) -> dict[str, float]:
    """A tuning setting as dotted ``ppo.*`` overrides of the run config tree
    (``train.run_config``), which refuses a bad value naming its path."""
    changes = {
        "ppo.noise_log_stiffness": noise,
        "ppo.noise_rotation": round(ROTATION_SHARE * noise, 6),
        "ppo.learning_rate": learning_rate,
    }
    override(DEFAULTS, changes)
    return changes


def setting(noise: float, learning_rate: float) -> tuple[str, tuple]:
    """A tuning setting's tag and its PPO settings, as a run's spec holds them."""
    changes = setting_overrides(noise, learning_rate)
    ppo = tuple((path.removeprefix("ppo."), value) for path, value in changes.items())
    return f"n{noise:g}-lr{learning_rate:g}", ppo


def run_score(record: dict[str, Any], interval: int) -> float:
    """A run's mean success over ``SCORED_POINTS`` curve evaluations one ``interval`` apart, the
    last at the end. (The run ends at the first rollout past its budget, 151,552 steps for
    150,000, and adds a point there: the one before it is 1,552 steps earlier, not an
    interval.)"""
    steps, success = np.array(record["timesteps"]), np.array(record["success_rate"])
    chosen = [len(steps) - 1]
    for _ in range(SCORED_POINTS - 1):
        earlier = np.nonzero(steps <= steps[chosen[-1]] - interval)[0]
        chosen.append(int(earlier[-1]))
    return float(success[chosen].mean())


def setting_score(scores: list[float]) -> float:
    """The IQM over a setting's seeds (rliable's, as the study reports)."""
    from train.analysis import iqm

    return float(iqm(np.array(scores)[:, None])[0])


def choose(rows: list[dict[str, Any]]) -> dict[str, Any]:
    """The row with the highest score; the first of equal ones (rows in the order tried)."""
    return max(rows, key=lambda row: row["score"])  # max keeps the first maximum


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    parser = Parser(__doc__)
    parser.add_argument(
        "--learners", nargs="+", default=list(TUNED_LEARNERS), choices=sorted(LEARNERS)
    )
    parser.add_argument("--noise", nargs="+", type=float, default=[0.15, 0.3, 0.6, 1.2])
    parser.add_argument(
        "--learning-rates",
        nargs="+",
        type=float,
        default=[1e-4, 1e-3],
        help="stage 2's learning rates (besides the default, which stage 1 ran)",
    )
    parser.add_argument("--seeds", type=int, default=3, help="tuning seeds per setting")
    parser.add_argument("--budget", type=int, default=150_000, help="env steps per run")
    parser.add_argument("--eval-interval", type=int, default=DEFAULTS.evaluation.curve_interval)
    parser.add_argument(
        "--eval-episodes",
        type=int,
        default=DEFAULTS.evaluation.curve_episodes,
        help="calibration episodes",
    )
    parser.add_argument("--workers", type=int, default=2)
    parser.add_robot_argument()
    parser.add_study_version_argument()
    parser.add_argument("--out", default=None, help="results folder (results/tuning[-<version>])")
    args = parser.parse_args(argv)
    args.out = args.out or versioned_folder("results/tuning", args.version)
    positive_integers(args, "seeds", "budget", "eval_interval", "eval_episodes", "workers")
    for name in ("noise", "learning_rates"):
        values = getattr(args, name)
        for value in values:
            positive(name, value)
        if len(set(values)) != len(values):
            raise RunError(f"{flag(name)} must not repeat a value, got {values}")
    for learner in args.learners:
        if dict(LEARNERS[learner].ppo).get("noise_units") == "action":
            raise RunError(f"learner {learner!r} sets its noise in action units; it is not tuned")
    if args.eval_interval * SCORED_POINTS > args.budget:
        raise RunError(
            f"--budget ({args.budget}) must hold {SCORED_POINTS} curve evaluations of "
            f"--eval-interval ({args.eval_interval})"
        )
    return args


def specs_for(args: argparse.Namespace, learner: str, noise: float, lr: float) -> list[RunSpec]:
    tag, ppo = setting(noise, lr)
    return [
        RunSpec(
            learner,
            TUNING_SEED0 + i,
            args.budget,
            args.eval_interval,
            args.eval_episodes,
            final_episodes=0,
            robot=args.robot,
            ppo=ppo,
            tag=tag,
            eval_set="calibration",
            version=args.version,
        )
        for i in range(args.seeds)
    ]


def stage(args, out, settings: dict[str, list[tuple[float, float]]]) -> dict[str, list[dict]]:
    """Run every learner's settings (all in one pool); each setting's row with its scores."""
    plan = {
        learner: [(noise, lr, specs_for(args, learner, noise, lr)) for noise, lr in pairs]
        for learner, pairs in settings.items()
    }
    specs = [spec for rows in plan.values() for *_, group in rows for spec in group]

    def report_progress(spec, record):
        score = run_score(record, args.eval_interval)
        print(f"  {spec.key}: {score:.2f} ({record['wall_time_s']:.0f} s)", flush=True)

    records = execute(specs, out, args.workers, on_done=report_progress)
    rows = {}
    for learner, entries in plan.items():
        rows[learner] = []
        for noise, lr, group in entries:
            scores = [run_score(records[spec.key], args.eval_interval) for spec in group]
            rows[learner].append(
                {
                    "tag": group[0].tag,
                    "noise_log_stiffness": noise,
                    "learning_rate": lr,
                    "ppo": dict(group[0].ppo),
                    "seeds": [spec.seed for spec in group],
                    "run_scores": scores,
                    "score": setting_score(scores),
                }
            )
    return rows


def tuned_record(
    args: argparse.Namespace, choice: dict[str, dict], argv: list[str] | None = None
) -> dict[str, Any]:
    """``tuned.json``: each learner's choice as ``train/tune.py``'s command line ``argv`` chose
    it, as ``train/tuned/[<version>/]<robot>.json`` stores it (its entries are copied there for
    the study's ``--tuned`` and ``train/ppo.py`` to read)."""
    command = shlex.join(["python", "train/tune.py", *(sys.argv[1:] if argv is None else argv)])
    return {
        "robot": args.robot,
        "version": args.version,
        "learners": {
            learner: {"ppo": row["ppo"], "score": row["score"], "command": command}
            for learner, row in choice.items()
        },
    }


def markdown(rows: dict[str, list[dict]], choice: dict[str, dict], args) -> str:
    lines = [
        f"Tuning ({args.robot}, {args.version}): {args.seeds} seeds from {TUNING_SEED0}, "
        f"{args.budget} steps, score = IQM over seeds of the mean success of {SCORED_POINTS} "
        f"curve points one interval apart, the last at the end ({args.eval_episodes} "
        "calibration episodes).",
        "",
        "| learner | noise | learning rate | runs | score | chosen |",
        "|---|---|---|---|---|---|",
    ]
    for learner, entries in rows.items():
        for row in entries:
            runs = " / ".join(f"{100 * s:.0f}" for s in row["run_scores"])
            mark = "**yes**" if row["tag"] == choice[learner]["tag"] else ""
            lines.append(
                f"| {learner} | {row['noise_log_stiffness']:g} | {row['learning_rate']:g} | "
                f"{runs} | {100 * row['score']:.1f}% | {mark} |"
            )
    return "\n".join(lines) + "\n"


def run(argv: list[str] | None) -> int:
    args = parse_args(argv)
    out = output_folder(args.out)
    refuse_another_version(out, "tuning.json", args.version)
    started = time.time()
    default_lr = DEFAULTS.ppo.learning_rate
    first = stage(
        args, out, {learner: [(n, default_lr) for n in args.noise] for learner in args.learners}
    )
    best_noise = {learner: choose(rows)["noise_log_stiffness"] for learner, rows in first.items()}
    extra = [lr for lr in args.learning_rates if lr != default_lr]
    second = stage(
        args, out, {learner: [(best_noise[learner], lr) for lr in extra] for learner in first}
    )
    rows = {learner: first[learner] + second[learner] for learner in first}
    choice = {learner: choose(entries) for learner, entries in rows.items()}
    settings = vars(args) | {
        "tuning_seed0": TUNING_SEED0,
        "rotation_share": ROTATION_SHARE,
        "scored_points": SCORED_POINTS,
        "wall_time_s": time.time() - started,
    }
    write_json_atomic(out / "tuning.json", {"settings": settings, "rows": rows, "choice": choice})
    write_json_atomic(out / "tuned.json", tuned_record(args, choice, argv))
    text = markdown(rows, choice, args)
    (out / "tuning.md").write_text(text)
    print(text)
    print(f"tuning: {settings['wall_time_s'] / 60:.1f} min; written to {out}")
    return 0


def main(argv: list[str] | None = None) -> int:
    return run_cli(lambda: run(argv))


if __name__ == "__main__":
    sys.exit(main())
