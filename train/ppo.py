"""Train PPO on the peg-in-hole env and compare it with the human-model prior and the expert.

    python train/ppo.py                       # residual PPO on the human prior, the default run
    python train/ppo.py --mode scratch --total-timesteps 300000 --seed 3
    python train/ppo.py --resume runs/ppo-residual-s0/checkpoints/latest.zip
    python train/ppo.py --config runs/ppo-residual-s0/config.json --out runs/repeat

The flags are a view of the run's config tree (``train.run_config``: each flag's path and default).
The run writes under ``--out``: ``config.json`` (everything needed to repeat it: the tree, the
arguments, the env's tree, package versions and the git commit), ``model.zip`` with
``model.vecnormalize.pkl`` and ``model.json``, ``checkpoints/`` (periodic, and ``interrupted.zip``
on Ctrl-C or SIGTERM), ``evaluations.json`` (periodic evaluation on the fixed evaluation
episodes), TensorBoard logs in ``tb/``, and the final ``results.{json,md,csv}``: the learned policy
against the pure model and the expert replay on the same evaluation episodes.

Exit codes: 0 done, 2 bad input (one line on stderr, nothing overwritten), 130 stopped by Ctrl-C,
143 stopped by SIGTERM (both after saving a checkpoint and evaluating what was learned).
"""

from __future__ import annotations

import argparse
import sys
import time
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

from agents.evaluation import results_table
from agents.ppo import ppo_settings
from envs.config import FLAT_PATHS
from envs.modes import EIGEN_OPTIONS
from envs.robots import ROBOTS
from envs.schedules import CONSTANT_SOURCES
from train.checkpoints import load_checkpoint
from train.cli import (
    Parser,
    RunError,
    StopRequest,
    flag,
    output_folder,
    run_cli,
    signal_exit_code,
    signal_name,
)
from train.config_file import read_config as read_run_config
from train.report import evaluate_run
from train.run import train_with_checkpoints
from train.run_config import (
    ARG_PATHS,
    CHOICES,
    DEFAULTS,
    STUDY_VERSION,
    arg_default,
    env_kwargs_of,
    env_overrides,
    from_args,
)


def option(default: Any, help_text: str) -> Any:
    """A field of :class:`Args` with its ``--help`` text (the CLI is built from the fields)."""
    return field(default=default, metadata={"help": help_text})


@dataclass
class Args:
    """A run's arguments: each field is a flag (``--total-timesteps`` ...), with its help text,
    and ``config.json`` records them all so that ``--config`` can repeat the run."""

    mode: str = option(
        arg_default("mode"),
        "action mode: residual (fine-tune the human prior), prior (full authority, pulled towards "
        "the prior), scratch (no prior) or diagonal (task-frame diagonal gains)",
    )
    robot: str = option(
        arg_default("robot"), "the robot that holds the peg: " + " or ".join(ROBOTS)
    )
    version: str = option(
        arg_default("version"), "the task version (v4: with friction, docs/friction.md)"
    )
    stiffness_source: str = option(
        arg_default("stiffness_source"),
        "the schedules the prior and the expert come from: the episode's own, another episode's "
        "(shuffled) or the population mean (mean); or, with the episode's own expert, a constant "
        "prior (constant), the own prior's time-average (flattened) or its time course on a "
        "constant's level (recentred): the information controls",
    )
    total_timesteps: int = option(
        arg_default("total_timesteps"), "environment steps to train for (all envs together)"
    )
    seed: int = option(
        arg_default("seed"),
        "seed of the training episodes, the network initialisation and PPO's sampling",
    )
    n_envs: int = option(
        arg_default("n_envs"),
        "parallel training envs (in this process; --subprocess for one process each); a rollout "
        "is n_envs x the PPO setting n_steps (16 x 128 = 2048 frames by default)",
    )
    subprocess: bool = option(False, "run each training env in its own process (SubprocVecEnv)")
    eval_episodes: int = option(
        arg_default("eval_episodes"),
        "fixed evaluation episodes for the final table (seeds 1000000 + i, never used in training)",
    )
    eval_freq: int = option(
        arg_default("eval_freq"),
        "evaluate every this many env steps during training (on min(eval_episodes, "
        f"{DEFAULTS.evaluation.curve_episodes}) episodes)",
    )
    checkpoint_freq: int = option(
        arg_default("checkpoint_freq"), "save a checkpoint every this many env steps"
    )
    out: str = option(
        "",
        "output folder (default runs/ppo-<mode>-s<seed>); an existing complete run is not "
        "overwritten unless --force",
    )
    resume: str = option(
        "",
        "continue from a checkpoint .zip (its vecnormalize .pkl beside it) up to --total-timesteps",
    )
    force: bool = option(
        False, "allow writing into an output folder that already holds a finished run"
    )
    residual_parameterization: str = option(
        arg_default("residual_parameterization"),
        "residual mode: log_euclidean (a bounded correction of log K_hat) or eigen (v2's "
        "eigenvalue factors and axis rotation)",
    )
    residual_frame: str = option(
        arg_default("residual_frame"),
        "log_euclidean residual: the correction's frame, the prior's axes or task",
    )
    residual_rotation: bool = option(
        arg_default("residual_rotation"),
        "eigen residual: may also turn the prior's principal axes (bounded rotation)",
    )
    beta: float = option(
        arg_default("beta"), "eigen residual: eigenvalue factors span [exp(-beta), exp(beta)]"
    )
    max_rotation: float = option(
        arg_default("max_rotation"),
        "eigen residual: bound (rad) of each component of the axis rotation vector",
    )
    env_set: tuple[str, ...] = option(
        arg_default("env_set"),
        "dotted overrides of the env's config tree (envs.config), PATH=VALUE each, the value "
        "read as JSON where it parses (task.stiffness_gain=2.2 mode.residual_bounds=[2.0,1.5] "
        "reward.force_weight=1); the paths the flags above set are theirs",
    )
    tuned: bool = option(
        arg_default("tuned"),
        "start from the tuned PPO setting (initial noise and learning rate, chosen by "
        "train/tune.py, train/tuned/<robot>.json) of the study's learner that trains on this "
        "run's env, where it has one; --no-tuned for the equal defaults of agents.ppo",
    )
    tuned_on: str = option(
        arg_default("tuned_on"),
        "the robot whose tuning --tuned takes (default: the run's own --robot; a robot "
        "without a stored tuning runs at the equal defaults)",
    )
    progress_bar: bool = option(True, "show a progress bar")


