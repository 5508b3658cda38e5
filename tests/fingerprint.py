"""A fixed-seed rollout fingerprint of every action mode on both robots: what a refactoring must
leave unchanged (observations, rewards, terminations and the numeric infos of a few episodes).

    python -m tests.fingerprint          # rewrite tests/data/rollout_fingerprint.npz
    python -m tests.fingerprint --new    # add the cases it lacks, the stored ones kept bit for bit

Rewrite it only when a change is meant to move results, and say so in the commit.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

FINGERPRINT = Path(__file__).parent / "data" / "rollout_fingerprint.npz"
EPISODES = 2
STEPS = 25  # control steps per episode at most (1.25 s: contact and the switch included)
CONSTANT = ((800.0, 100.0, 0.0), (100.0, 1500.0, 0.0), (0.0, 0.0, 3000.0))  # N/m, SPD
CASES = {
    "floating_peg/residual": {"mode": "residual"},
    "floating_peg/residual-task": {"mode": "residual", "residual_frame": "task"},
    "floating_peg/residual-eigen": {"mode": "residual", "residual_parameterization": "eigen"},
    "floating_peg/prior": {"mode": "prior"},
    "floating_peg/scratch": {"mode": "scratch"},
    "floating_peg/diagonal": {"mode": "diagonal"},
    "floating_peg/residual-shuffled": {"mode": "residual", "stiffness_source": "shuffled"},
    "floating_peg/residual-mean": {"mode": "residual", "stiffness_source": "mean"},
    "floating_peg/residual-observes-mean": {"mode": "residual", "observed_prior": "mean"},
    "floating_peg/residual-observes-none": {"mode": "residual", "observed_prior": "none"},
    "floating_peg/residual-flattened": {"mode": "residual", "stiffness_source": "flattened"},
    "floating_peg/residual-recentred": {
        "mode": "residual",
        "stiffness_source": "recentred",
        "constant_stiffness": CONSTANT,
    },
    "floating_peg/prior-constant": {
        "mode": "prior",
        "stiffness_source": "constant",
        "constant_stiffness": CONSTANT,
    },
    "arm/residual": {"mode": "residual", "robot": "arm"},
    "arm/scratch": {"mode": "scratch", "robot": "arm"},
    "arm/diagonal": {"mode": "diagonal", "robot": "arm"},
    # v4 (friction, the default task): its contact pairs, their broad phase, the stall, the limits
    "floating_peg/v4-residual": {"mode": "residual", "task": "v4"},
    "floating_peg/v4-scratch": {"mode": "scratch", "task": "v4"},
    "arm/v4-residual": {"mode": "residual", "robot": "arm", "task": "v4"},
}


def rollout(seed: int = 7, **env_kwargs) -> dict[str, np.ndarray]:
    """``EPISODES`` episodes from ``reset(seed=seed)`` (then unseeded resets, so the episodes
    drawn ahead are used), actions from a fixed generator, as arrays of one row per step."""
    from envs.tasks.peg_in_hole import PegInHoleEnv
    from envs.tasks.peg_in_hole.config import VERSIONS

    if "task" in env_kwargs:  # a task version by name, as its registered ids give it
        env_kwargs = env_kwargs | {"task": VERSIONS[env_kwargs["task"]]}
    env = PegInHoleEnv(**env_kwargs)
    actions = np.random.default_rng(seed)
    rows: dict[str, list] = {"obs": [], "reward": [], "terminated": [], "truncated": []}
    infos: dict[str, list] = {}
    try:
        for episode in range(EPISODES):
            obs, _ = env.reset(seed=seed if episode == 0 else None)
            rows["obs"].append(obs)
            for _ in range(STEPS):
                action = actions.uniform(-1.0, 1.0, env.action_space.shape)
                obs, reward, terminated, truncated, info = env.step(action)
                rows["obs"].append(obs)
                rows["reward"].append(reward)
                rows["terminated"].append(terminated)
                rows["truncated"].append(truncated)
                for key, value in info.items():
                    if isinstance(value, (bool, int, float, np.number, np.ndarray)):
                        infos.setdefault(key, []).append(np.asarray(value, dtype=float))
                if terminated or truncated:
                    break
    finally:
        env.close()
    out = {key: np.asarray(value, dtype=float) for key, value in rows.items()}
    out.update({f"info.{key}": np.asarray(value) for key, value in infos.items()})
    return out


def fingerprints() -> dict[str, np.ndarray]:
    """Every case's rollout, keys ``case:array``."""
    return {
        f"{case}:{key}": value
        for case, kwargs in CASES.items()
        for key, value in rollout(**kwargs).items()
    }


if __name__ == "__main__":
    import sys

    FINGERPRINT.parent.mkdir(exist_ok=True)
    if sys.argv[1:] == ["--new"]:  # the stored cases as they are, the cases it lacks added
        stored = dict(np.load(FINGERPRINT))
        done = {key.split(":", 1)[0] for key in stored}
        for case in sorted(set(CASES) - done):
            stored |= {f"{case}:{key}": value for key, value in rollout(**CASES[case]).items()}
        np.savez_compressed(FINGERPRINT, **stored)
    else:
        np.savez_compressed(FINGERPRINT, **fingerprints())
    print(f"wrote {FINGERPRINT}")
