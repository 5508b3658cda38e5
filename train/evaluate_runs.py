"""Evaluate saved models and the non-learned policies on the same evaluation episodes; write the
results table and figures (stiffness ellipses, force and depth traces, learning curves).

    python train/evaluate_runs.py runs/ppo-residual-s0 --episodes 100 --out results/eval
    python train/evaluate_runs.py                       # the non-learned policies only
"""

from __future__ import annotations

import sys
from pathlib import Path

from stable_baselines3.common.vec_env import DummyVecEnv

import envs
from agents.evaluation import (
    evaluate,
    evaluation_seeds,
    results_table,
    run_episode,
    write_results,
)
from agents.plots import plot_ellipses, plot_learning_curves, plot_traces
from agents.policies import ExpertReplayPolicy, LearnedPolicy, PureModelPolicy
from envs.tasks.peg_in_hole.config import DEFAULT_VERSION, VERSIONS, version_overrides
from train.callbacks import LearningCurve
from train.checkpoints import attach_normalizer, load_checkpoint
from train.cli import Parser, RunError, output_folder, run_cli
from train.report import reference_summaries
from train.run import env_choice
from train.run_config import DEFAULTS


def load_run(path_text: str):
    """A run folder (its model.zip) or a checkpoint .zip -> (name, env kwargs, policy factory,
    learning curve). ``RunError`` for anything missing or corrupt, before anything is written."""
    path = Path(path_text)
    model_path = path / "model.zip" if path.is_dir() else path
    loaded = load_checkpoint(str(model_path))
    meta = loaded["meta"]
    try:
        dummy = DummyVecEnv([lambda: envs.make(**meta["env_kwargs"])])
    except (TypeError, ValueError) as error:
        raise RunError(
            f"checkpoint {loaded['path']}: the env refuses its env_kwargs: {error}"
        ) from error
    normalizer = attach_normalizer(loaded, dummy)
    normalizer.training = False
    model = loaded["model"]
    curve = LearningCurve.read((path if path.is_dir() else path.parent.parent) / "evaluations.json")
    name = f"PPO {meta['mode']} ({path.name})"
    return name, meta["env_kwargs"], (lambda env: LearnedPolicy(model, normalizer)), curve


def parse_args(argv: list[str] | None):
    parser = Parser(__doc__)
    parser.add_argument("runs", nargs="*", help="run folders or checkpoint .zip files")
    parser.add_argument(
        "--episodes",
        type=int,
        default=DEFAULTS.evaluation.eval_episodes,
        help="evaluation episodes (a run's results table's number by default)",
    )
    parser.add_argument("--out", default="results/eval", help="output folder")
    parser.add_argument(
        "--version",
        default=DEFAULT_VERSION,
        choices=tuple(VERSIONS),
        help="the task version of the reference rows when no run is given (a run's own otherwise)",
    )
    parser.add_argument(
        "--figure-seed",
        type=int,
        default=0,
        help="index of the evaluation episode drawn in the figures",
    )
    args = parser.parse_args(argv)
    if args.episodes < 1:
        raise RunError(f"--episodes must be positive, got {args.episodes}")
    if args.figure_seed < 0:
        raise RunError(f"--figure-seed must be a non-negative index, got {args.figure_seed}")
    return args


def learning_curve_note(run_paths: list[str], curves: dict[str, LearningCurve]) -> str:
    """What became of ``learning_curve.png``, and why when it was not drawn or lacks a run."""
    if not run_paths:
        return "learning_curve.png not drawn: no run given (the table has the references only)"
    missing = len(run_paths) - len(curves)
    why = (
        "no evaluations.json, or an empty one: a run shorter than its --eval-freq has no point "
        "on its curve; its final evaluation is the table above"
    )
    if not curves:
        return f"learning_curve.png not drawn: no run has a learning curve ({why})"
    if missing:
        return f"learning_curve.png drawn without {missing} of {len(run_paths)} runs ({why})"
    return "learning_curve.png drawn"


def run(argv: list[str] | None) -> int:
    args = parse_args(argv)
    runs = [load_run(run) for run in args.runs]
    out = output_folder(args.out)

    seeds = evaluation_seeds(args.episodes)
    choices = [env_choice(kwargs) for _, kwargs, _, _ in runs]
    if any(choice != choices[0] for choice in choices):
        raise RunError(f"the runs differ in robot or stiffness source ({choices}): evaluate apart")
    overrides = version_overrides(args.version)  # no run: the version asked for
    env = choices[0] if choices else ({"overrides": overrides} if overrides else {})
    summaries = [evaluate(factory, kwargs, seeds, name)[0] for name, kwargs, factory, _ in runs]
    summaries += reference_summaries(seeds, env)
    write_results(summaries, out)

    # Figures on one evaluation episode: the same episode for every policy.
    seed = evaluation_seeds(args.figure_seed + 1)[-1]
    policies = {
        "prior": (PureModelPolicy, {"mode": "residual"} | env),
        "expert": (ExpertReplayPolicy, {"mode": "scratch"} | env),
    }
    if runs:
        name, kwargs, factory, _ = runs[0]
        policies["learned"] = (factory, kwargs)
    records = {}
    for label, (factory, kwargs) in policies.items():
        env = envs.make(**kwargs)
        records[label] = run_episode(env, factory(env), seed, keep_traces=True)
        dt, task = env.unwrapped.dt, env.unwrapped.task_config
        env.close()
    plot_ellipses(
        {label: r.stiffness for label, r in records.items()}, dt, out / "stiffness_ellipses.png"
    )
    plot_traces(
        {label: {"force": r.force, "depth": r.depth} for label, r in records.items()},
        dt,
        task.force_limit,
        task.success_depth,
        out / "force_depth.png",
    )
    curves = {name: curve for name, _, _, curve in runs if curve}
    if curves:
        references = {s.policy: s.success_rate for s in summaries[-2:]}
        columns = {name: curve.to_json() for name, curve in curves.items()}
        plot_learning_curves(columns, references, out / "learning_curve.png")
    print(results_table(summaries))
    print(f"\n{learning_curve_note(args.runs, curves)}")
    print(f"\nwritten to {out}")
    return 0


def main(argv: list[str] | None = None) -> int:
    return run_cli(lambda: run(argv))


if __name__ == "__main__":
    sys.exit(main())