def build_parser() -> Parser:
    """The CLI from the :class:`Args` fields and their help texts. Flags default to "not given"
    so that only the flags on the command line override a ``--config``."""
    parser = Parser(__doc__)
    choices = CHOICES
    parser.add_argument(
        "--config",
        default=argparse.SUPPRESS,
        metavar="PATH",
        help="repeat the run recorded in a config.json (its args and PPO settings); the other "
        "flags given override it",
    )
    for item in fields(Args):
        help_text = f"{item.metadata['help']} (default: {item.default!r})".replace("%", "%%")
        if isinstance(item.default, bool):
            kind: dict[str, Any] = {"action": argparse.BooleanOptionalAction}
        elif isinstance(item.default, tuple):
            kind = {"nargs": "+", "type": str, "action": "extend"}  # repeats add up
        else:
            kind = {"type": type(item.default)}
        if item.name in choices:  # listed in --help; checked by validate, naming the flag
            kind["metavar"] = "{" + ",".join(choices[item.name]) + "}"
        parser.add_argument(flag(item.name), default=argparse.SUPPRESS, help=help_text, **kind)
    return parser


def read_config(path: Path) -> tuple[dict[str, Any], dict[str, Any]]:
    """The flags and PPO settings a run's ``config.json`` records (``train.run_config``)."""
    return read_run_config(path, {item.name: item.default for item in fields(Args)})


def parse_args(argv: list[str] | None = None) -> tuple[Args, dict[str, Any]]:
    """The run's :class:`Args` and PPO settings: the defaults, overridden by ``--config``'s,
    overridden by the flags given."""
    given = vars(build_parser().parse_args(argv))
    config = given.pop("config", None)
    values, ppo = ({}, {}) if config is None else read_config(Path(config))
    merged = values | given
    if "env_set" in merged:  # JSON's and argparse's lists as the field's tuple
        merged["env_set"] = tuple(merged["env_set"])
    args = Args(**merged)
    return args, ppo_settings(**(tuned_overrides(args) | ppo))  # a config's settings win


def tuning_robot(args: Args) -> str:
    """The robot whose tuning the run takes: ``--tuned-on``, or the run's own robot."""
    return args.tuned_on or args.robot


def tuning_version(args: Args) -> str:
    """The task version whose tuning the run takes: its own where the tuning robot has one
    stored there, else the study's first (``STUDY_VERSION``; ``settings_origin`` says so)."""
    from train.tuned_choices import TUNED_BY_VERSION

    own = TUNED_BY_VERSION.get(args.version, {})
    return args.version if tuning_robot(args) in own else STUDY_VERSION


def tuned_learner(args: Args) -> str | None:
    """The learner tuned on the run's tuning robot and version with the run's action space
    (``train.tuned_choices.tuned_learner_of``), whose PPO setting the run starts from; ``None`` with
    ``--no-tuned``, for an action space that no learner tuned there has, for a robot without a
    stored tuning, or for a bad ``--env-set`` (``validate`` says why)."""
    from train.tuned_choices import tuned_learner_of

    if not args.tuned:
        return None
    try:
        return tuned_learner_of(env_kwargs_of(args), tuning_robot(args), tuning_version(args))
    except (ValueError, RunError):
        return None


def tuned_overrides(args: Args) -> dict[str, Any]:
    """The PPO settings of the run's tuned learner (none without one)."""
    from train.tuned_choices import tuned_settings

    learner = tuned_learner(args)
    if learner is None:
        return {}
    return dict(tuned_settings(learner, tuning_robot(args), tuning_version(args)))


