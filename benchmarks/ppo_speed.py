"""PPO training frames per second on the peg-in-hole env and on a null env with the same spaces,
in the same run: the ratio shows how much the env costs the learner, and the null env's rate is the
learner's own cost (rollout inference, VecNormalize, the minibatch epochs). Both with the training
set-up of a run (``agents.ppo``: its vec env, its number of envs, its PPO settings) and one torch
thread, as a study run has (two runs share the 2 cores).

    python benchmarks/ppo_speed.py
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import gymnasium as gym
import numpy as np
import torch
from stable_baselines3.common.vec_env import VecNormalize

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from agents.ppo import N_ENVS, FreshInfoDummyVecEnv, make_ppo, make_training_env  # noqa: E402


class NullEnv(gym.Env):
    """Same spaces and episode length as the env, no physics."""

    def __init__(self, observation_space, action_space, length: int = 50):
        self.observation_space, self.action_space, self.length = (
            observation_space,
            action_space,
            length,
        )
        self._t = 0

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self._t = 0
        return np.zeros(self.observation_space.shape), {}

    def step(self, action):
        self._t += 1
        return np.zeros(self.observation_space.shape), 0.0, False, self._t >= self.length, {}


def frames_per_second(venv, steps: int) -> float:
    # The noise in action units: the null env has no action mode to scale it by (speed does not
    # depend on it).
    model = make_ppo(venv, seed=0, noise_units="action")
    model.learn(2048)  # warm-up
    start = time.perf_counter()
    model.learn(steps, reset_num_timesteps=False)
    return steps / (time.perf_counter() - start)


def main(steps: int = 20_480, n_envs: int = N_ENVS) -> None:
    torch.set_num_threads(1)
    real = make_training_env({"mode": "residual"}, n_envs, seed=0)
    spaces = (real.observation_space, real.action_space)
    null = VecNormalize(FreshInfoDummyVecEnv([lambda: NullEnv(*spaces)] * n_envs), gamma=0.98)
    fps_real = frames_per_second(real, steps)
    fps_null = frames_per_second(null, steps)
    print(f"PPO on PegInHole-v1 ({n_envs} envs): {fps_real:,.0f} frames/s")
    print(f"PPO on a null env, same spaces:   {fps_null:,.0f} frames/s")
    print(f"ratio env / null: {fps_real / fps_null:.2f}")


if __name__ == "__main__":
    main()
