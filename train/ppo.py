"""Train PPO on the peg-in-hole env and compare it with the human-model prior and the expert.

    python train/ppo.py                       # residual PPO on the human prior, the default run
    python train/ppo.py --mode scratch --total-timesteps 300000 --seed 3
    python train/ppo.py --resume runs/ppo-residual-s0/checkpoints/latest.zip

The run writes under ``--out``: ``config.json``, ``model.zip`` with ``model.vecnormalize.pkl`` and
``model.json``, ``checkpoints/`` (periodic and on Ctrl-C), ``evaluations.json`` (periodic
evaluation on the fixed evaluation episodes), TensorBoard logs in ``tb/``, and the final
``results.{json,md,csv}``: the learned policy against the pure model and the expert replay on the
same evaluation episodes.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import time
from dataclasses import dataclass
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from train.common import (  # noqa: E402
    RunError,
    evaluate_run,
    load_checkpoint,
    train_with_checkpoints,
)


@dataclass
class Args:
    mode: str = "residual"
    """action mode: residual (fine-tune the human prior), prior (full authority, pulled towards
    the prior), scratch (no prior) or diagonal (task-frame diagonal gains)"""
    total_timesteps: int = 300_000
    """environment steps to train for (all envs together)"""
    seed: int = 0
    """seed of the training episodes, the network initialisation and PPO's sampling"""
    n_envs: int = 4
    """parallel training envs (in this process; --subprocess for one process each)"""
    subprocess: bool = False
    """run each training env in its own process (SubprocVecEnv)"""
    eval_episodes: int = 100
    """fixed evaluation episodes for the final table (seeds 1000000 + i, never used in training)"""
    eval_freq: int = 25_000
    """evaluate every this many env steps during training (on min(eval_episodes, 50) episodes)"""
    checkpoint_freq: int = 50_000
    """save a checkpoint every this many env steps"""
    out: str = ""
    """output folder (default runs/ppo-<mode>-s<seed>); an existing complete run is not
    overwritten unless --force"""
    resume: str = ""
    """continue from a checkpoint .zip (its vecnormalize .pkl beside it) up to --total-timesteps"""
    force: bool = False
    """allow writing into an output folder that already holds a finished run"""
    residual_rotation: bool = True
    """residual mode may also turn the prior's principal axes (bounded rotation)"""
    beta: float = 1.0
    """residual mode: eigenvalue factors span [exp(-beta), exp(beta)]"""
    max_rotation: float = 0.6
    """residual mode: bound (rad) of each component of the axis rotation vector"""
    progress_bar: bool = True
    """show a progress bar"""


def parse_args(argv: list[str] | None = None) -> Args:
    """Build the CLI from the Args dataclass: each field's docstring is its --help."""
    source = Path(__file__).read_text()
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    for item in dataclasses.fields(Args):
        marker = f"    {item.name}: "
        start = source.index(marker)
        doc = source[source.index('"""', start) + 3 :]
        doc = " ".join(doc[: doc.index('"""')].split())
        flag = "--" + item.name.replace("_", "-")
        if item.type == "bool":
            parser.add_argument(
                flag, action=argparse.BooleanOptionalAction, default=item.default, help=doc
            )
        else:
            kind = {"int": int, "str": str, "float": float}[item.type]
            parser.add_argument(
                flag, type=kind, default=item.default, help=f"{doc} (default: {item.default!r})"
            )
    return Args(**vars(parser.parse_args(argv)))


def validate(args: Args) -> None:
    from envs.stiffness import MODES

    if args.mode not in MODES:
        raise RunError(f"--mode must be one of {', '.join(MODES)}, got {args.mode!r}")
    from agents.evaluation import EVAL_SEED_OFFSET

    for name in ("total_timesteps", "n_envs", "eval_episodes", "eval_freq", "checkpoint_freq"):
        value = getattr(args, name)
        if value < 1:
            raise RunError(f"--{name.replace('_', '-')} must be a positive integer, got {value}")
    for name in ("beta", "max_rotation"):
        value = getattr(args, name)
        if not value > 0:
            raise RunError(f"--{name.replace('_', '-')} must be positive, got {value}")
    if not 0 <= args.seed < EVAL_SEED_OFFSET - args.n_envs:
        raise RunError(
            f"--seed must lie in [0, {EVAL_SEED_OFFSET - args.n_envs}) so that training episodes "
            f"never reuse the evaluation seeds ({EVAL_SEED_OFFSET} and up), got {args.seed}"
        )


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    try:
        validate(args)
        resume = load_checkpoint(args.resume, args.mode) if args.resume else None
        out = Path(args.out or f"runs/ppo-{args.mode}-s{args.seed}")
        if (out / "results.json").exists() and not (args.force or args.resume):
            raise RunError(f"{out} already holds a finished run; use --out, --force or --resume")
        started = time.time()
        model, venv, interrupted = train_with_checkpoints(args, out, resume)
        summaries = evaluate_run(model, venv, args, out, interrupted, time.time() - started)
    except RunError as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    from agents.evaluation import results_table

    print()
    print(results_table(summaries))
    print(f"\nresults: {out / 'results.md'}" + ("  (interrupted run)" if interrupted else ""))
    return 130 if interrupted else 0


if __name__ == "__main__":
    sys.exit(main())