def settings_origin(args: Args) -> str:
    """Where the run's PPO settings start (a ``--config``'s ``ppo`` section goes over them)."""
    from train.stored import ROOT, stored_path
    from train.tuned_choices import TUNED_BY_VERSION, TUNED_DIR

    robot, version = tuning_robot(args), tuning_version(args)
    learner = tuned_learner(args)
    if learner is not None:
        file = stored_path(TUNED_DIR, robot, version).relative_to(ROOT)
        on = "" if version == args.version else f"; tuned on {version}, this run is {args.version}"
        return f"tuned for {learner} on {robot} ({file}{on})"
    if not args.tuned:
        why = "--no-tuned"
    elif robot not in TUNED_BY_VERSION[version]:
        why = (
            f"{robot} has no stored tuning: train/tune.py --robot {robot} --version "
            f"{args.version}, or --tuned-on"
        )
    else:
        why = f"no learner tuned on {robot} has this action space"
    return f"the equal defaults of agents.ppo ({why})"


def validate(args: Args) -> None:
    """What a run's flags must be: the tree's checks of every value (``train.run_config``), said
    with the flags' names, after the checks of how the flags go together."""
    for name, choices in CHOICES.items():  # first: the choices listed as the CLI lists them
        value = getattr(args, name)
        if value not in choices and not (name == "tuned_on" and value == ""):
            raise RunError(f"{flag(name)} must be one of {', '.join(choices)}, got {value!r}")
    defaults = Args()
    if args.mode == "residual" and args.residual_parameterization == "eigen":
        if args.residual_frame != defaults.residual_frame:
            raise RunError("--residual-frame is the log_euclidean residual's option, not eigen's")
    elif args.mode == "residual":
        for name, default in EIGEN_OPTIONS.items():
            if getattr(args, name) != default:
                raise RunError(
                    f"{flag(name)} is the eigen residual's option: it needs "
                    "--residual-parameterization eigen"
                )
    flagged = {FLAT_PATHS[item.name]: item.name for item in fields(Args) if item.name in FLAT_PATHS}
    overrides = env_overrides(args.env_set)
    for path in overrides:
        if path in flagged:
            raise RunError(f"--env-set {path}: set it with {flag(flagged[path])}")
    if args.stiffness_source in CONSTANT_SOURCES and "prior.constant_stiffness" not in overrides:
        raise RunError(
            f"--stiffness-source {args.stiffness_source} needs its stiffness: --env-set "
            "'prior.constant_stiffness=[[kxx, kxy, kxz], [kxy, kyy, kyz], [kxz, kyz, kzz]]' (N/m)"
        )
    try:  # every value, the env it makes and the seeds, before any work
        from_args(args)
    except ValueError as error:
        raise RunError(flag_named(str(error))) from None


def flag_named(message: str) -> str:
    """A tree's error as the CLI says it: a flag's path as the flag (``budget.total_timesteps``:
    ``--total-timesteps``), the env section's errors as ``--env-set``'s."""
    for name, path in ARG_PATHS.items():
        if message.startswith(f"{path} "):
            return flag(name) + message[len(path) :]
    return message.replace("env: ", "--env-set: ", 1) if message.startswith("env: ") else message


def default_out(args: Args) -> str:
    """``runs/ppo-<mode>[-<robot>][-<stiffness source>]-s<seed>``: the defaults left out."""
    parts, defaults = [args.mode], DEFAULTS.env
    parts += [args.robot] if args.robot != defaults.robot else []
    parts += [args.version] if args.version != defaults.version else []
    parts += [args.stiffness_source] if args.stiffness_source != defaults.stiffness_source else []
    return f"runs/ppo-{'-'.join(parts)}-s{args.seed}"


def run(argv: list[str] | None) -> int:
    """Train, evaluate, print the table; 128 + the signal's number when Ctrl-C or SIGTERM stopped
    training (after saving a checkpoint and evaluating what was learned)."""
    args, ppo = parse_args(argv)
    validate(args)
    resume = load_checkpoint(args.resume, args.mode) if args.resume else None
    out = Path(args.out or default_out(args))
    if (out / "results.json").exists() and not (args.force or args.resume):
        raise RunError(f"{out} already holds a finished run; use --out, --force or --resume")
    output_folder(str(out))
    print(f"PPO settings: {settings_origin(args)}", flush=True)
    started = time.time()
    model, venv, stopped_by = train_with_checkpoints(args, out, resume, ppo)
    # A SIGTERM during the final evaluation (a few seconds) waits for it: the results are written,
    # then the run exits as stopped, instead of dying with its checkpoint but no results.
    try:
        with StopRequest() as late:
            summaries = evaluate_run(model, venv, args, out, stopped_by, time.time() - started)
    finally:
        venv.close()  # --subprocess: the workers end here (they ignore the stop signals)
    if stopped_by is None and late.requested:
        stopped_by = late.signum
    print()
    print(results_table(summaries))
    note = "" if stopped_by is None else f"  (stopped by {signal_name(stopped_by)})"
    print(f"\nresults: {out / 'results.md'}{note}", flush=True)
    return 0 if stopped_by is None else signal_exit_code(stopped_by)


def main(argv: list[str] | None = None) -> int:
    return run_cli(lambda: run(argv))


if __name__ == "__main__":
    sys.exit(main())
