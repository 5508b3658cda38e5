"""Evaluate saved models and the non-learned policies on the same evaluation episodes; write the
results table and figures (stiffness ellipses, force and depth traces, learning curves).

    python train/evaluate.py runs/ppo-residual-s0 --episodes 100 --out results/eval
    python train/evaluate.py                       # the non-learned policies only
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from agents.evaluation import (  # noqa: E402
    evaluate,
    evaluation_seeds,
    results_table,
    run_episode,
    write_results,
)
from agents.plots import plot_ellipses, plot_learning_curves, plot_traces  # noqa: E402
from agents.policies import ExpertReplayPolicy, LearnedPolicy, PureModelPolicy  # noqa: E402
from train.common import RunError, load_checkpoint, reference_summaries  # noqa: E402


def load_run(path_text: str):
    """A run folder (its model.zip) or a checkpoint .zip -> (name, mode, env kwargs, policy
    factory, learning curve)."""
    path = Path(path_text)
    model_path = path / "model.zip" if path.is_dir() else path
    meta_file = model_path.with_suffix(".json")
    if not meta_file.is_file():
        raise RunError(f"checkpoint file not found: {meta_file}")
    mode = json.loads(meta_file.read_text()).get("mode")
    loaded = load_checkpoint(str(model_path), mode)
    meta = loaded["meta"]
    import gymnasium as gym
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    import envs  # noqa: F401

    dummy = DummyVecEnv([lambda: gym.make("PegInHole-v0", **meta["env_kwargs"])])
    normalizer = VecNormalize.load(str(model_path.with_suffix(".vecnormalize.pkl")), dummy)
    if list(normalizer.observation_space.shape) != meta["observation_shape"]:
        raise RunError(f"{model_path}: observation space differs from the env's")
    normalizer.training = False
    model = loaded["model"]
    curve_file = (path if path.is_dir() else path.parent.parent) / "evaluations.json"
    curve = json.loads(curve_file.read_text()) if curve_file.is_file() else []
    name = f"PPO {mode} ({path.name})"
    return name, meta["env_kwargs"], (lambda env: LearnedPolicy(model, normalizer)), curve


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("runs", nargs="*", help="run folders or checkpoint .zip files")
    parser.add_argument("--episodes", type=int, default=100, help="evaluation episodes")
    parser.add_argument("--out", default="results/eval", help="output folder")
    parser.add_argument(
        "--figure-seed",
        type=int,
        default=0,
        help="index of the evaluation episode drawn in the figures",
    )
    args = parser.parse_args(argv)
    try:
        if args.episodes < 1:
            raise RunError(f"--episodes must be positive, got {args.episodes}")
        runs = [load_run(run) for run in args.runs]
    except RunError as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    out = Path(args.out)
    seeds = evaluation_seeds(args.episodes)
    summaries = [evaluate(factory, kwargs, seeds, name)[0] for name, kwargs, factory, _ in runs]
    summaries += reference_summaries(seeds)
    write_results(summaries, out)

    # Figures on one evaluation episode: the same episode for every policy.
    import gymnasium as gym

    seed = evaluation_seeds(args.figure_seed + 1)[-1]
    policies = {
        "prior": (PureModelPolicy, {"mode": "residual"}),
        "expert": (ExpertReplayPolicy, {"mode": "scratch"}),
    }
    if runs:
        name, kwargs, factory, _ = runs[0]
        policies["learned"] = (factory, kwargs)
    records = {}
    for label, (factory, kwargs) in policies.items():
        env = gym.make("PegInHole-v0", **kwargs)
        records[label] = run_episode(env, factory(env), seed, keep_traces=True)
        dt, task = env.unwrapped.dt, env.unwrapped.task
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
        plot_learning_curves(curves, references, out / "learning_curve.png")
    print(results_table(summaries))
    print(f"\nwritten to {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
