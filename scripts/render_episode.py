"""Render one expert-replay insertion (``rgb_array``) as a PNG strip: the approach, the first
contact and the insertion, from the robot's camera.

    python scripts/render_episode.py --robot arm --out docs/figures/arm_inserting.png
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np

import envs  # noqa: F401  (registers the ids)
from envs.robots import ROBOTS


def successful_episode(env: gym.Env, first_seed: int, tries: int = 20) -> list[np.ndarray]:
    """The frames of the first successful expert replay from ``first_seed`` on."""
    unwrapped = env.unwrapped
    for seed in range(first_seed, first_seed + tries):
        env.reset(seed=seed)
        frames = [env.render()]
        while True:
            _, _, terminated, truncated, info = env.step(unwrapped.reference_action("expert"))
            frames.append(env.render())
            if terminated or truncated:
                break
        if info["is_success"]:
            return frames
    raise RuntimeError(f"no successful expert replay in seeds {first_seed}..{seed}")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robot", choices=sorted(ROBOTS), default="arm")
    parser.add_argument("--seed", type=int, default=1_000_000)
    parser.add_argument("--width", type=int, default=480)
    parser.add_argument("--height", type=int, default=360)
    parser.add_argument("--out", default="docs/figures/arm_inserting.png")
    args = parser.parse_args(argv)
    env = gym.make(
        "PegInHole-v3",
        robot=args.robot,
        mode="scratch",
        render_mode="rgb_array",
        width=args.width,
        height=args.height,
    )
    frames = successful_episode(env, args.seed)
    picks = np.linspace(0, len(frames) - 1, 3).round().astype(int)
    strip = np.concatenate([frames[i] for i in picks], axis=1)
    from PIL import Image

    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Image.fromarray(strip).save(args.out)
    print(f"{args.out}: frames {picks.tolist()} of {len(frames)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
