"""Environment steps per second against the raw MuJoCo rate of the same model and the same number
of substeps, measured side by side in one run.

Raw rate: ``mj_step(model, data, nstep=frame_skip)`` with the control held fixed, over the same
episodes' resets (not timed). Two fixed controls are reported: the pure model's stiffness at the
final reference (the peg is pushed into the hole: the contact-rich physics the env mostly runs)
and the start position (free space, no contacts: the cheapest physics).

    python benchmarks/env_speed.py
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import gymnasium as gym
import mujoco
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import envs  # noqa: E402,F401


def env_rate(env: gym.Env, steps: int) -> float:
    action = np.zeros(env.action_space.shape, dtype=np.float32)
    done, seed = 0, 0
    start = time.perf_counter()
    while done < steps:
        env.reset(seed=seed)
        seed += 1
        while done < steps:
            *_, terminated, truncated, _ = env.step(action)
            done += 1
            if terminated or truncated:
                break
    return done / (time.perf_counter() - start)


def raw_rate(env: gym.Env, steps: int, contact: bool) -> float:
    unwrapped = env.unwrapped
    model, data = unwrapped.model, unwrapped.data
    done, seed, elapsed = 0, 0, 0.0
    while done < steps:
        env.reset(seed=seed)
        seed += 1
        k = unwrapped.n_steps if contact else 0
        episode = unwrapped.episode
        unwrapped._apply_impedance(episode.prior_eigenvalues[k], episode.prior_axes[k], k)
        start = time.perf_counter()
        for _ in range(unwrapped.n_steps):
            mujoco.mj_step(model, data, nstep=unwrapped.frame_skip)
        elapsed += time.perf_counter() - start
        done += unwrapped.n_steps
    return done / elapsed


def vector_rate(n_envs: int, steps: int) -> float:
    vec = gym.make_vec("envs:PegInHole-v0", num_envs=n_envs, vectorization_mode="async")
    vec.reset(seed=0)
    action = np.zeros(vec.action_space.shape, dtype=np.float32)
    start = time.perf_counter()
    for _ in range(steps // n_envs):
        vec.step(action)
    rate = (steps // n_envs) * n_envs / (time.perf_counter() - start)
    vec.close()
    return rate


def main(steps: int = 10_000) -> None:
    env = gym.make("PegInHole-v0")
    frame_skip = env.unwrapped.frame_skip
    env_rate(env, 500)  # warm-up
    single = env_rate(env, steps)
    contact = raw_rate(env, steps, contact=True)
    free = raw_rate(env, steps, contact=False)
    vectorised = vector_rate(2, steps)
    print(f"substeps per env step: {frame_skip}")
    print(f"env (gym.make, residual mode, single process): {single:,.0f} steps/s")
    print(f"env, gym.make_vec async over 2 processes:      {vectorised:,.0f} steps/s")
    print(f"raw mj_step, fixed control, in contact:        {contact:,.0f} steps/s")
    print(f"raw mj_step, fixed control, free space:        {free:,.0f} steps/s")
    print(f"ratio env / raw (contact):    {single / contact:.2f}")
    print(f"ratio env / raw (free space): {single / free:.2f}")


if __name__ == "__main__":
    main()
