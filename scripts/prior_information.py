"""What the demonstration's prior carries about its episode, and how far K_hat is from K_star.

Over demonstrations of the task's episodes (``--episodes``, drawn as the env draws them), prints
the correlation of prior features (the upper-arm co-contraction, K_hat's level before the touch,
the time K_hat drops) with the hidden episode parameters (the cable's pull, the time the peg meets
the part), and the K_hat / K_star gap with this package's metrics in the shoulder frame next to
the paper's section-4 figures.

    python scripts/prior_information.py --episodes 300
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from envs.tasks.peg_in_hole import TaskConfig, sample_episode  # noqa: E402
from human_prior.strategy import demonstrate, prior_expert_gap, prior_features  # noqa: E402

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
    args = parser.parse_args(argv)
    if args.episodes < 10:
        print("error: --episodes must be at least 10", file=sys.stderr)
        return 2
    config = TaskConfig()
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
    pooled, per_subject = prior_expert_gap(demonstrations)
    gap = pooled.as_dict()
    subjects = {s: comparison.model_error for s, comparison in per_subject.items()}
    print("| K_hat vs K_star (shoulder frame) | ours | paper (section 4) |")
    print("|---|---|---|")
    for name, paper in PAPER.items():
        value = gap[name]
        ours = f"{100 * value:.1f}%" if name == "model_error" else f"{value:.2f}"
        if name == "model_error":
            ours += " (" + ", ".join(f"{s} {100 * v:.1f}%" for s, v in subjects.items()) + ")"
        print(f"| {name} | {ours} | {paper} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
