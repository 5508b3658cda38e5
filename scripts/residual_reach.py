"""How close each action space gets to the expert, without training: the expert's ``K_star(t)``
projected on the mode's actions (``stiffness_to_action``: for ``residual`` the prior's axes and
eigenvalue factors ``e^(beta a)``, no rotation), clipped to ``[-1, 1]`` by the env, and replayed on
the evaluation episodes. A ceiling on what the residual can learn without turning its axes.

    python scripts/residual_reach.py --episodes 200
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from agents.evaluation import evaluate, evaluation_seeds  # noqa: E402
from agents.policies import ExpertReplayPolicy  # noqa: E402

ACTION_SPACES = {
    "scratch (full authority: K_star exactly)": {"mode": "scratch"},
    "residual, beta 1 (default)": {"mode": "residual"},
    "residual, beta 2": {"mode": "residual", "beta": 2.0},
    "residual, beta 1, no rotation": {"mode": "residual", "residual_rotation": False},
    "diagonal (task-frame gains)": {"mode": "diagonal"},
}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--episodes", type=int, default=200)
    args = parser.parse_args(argv)
    if args.episodes < 1:
        print(f"error: --episodes must be positive, got {args.episodes}", file=sys.stderr)
        return 2
    seeds = evaluation_seeds(args.episodes)
    print(f"K_star projected on each action space, {args.episodes} evaluation episodes\n")
    print("| action space | expert's projection: success (95% CI) | outcomes |")
    print("|---|---|---|")
    for name, env_kwargs in ACTION_SPACES.items():
        summary, _ = evaluate(ExpertReplayPolicy, env_kwargs, seeds, name)
        outcomes = ", ".join(f"{k} {v}" for k, v in sorted(summary.outcomes.items()))
        print(
            f"| {name} | {100 * summary.success_rate:.0f}% ({100 * summary.success_ci_low:.0f}-"
            f"{100 * summary.success_ci_high:.0f}) | {outcomes} |",
            flush=True,
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
