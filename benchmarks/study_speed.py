"""The wall time of a study run: one run alone, and two at once on the 2 cores (how a study runs
them), for this checkout's code and, with ``--old``, another checkout's (a ``git worktree`` of an
older commit, with the Python that has its pinned packages), measured in the same sitting and
printed as ratios.

A run is ``train.study_runs.train_and_evaluate`` with the study's settings (``RunSpec``'s defaults
and ``train/benchmark.py``'s: 300k steps, a curve point every 25k steps on 50 episodes, 200 final
episodes), each in a fresh process (a study's pool reuses its workers, so the processes'
start-up, printed apart, is a study's once per worker). Both codes run the same
learner and seeds; the old and the new are interleaved (old alone, new alone, old pair, new pair,
then the next pass in the other order: new before old) so that both see the same machine.

    python benchmarks/study_speed.py --old /tmp/old --old-python /tmp/old/.venv/bin/python
    python benchmarks/study_speed.py --budget 20000 --eval-interval 10000   # a quick look
    python benchmarks/study_speed.py --old /tmp/old --at-once 2 --repeats 2 # pairs only
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

# What one child process runs: the code tree on sys.path first, then one study run.
CHILD = """
import json, sys
sys.path.insert(0, {root!r})
try:
    from train.study_runs import RunSpec, train_and_evaluate
except ImportError:  # a checkout from before train/study.py was named study_runs.py
    from train.study import RunSpec, train_and_evaluate
spec = RunSpec({learner!r}, {seed}, {budget}, {eval_interval}, {eval_episodes}, {final_episodes})
record = train_and_evaluate(spec, {out!r})
print(json.dumps({{"run_s": record["wall_time_s"], "success": record["final"]["success_rate"],
                  "n_envs": spec.n_envs}}))
"""


def start_run(python: str, root: Path, seed: int, args: argparse.Namespace, out: Path):
    code = CHILD.format(
        root=str(root),
        learner=args.learner,
        seed=seed,
        budget=args.budget,
        eval_interval=args.eval_interval,
        eval_episodes=args.eval_episodes,
        final_episodes=args.final_episodes,
        out=str(out),
    )
    return subprocess.Popen(
        [python, "-c", code], cwd=root, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )


def runs_at_once(python: str, root: Path, count: int, args: argparse.Namespace) -> dict:
    """``count`` runs started together (seeds 0 ..): the wall time until the last ends, and each
    run's own time (``wall_time_s``: training, curve and final evaluation, without the
    process's start-up)."""
    with tempfile.TemporaryDirectory() as out:
        start = time.perf_counter()
        children = [start_run(python, root, seed, args, Path(out)) for seed in range(count)]
        results = []
        for child in children:
            stdout, stderr = child.communicate()
            if child.returncode != 0:
                raise SystemExit(f"a run of {root} failed:\n{stderr[-3000:]}")
            results.append(json.loads(stdout.strip().splitlines()[-1]))
        wall = time.perf_counter() - start
    return {"wall_s": wall, "runs": results}


def study_learners() -> list[str]:
    """This checkout's study learners (``train.learners.LEARNERS``), read in a child process so
    that this script imports neither checkout's code itself."""
    names = subprocess.run(
        [sys.executable, "-c", "from train.learners import LEARNERS; print(*sorted(LEARNERS))"],
        cwd=ROOT,
        capture_output=True,
        text=True,
        check=True,
    ).stdout.split()
    return names


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--old", type=Path, help="another checkout to compare (a git worktree)")
    parser.add_argument("--old-python", default=sys.executable, help="the Python for --old")
    parser.add_argument(
        "--learner",
        default="residual",
        choices=study_learners(),
        help="the study's learner to run (one both checkouts have)",
    )
    parser.add_argument("--budget", type=int, default=300_000, help="env steps per run")
    parser.add_argument("--eval-interval", type=int, default=25_000)
    parser.add_argument("--eval-episodes", type=int, default=50)
    parser.add_argument("--final-episodes", type=int, default=200)
    parser.add_argument("--repeats", type=int, default=1, help="passes over (alone, pair)")
    parser.add_argument(
        "--at-once",
        type=int,
        nargs="+",
        default=[1, 2],
        choices=(1, 2),
        help="how many runs at once to time (1: alone, 2: a pair, as a study runs them)",
    )
    args = parser.parse_args(argv)
    for name in ("budget", "eval_interval", "eval_episodes", "final_episodes", "repeats"):
        if getattr(args, name) < 1:
            parser.error(f"--{name.replace('_', '-')} must be a positive integer")
    studies = ("study_runs.py", "study.py")  # the module's name, and its name before
    if args.old is not None and not any((args.old / "train" / n).is_file() for n in studies):
        parser.error(f"--old {args.old}: no train/study_runs.py there (a checkout of this?)")
    trees = {"new": (sys.executable, ROOT)}
    if args.old is not None:
        trees = {"old": (args.old_python, args.old.resolve()), **trees}

    measured: dict[tuple[str, int], list[dict]] = {}
    for repeat in range(args.repeats):
        for count in args.at_once:
            order = list(trees.items())
            for name, (python, root) in order if repeat % 2 == 0 else order[::-1]:
                result = runs_at_once(python, root, count, args)
                measured.setdefault((name, count), []).append(result)
                runs = ", ".join(
                    f"{r['run_s']:.0f} s ({100 * r['success']:.0f}%)" for r in result["runs"]
                )
                print(
                    f"{name}, {count} at once: wall {result['wall_s']:.0f} s; runs {runs}",
                    flush=True,
                )

    print(
        f"\n{args.learner}, {args.budget:,} steps, curve every {args.eval_interval:,} on "
        f"{args.eval_episodes} episodes, {args.final_episodes} final episodes "
        f"(median of {args.repeats})\n"
    )
    print(
        "| code | runs at once | wall time [s] | frames/s (all runs) | a run's own time [s] "
        "| envs per run |"
    )
    print("|---|---|---|---|---|---|")
    wall, own_time = {}, {}
    for (name, count), results in measured.items():
        wall[name, count] = statistics.median(r["wall_s"] for r in results)
        rate = count * args.budget / wall[name, count]
        own = statistics.median(run["run_s"] for r in results for run in r["runs"])
        own_time[name, count] = own
        n_envs = results[0]["runs"][0]["n_envs"]
        print(
            f"| {name} | {count} | {wall[name, count]:.0f} | {rate:,.0f} | {own:.0f} | {n_envs} |"
        )
    if "old" in trees:
        for count in args.at_once:
            own = own_time["old", count] / own_time["new", count]
            print(
                f"speed-up, {count} at once: {wall['old', count] / wall['new', count]:.2f}x "
                f"(wall time); a run's own time {own:.2f}x (a study's workers start once)"
            )
    return 0


if __name__ == "__main__":
    sys.exit(main())
