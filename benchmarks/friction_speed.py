"""What the part's friction costs: env steps per second of ``PegInHole-v3`` and ``PegInHole-v4``
on the same episodes (the same seeds: a v4 episode is the v3 one with a friction coefficient) and
the same policy, measured side by side in one run, resets included. The two envs alternate
episode sets (``--repeats`` passes); the median of the passes' ratios is reported. Episodes end
at their outcome, which friction changes, so the steps per second are the comparison, and the
episodes' total time is printed beside them.

    python benchmarks/friction_speed.py                   # floating peg, expert replay
    python benchmarks/friction_speed.py --robot arm
    python benchmarks/friction_speed.py --policy random
    python benchmarks/friction_speed.py --every-pair      # and v4 without its pairs' broad phase
    python benchmarks/friction_speed.py --physics-timestep 0.0015625   # and v4 at a finer step
    python benchmarks/friction_speed.py --coulomb-stop    # and v4 with Coulomb's stop

``--physics-timestep`` prices a finer timestep for ``v4`` (docs/friction.md, "Why the contact
opens": what the per-step normal-force bound would cost); ``--coulomb-stop`` the physics step
with ``coulomb_pass`` (``TaskConfig.coulomb_stop``, compiled by ``coulomb_compiled``; "Coulomb's
contact").
"""

from __future__ import annotations

import argparse
import statistics
import sys

import gymnasium as gym
import numpy as np

import envs
from benchmarks.env_speed import env_episode, make_policy
from envs import pair_broadphase
from envs.robots import ROBOTS
from train.stored import DEFAULT_ROBOT

VERSIONS = ("v3", "v4")
EVERY_PAIR = "v4, every pair collided"  # --every-pair: envs.pair_broadphase off, the control
COULOMB_STOP = "v4 with Coulomb's stop"  # --coulomb-stop: TaskConfig.coulomb_stop


def at_timestep(seconds: float) -> str:
    """The row of ``v4`` at another physics timestep (``--physics-timestep``)."""
    return f"v4 at {1e3 * seconds:g} ms"


def ratio_line(text: str, first: list[float], second: list[float]) -> str:
    """``text: median (passes low-high)`` of the passes' ratios ``first / second``."""
    ratios = [a / b for a, b in zip(first, second, strict=True)]
    return f"{text}: {statistics.median(ratios):.2f} (passes {min(ratios):.2f}-{max(ratios):.2f})"


def measure(env: gym.Env, policy, seeds: range) -> tuple[int, float]:
    """Steps and seconds (reset and step, not the policy) of ``seeds``' episodes."""
    rng = np.random.default_rng(0)
    steps, seconds = 0, 0.0
    for seed in seeds:
        reset_time, step_time, n, _ = env_episode(env, policy, seed, rng, record=False)
        steps, seconds = steps + n, seconds + reset_time + step_time
    return steps, seconds


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--robot", choices=sorted(ROBOTS), default=DEFAULT_ROBOT)
    parser.add_argument("--policy", choices=("expert", "prior", "random"), default="expert")
    parser.add_argument("--episodes", type=int, default=50, help="episodes per timed pass")
    parser.add_argument("--repeats", type=int, default=5, help="alternating v3/v4 passes")
    parser.add_argument(
        "--every-pair",
        action="store_true",
        help="also v4 with every explicit pair collided at every step (no broad phase)",
    )
    parser.add_argument(
        "--physics-timestep",
        type=float,
        action="append",
        default=[],
        help="also v4 at this physics timestep (s; repeatable)",
    )
    parser.add_argument(
        "--coulomb-stop", action="store_true", help="also v4 with Coulomb's stop (coulomb_pass.py)"
    )
    args = parser.parse_args(argv)
    if args.episodes < 1 or args.repeats < 1:
        parser.error("--episodes and --repeats must be positive")
    for seconds in args.physics_timestep:
        if not seconds > 0.0:
            parser.error(f"--physics-timestep must be positive, got {seconds}")
    mode = "residual" if args.policy == "prior" else "scratch"
    made = {v: gym.make(envs.env_id(v, args.robot), mode=mode) for v in VERSIONS}
    if args.every_pair:  # the broad phase is chosen when the env is built
        pair_broadphase.ENABLED = False
        made[EVERY_PAIR] = gym.make(envs.env_id("v4", args.robot), mode=mode)
        pair_broadphase.ENABLED = True
    for seconds in args.physics_timestep:
        made[at_timestep(seconds)] = gym.make(
            envs.env_id("v4", args.robot), mode=mode, physics_timestep=seconds
        )
    if args.coulomb_stop:
        made[COULOMB_STOP] = gym.make(
            envs.env_id("v4", args.robot), mode=mode, overrides={"task.coulomb_stop": True}
        )
    policies = {v: make_policy(args.policy, env) for v, env in made.items()}
    seeds = range(10_000, 10_000 + args.episodes)
    for version, env in made.items():  # warm up: numba, the population mean, the demonstrations
        measure(env, policies[version], range(2))
    rates: dict[str, list[float]] = {v: [] for v in made}
    totals: dict[str, list[float]] = {v: [] for v in made}
    for _ in range(args.repeats):
        for version in made:
            steps, seconds = measure(made[version], policies[version], seeds)
            rates[version].append(steps / seconds)
            totals[version].append(seconds)
    print(f"{args.robot}, {args.policy} policy, {args.episodes} episodes x {args.repeats} passes\n")
    print("| version | env steps/s (median) | the episodes' time (s, median) |")
    print("|---|---|---|")
    for version in made:
        rate, total = statistics.median(rates[version]), statistics.median(totals[version])
        print(f"| `{version}` | {rate:,.0f} | {total:.2f} |")
    print()
    print(ratio_line("v4 / v3 steps per second", rates["v4"], rates["v3"]))
    if args.every_pair:
        print(ratio_line("v4 / v4 with every pair collided", rates["v4"], rates[EVERY_PAIR]))
    for seconds in args.physics_timestep:
        label = at_timestep(seconds)
        print(ratio_line(f"v4 / {label} steps per second", rates["v4"], rates[label]))
    if args.coulomb_stop:
        print(ratio_line(f"v4 / {COULOMB_STOP} steps per second", rates["v4"], rates[COULOMB_STOP]))
    for env in made.values():
        env.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
