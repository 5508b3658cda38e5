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
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from train.study import LEARNED_MODES, RunSpec, execute  # noqa: E402


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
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
    for name in ("seeds", "budget", "eval_interval", "eval_episodes", "workers", "reps"):
        if getattr(args, name) < 1:
            parser.error(f"--{name.replace('_', '-')} must be a positive integer")
    if args.eval_interval > args.budget:
        parser.error("--eval-interval must not exceed --budget")
    return args


def references(eval_episodes: int) -> dict[str, float]:
    from agents.evaluation import evaluation_seeds
    from train.common import reference_summaries

    pure, expert = reference_summaries(evaluation_seeds(eval_episodes))
    return {"pure model": pure.success_rate, "expert replay": expert.success_rate}


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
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
    (out / "study.json").write_text(
        json.dumps({"settings": settings, "statistics": report, "runs": records}, indent=2)
    )
    text = markdown_report(report, settings)
    (out / "report.md").write_text(text)
    write_figures(report, out)
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
