"""The study: human-prior vs from-scratch impedance learning.

Modes (residual, prior, scratch) x seeds x a fixed budget of env steps, each run evaluated at
regular intervals on the fixed evaluation episodes, with the pure model and the expert replay as
references; statistics with rliable (IQM, stratified bootstrap CIs, probability of improvement,
sample-efficiency curves, steps to 80% success).

    python train/benchmark.py --seeds 10 --budget 200000 --out results/benchmark
    python train/benchmark.py --seeds 2 --budget 4096 --eval-interval 2048 --eval-episodes 10
    python train/benchmark.py --ray-address auto        # every run becomes a Ray task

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
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from train.cli import (  # noqa: E402
    Parser,
    RunError,
    output_folder,
    positive_integers,
    run_cli,
    write_json_atomic,
)
from train.study import LEARNED_MODES, RunSpec, execute  # noqa: E402


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    parser = Parser(__doc__)
    parser.add_argument(
        "--modes",
        nargs="+",
        default=list(LEARNED_MODES),
        choices=LEARNED_MODES,
        help="learned modes to compare",
    )
    parser.add_argument("--seeds", type=int, default=10, help="seeds per mode (0 .. N-1)")
    parser.add_argument("--budget", type=int, default=200_000, help="env steps per run")
    parser.add_argument(
        "--eval-interval", type=int, default=25_000, help="env steps between evaluations"
    )
    parser.add_argument(
        "--eval-episodes", type=int, default=50, help="fixed evaluation episodes per evaluation"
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
    parser.add_argument("--reps", type=int, default=20_000, help="bootstrap repetitions")
    parser.add_argument("--out", default="results/benchmark", help="results folder")
    args = parser.parse_args(argv)
    positive_integers(args, "seeds", "budget", "eval_interval", "eval_episodes", "workers", "reps")
    if len(set(args.modes)) != len(args.modes):
        raise RunError(f"--modes must not repeat a mode, got {' '.join(args.modes)}")
    if args.eval_interval > args.budget:
        raise RunError(
            f"--eval-interval ({args.eval_interval}) must not exceed --budget ({args.budget})"
        )
    return args


def references(eval_episodes: int) -> dict[str, float]:
    from agents.evaluation import evaluation_seeds
    from train.common import reference_summaries

    pure, expert = reference_summaries(evaluation_seeds(eval_episodes))
    return {"pure model": pure.success_rate, "expert replay": expert.success_rate}


def run(argv: list[str] | None) -> int:
    args = parse_args(argv)
    out = output_folder(args.out)
    specs = [
        RunSpec(mode, seed, args.budget, args.eval_interval, args.eval_episodes)
        for mode in args.modes
        for seed in range(args.seeds)
    ]
    started = time.time()

    def report_progress(spec, record):
        print(
            f"  {spec.key}: final success {record['success_rate'][-1]:.2f} "
            f"({record['wall_time_s']:.0f} s)",
            flush=True,
        )

    address = args.ray_address
    if address == "local":
        import ray

        ray.init(num_cpus=args.workers, include_dashboard=False, log_to_driver=False)
    print(f"{len(specs)} runs ({'Ray' if address else f'{args.workers} local workers'})")
    records = execute(specs, out, args.workers, address, on_done=report_progress)

    from train.statistics import analyse, markdown_report, write_figures

    refs = references(args.eval_episodes)
    report = analyse(records, refs, tuple(args.modes), args.reps)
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
