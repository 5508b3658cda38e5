"""Fuzz an env version: actions drawn in the box, at its corners and zero, in every action mode,
episode after episode; counts the steps with a non-finite observation, reward or info number and
the physics blow-ups (``info["physics_unstable"]``, MuJoCo's divergence warnings).

    python scripts/fuzz.py --version v4 --steps 100000
    python scripts/fuzz.py --version v4 --robot arm --steps 100000
"""

from __future__ import annotations

import argparse
import sys
import time
from collections import Counter

import gymnasium as gym
import numpy as np

import envs  # noqa: F401  (registers the ids)
from envs.modes import MODES
from envs.robots import ROBOTS
from envs.tasks.peg_in_hole.config import VERSIONS
from train.stored import DEFAULT_ROBOT

KINDS = ("uniform", "corner", "zero")


def action(kind: str, shape: tuple[int, ...], rng: np.random.Generator) -> np.ndarray:
    if kind == "uniform":
        return rng.uniform(-1.0, 1.0, shape)
    if kind == "corner":
        return rng.choice([-1.0, 1.0], shape)
    return np.zeros(shape)


def finite(value) -> bool:
    """Whether every number in an observation, a reward or an info value is finite."""
    if isinstance(value, (bool, str)) or value is None:
        return True
    array = np.asarray(value, dtype=float)
    return bool(np.all(np.isfinite(array)))


def fuzz(version: str, robot: str, steps: int, seed: int) -> dict:
    rng = np.random.default_rng(seed)
    made = {mode: gym.make(f"PegInHole-{version}", mode=mode, robot=robot) for mode in MODES}
    counts: Counter = Counter()
    done_steps, episode = 0, 0
    while done_steps < steps:
        mode = list(MODES)[episode % len(MODES)]
        kind = KINDS[(episode // len(MODES)) % len(KINDS)]
        env = made[mode]
        obs, info = env.reset(seed=seed * 1_000_000 + episode)
        episode += 1
        while done_steps < steps:
            obs, reward, terminated, truncated, info = env.step(
                action(kind, env.action_space.shape, rng)
            )
            done_steps += 1
            numbers = [obs, reward, *(v for v in info.values() if not isinstance(v, str))]
            if not all(finite(v) for v in numbers):
                counts["non-finite"] += 1
            if info.get("physics_unstable"):
                counts["unstable"] += 1
            if terminated or truncated:
                outcome = "success" if info["is_success"] else info["failure"] or "timeout"
                counts[f"end {outcome}"] += 1
                break
    for env in made.values():
        env.close()
    return {"steps": done_steps, "episodes": episode, **counts}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--version", default="v4", choices=tuple(VERSIONS))
    parser.add_argument("--robot", default=DEFAULT_ROBOT, choices=sorted(ROBOTS))
    parser.add_argument("--steps", type=int, default=100_000)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    if args.steps < 1:
        parser.error(f"--steps must be positive, got {args.steps}")
    started = time.time()
    result = fuzz(args.version, args.robot, args.steps, args.seed)
    print(f"{args.robot} {args.version}: {result} in {time.time() - started:.0f} s")
    bad = result.get("non-finite", 0) + result.get("unstable", 0)
    return 0 if bad == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
