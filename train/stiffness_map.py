"""Publish the stiffness map: constant stiffnesses and the reference policies (pure model K_hat,
expert replay K_star, a stiff default) on the same evaluation episodes.

    python train/stiffness_map.py --episodes 200 --workers 2 --out results/stiffness_map
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from agents.evaluation import results_table, write_results  # noqa: E402
from agents.stiffness_map import stiffness_map  # noqa: E402
from train.cli import Parser, output_folder, positive_integers, run_cli  # noqa: E402


def run(argv: list[str] | None) -> int:
    parser = Parser(__doc__)
    parser.add_argument("--episodes", type=int, default=200, help="evaluation episodes per entry")
    parser.add_argument("--workers", type=int, default=2, help="processes")
    parser.add_argument("--out", default="results/stiffness_map", help="output folder")
    args = parser.parse_args(argv)
    positive_integers(args, "episodes", "workers")
    out = output_folder(args.out)
    started = time.time()
    summaries = stiffness_map(args.episodes, args.workers)
    write_results(
        summaries,
        out,
        stem="stiffness_map",
        extra={"episodes": args.episodes, "wall_time_s": time.time() - started},
    )
    print(results_table(summaries))
    print(f"\n{args.episodes} episodes each, {time.time() - started:.0f} s; written to {out}")
    return 0


def main(argv: list[str] | None = None) -> int:
    return run_cli(lambda: run(argv))


if __name__ == "__main__":
    sys.exit(main())
