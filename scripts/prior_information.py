"""What the demonstration's prior carries about its episode, and how far K_hat is from K_star.

Over demonstrations of the task's episodes (``--episodes``, drawn as the env draws them), prints
the correlation of prior features (the upper-arm co-contraction, K_hat's level before the touch,
the time K_hat drops) with the hidden episode parameters (the cable's pull, the time the peg meets
the part), and the K_hat / K_star gap with this package's metrics in the shoulder frame next to
the paper's section-4 figures: over whole demonstrations, and over the control steps an expert
replay actually runs (``--replayed-episodes`` evaluation episodes on ``--robot``: an episode ends at
its insertion or failure, so the press after it, where the model misses the most, is cut short).

    python scripts/prior_information.py --episodes 300 --replayed-episodes 200
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import replace

import gymnasium as gym
import numpy as np

import envs  # noqa: F401  (registers the ids)
from agents.evaluation import evaluation_seeds
from envs.robots import ROBOTS
from envs.tasks.peg_in_hole import TaskConfig, sample_episode
from human_prior.strategy import (
    compare_by_subject,
    demonstrate,
    demonstrate_many,
    prior_expert_gap,
    prior_features,
)
from train.stored import DEFAULT_ROBOT

PAPER = {
    "model_error": "20.7% (13.3-30.8)",
    "angle_error_xy": "0.42 rad (0.29-0.64)",
    "angle_error_xz": "0.66 rad (0.63-0.72)",
    "area_error_xy": "0.48 (0.41-0.56)",
    "area_error_xz": "0.51 (0.30-0.64)",
}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--episodes", type=int, default=300)
    parser.add_argument("--replayed-episodes", type=int, default=200)
    parser.add_argument("--robot", default=DEFAULT_ROBOT, choices=sorted(ROBOTS))
    args = parser.parse_args(argv)
    if args.episodes < 10 or args.replayed_episodes < 1:
        print("error: --episodes must be >= 10, --replayed-episodes >= 1", file=sys.stderr)
        return 2
    config = TaskConfig().with_robot_gain(ROBOTS["floating_peg"].stiffness_gain, "floating_peg")
    rng = np.random.default_rng(7)
    demonstrations, heights = [], []
    for _ in range(args.episodes):
        episode = sample_episode(rng, config, 0.05, 50)
        demo = demonstrate(episode.strategy.conditions, episode.strategy.operator)  # 100 Hz
        demonstrations.append(demo)
        heights.append(episode.part_height)
    f = prior_features(demonstrations)
    load, activation, log_major, subject = f["load"], f["activation"], f["log_major"], f["subject"]
    touch, drop, height = f["touch"], f["drop"], np.array(heights)

    def corr(a, b):
        return np.corrcoef(a, b)[0, 1]

    within = [corr(load[subject == s], log_major[subject == s]) for s in range(4)]
    print(f"{args.episodes} demonstrations of the task's episodes\n")
    print("| prior feature | hidden episode parameter | correlation |")
    print("|---|---|---|")
    print(f"| co-contraction 0.1 s before the touch | cable pull | {corr(load, activation):.2f} |")
    print(
        f"| K_hat's major eigenvalue (log) 0.1 s before the touch | cable pull | "
        f"{corr(load, log_major):.2f} pooled, {min(within):.2f}-{max(within):.2f} "
        "within a subject |"
    )
    print(
        f"| time of K_hat's steepest drop | time the peg meets the part | {corr(touch, drop):.2f} |"
    )
    print(f"| time of K_hat's steepest drop | part height | {corr(height, drop):.2f} |")
    print(f"\nmean lag of the drop after the touch: {1000 * np.mean(drop - touch):.0f} ms\n")
    whole = prior_expert_gap(demonstrations)
    print("E_K's parts over whole demonstrations: " + decomposition(demonstrations) + "\n")
    replayed = replayed_gap(args.robot, args.replayed_episodes)
    print(
        f"| K_hat vs K_star (shoulder frame) | whole demonstrations ({args.episodes}) | control "
        f"steps of expert replays ({args.replayed_episodes}, {args.robot}) | paper (section 4) |"
    )
    print("|---|---|---|---|")
    for name, paper in PAPER.items():
        cells = [gap_cell(name, pooled, per_subject) for pooled, per_subject in (whole, replayed)]
        print(f"| {name} | {cells[0]} | {cells[1]} | {paper} |")
    return 0


def decomposition(demonstrations: list) -> str:
    """E_K with only one of K_star's two departures from the model: the selective stiffening
    (no personal deviation) and the personal deviation (no selective part)."""
    operators = [d.operator for d in demonstrations]
    conditions = [d.conditions for d in demonstrations]
    no_deviation = [
        replace(o, deviation_log_scale=np.zeros(3), deviation_rotation=np.zeros(3))
        for o in operators
    ]
    no_selective = [replace(o, load_deflection=1e9, push_deflection=1e9) for o in operators]
    parts = {
        "selective stiffening alone": no_deviation,
        "personal deviation alone": no_selective,
        "both": operators,
    }
    return ", ".join(
        f"{name} {100 * prior_expert_gap(demonstrate_many(conditions, ops))[0].model_error:.1f}%"
        for name, ops in parts.items()
    )


def gap_cell(name: str, pooled, per_subject: dict) -> str:
    value = pooled.as_dict()[name]
    if name != "model_error":
        return f"{value:.2f}"
    subjects = ", ".join(f"{s} {100 * c.model_error:.1f}%" for s, c in per_subject.items())
    return f"{100 * value:.1f}% ({subjects})"


def replayed_gap(robot: str, n_episodes: int):
    """``compare_stiffness`` of K_hat and K_star (human units, shoulder frame) over the control
    steps the expert replay runs on the first ``n_episodes`` evaluation episodes: pooled and per
    subject."""
    env = gym.make("PegInHole-v3", mode="scratch", robot=robot).unwrapped
    gain = env.task_config.stiffness_gain
    samples = []
    for seed in evaluation_seeds(n_episodes):
        env.reset(seed=seed)
        episode, priors, experts, done = env.episode, [], [], False
        while not done:
            priors.append(env.prior_stiffness / gain)
            experts.append(env.own_expert_stiffness / gain)
            *_, terminated, truncated, _ = env.step(env.reference_action("expert"))
            done = terminated or truncated
        to_shoulder = episode.strategy.demonstration.to_shoulder_frame
        samples.append(
            (episode.subject, to_shoulder(np.array(priors)), to_shoulder(np.array(experts)))
        )
    return compare_by_subject(samples)


if __name__ == "__main__":
    sys.exit(main())
