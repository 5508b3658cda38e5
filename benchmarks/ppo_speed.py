"""PPO training frames per second on the peg-in-hole env and on a null env with the same spaces,
in the same run: the ratio shows how much the env costs the learner, and the null env's rate is the
learner's own cost (rollout inference, VecNormalize, the minibatch epochs). Both with the training
set-up of a run (``agents.ppo``: its vec env, its number of envs, its PPO settings) and one torch
thread, as a study run has (two runs share the 2 cores).

    python benchmarks/ppo_speed.py
    python benchmarks/ppo_speed.py --ablate   # and each learner change undone on its own
    python benchmarks/ppo_speed.py --ablate --changes sb3_policy --rounds 4   # one of them
    python benchmarks/ppo_speed.py --versions --rounds 3   # PPO on v4 against v3, side by side
    python benchmarks/ppo_speed.py --versions --physics-timestep 0.001   # and v4 at a finer step
    python benchmarks/ppo_speed.py --versions --coulomb-stop   # and v4 with Coulomb's contact
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time

import gymnasium as gym
import numpy as np
import torch
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.vec_env import DummyVecEnv, VecEnv

from agents.evaluation import evaluate, evaluation_seeds
from agents.policies import LearnedPolicy
from agents.ppo import (
    N_ENVS,
    FreshInfoDummyVecEnv,
    make_ppo,
    make_training_env,
    normalise,
)
from agents.training_policy import use_sb3_policy
from envs.tasks.peg_in_hole.config import version_overrides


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


LEARNER_CHANGES = {
    "4 envs x 512 steps (not 16 x 128)": "four_envs",
    "infos deep-copied (SB3's DummyVecEnv)": "deep_copied_infos",
    "Gaussians' argument checks on (torch's default)": "validate_args",
    "Adam not fused (SB3's default)": "plain_adam",
    "SB3's MlpPolicy (not agents.training_policy's)": "sb3_policy",
}
"""``--ablate``: each learner change of ``agents.ppo`` undone on its own."""


def frames_per_second(venv, steps: int, undo: str | None = None) -> float:
    # The noise in action units: the null env has no action mode to scale it by (speed does not
    # depend on it).
    torch.distributions.Distribution.set_default_validate_args(undo == "validate_args")
    rollout = {"n_steps": 2048 // venv.num_envs} if undo == "four_envs" else {}
    model = make_ppo(venv, seed=0, noise_units="action", **rollout)
    if undo == "plain_adam":
        policy = model.policy
        policy.optimizer = torch.optim.Adam(policy.parameters(), lr=model.learning_rate, eps=1e-5)
    if undo == "sb3_policy":
        use_sb3_policy(model)
    model.learn(2048)  # warm-up
    start = time.perf_counter()
    model.learn(steps, reset_num_timesteps=False)
    rate = steps / (time.perf_counter() - start)
    torch.distributions.Distribution.set_default_validate_args(False)
    return rate


def venvs(
    n_envs: int,
    undo: str | None = None,
    version: str = "v3",
    physics_timestep: float | None = None,
    coulomb_stop: bool = False,
) -> tuple[VecEnv, VecEnv]:
    """The training envs of a run (on the task ``version``, at its own physics timestep or at
    ``physics_timestep``, with Coulomb's contact if ``coulomb_stop``) and a null env with the
    same spaces and vec env."""
    if undo == "four_envs":
        n_envs = 4
    if undo == "deep_copied_infos":
        real = normalise(
            make_vec_env("envs:PegInHole-v3", n_envs, 0, env_kwargs={"mode": "residual"})
        )
    else:
        overrides = version_overrides(version) | (
            {"task.coulomb_stop": True} if coulomb_stop else {}
        )
        kwargs = {"mode": "residual"} | ({"overrides": overrides} if overrides else {})
        if physics_timestep is not None:
            kwargs["physics_timestep"] = physics_timestep
        real = make_training_env(kwargs, n_envs, seed=0)
    vec_env = DummyVecEnv if undo == "deep_copied_infos" else FreshInfoDummyVecEnv
    spaces = (real.observation_space, real.action_space)
    return real, normalise(vec_env([lambda: NullEnv(*spaces)] * n_envs))


def measure(
    steps: int, n_envs: int, undo: str | None = None, version: str = "v3"
) -> tuple[float, float]:
    real, null = venvs(n_envs, undo, version)
    return frames_per_second(real, steps, undo), frames_per_second(null, steps, undo)


COULOMB_STOP = "v4, Coulomb's contact"  # --coulomb-stop: TaskConfig.coulomb_stop


def version_setups(
    timesteps: list[float], coulomb_stop: bool = False
) -> dict[str, tuple[str, float | None, bool]]:
    """What ``--versions`` measures, by label: ``v3``, ``v4``, ``v4`` at each of ``timesteps``
    (s) and, if asked, ``v4`` with Coulomb's contact, as (version, physics timestep or None for
    the version's own, ``TaskConfig.coulomb_stop``)."""
    setups = {"v3": ("v3", None, False), "v4": ("v4", None, False)}
    for seconds in timesteps:
        setups[f"v4 at {1e3 * seconds:g} ms"] = ("v4", seconds, False)
    if coulomb_stop:
        setups[COULOMB_STOP] = ("v4", None, True)
    return setups


def version_rates(
    steps: int,
    n_envs: int,
    rounds: int,
    timesteps: list[float] | None = None,
    coulomb_stop: bool = False,
) -> list[dict[str, float]]:
    """PPO frames/s on each of ``version_setups(timesteps)`` (``v3``, ``v4``, ``v4`` at finer
    physics steps), measured back to back, the order reversed every other round, ``rounds``
    times: one ``{label: frames/s}`` a round."""
    setups = version_setups(timesteps or [], coulomb_stop)
    measured = []
    for round_ in range(rounds):
        order = list(setups) if round_ % 2 == 0 else list(reversed(setups))
        rate = {
            label: frames_per_second(venvs(n_envs, None, *setups[label])[0], steps)
            for label in order
        }
        measured.append({label: rate[label] for label in setups})
    return measured


def ablation(
    steps: int, n_envs: int, rounds: int = 2, changes: list[str] | None = None
) -> dict[str, list[float]]:
    """Frames/s on the env and on the null env with each learner change undone and with this
    set-up, measured back to back in alternating order, ``rounds`` times (the machine drifts by
    tens of percent over minutes, so only neighbours are compared): ``{change: [env undone, env
    this set-up, null undone, null this set-up]}``, medians."""
    rows = {}
    for label, undo in LEARNER_CHANGES.items():
        if changes is not None and undo not in changes:
            continue
        rates: dict[str | None, list[tuple[float, float]]] = {undo: [], None: []}
        for round_ in range(rounds):
            for which in (undo, None) if round_ % 2 == 0 else (None, undo):
                rates[which].append(measure(steps, n_envs, which))
        rows[label] = [
            statistics.median(rate[part] for rate in rates[which])
            for part in (0, 1)
            for which in (undo, None)
        ]
    return rows


class PredictPolicy(LearnedPolicy):
    """A learned policy through ``model.predict`` (what ``LearnedPolicy`` did before)."""

    _layers = None  # no actor of its own: every action through model.predict

    def __init__(self, model, normalizer=None):
        self.model, self.normalizer = model, normalizer


def curve_point_seconds(policy_class, episodes: int = 50) -> float:
    """One learning-curve point of a study run: the policy on ``episodes`` evaluation episodes."""
    venv = make_training_env({"mode": "residual"}, 1, seed=0)
    model = make_ppo(venv, seed=0, n_steps=2048)
    start = time.perf_counter()
    evaluate(
        lambda env: policy_class(model, venv), {"mode": "residual"}, evaluation_seeds(episodes), ""
    )
    return time.perf_counter() - start


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--steps", type=int, default=20_480, help="timed frames per measurement")
    parser.add_argument("--n-envs", type=int, default=N_ENVS)
    parser.add_argument(
        "--ablate",
        action="store_true",
        help="also undo each learner change on its own, and time a curve point both ways",
    )
    parser.add_argument(
        "--changes",
        nargs="+",
        choices=list(LEARNER_CHANGES.values()),
        help="--ablate only these changes (default: all)",
    )
    parser.add_argument(
        "--rounds", type=int, default=2, help="--ablate, --versions: alternating rounds"
    )
    parser.add_argument(
        "--versions", action="store_true", help="only PPO on v4 against v3, side by side"
    )
    parser.add_argument(
        "--physics-timestep",
        type=float,
        action="append",
        default=[],
        help="--versions: also v4 at this physics timestep (s; repeatable), e.g. 0.001",
    )
    parser.add_argument(
        "--coulomb-stop",
        action="store_true",
        help="--versions: also v4 with Coulomb's contact (TaskConfig.coulomb_stop)",
    )
    args = parser.parse_args(argv)
    if args.steps < 1 or args.n_envs < 1 or args.rounds < 1:
        parser.error("--steps, --n-envs and --rounds must be positive")
    for seconds in args.physics_timestep:
        if not seconds > 0:
            parser.error(f"--physics-timestep must be positive, got {seconds}")
        if not args.versions:
            parser.error("--physics-timestep goes with --versions")
    if args.coulomb_stop and not args.versions:
        parser.error("--coulomb-stop goes with --versions")
    torch.set_num_threads(1)
    if args.versions:
        rounds = version_rates(
            args.steps, args.n_envs, args.rounds, args.physics_timestep, args.coulomb_stop
        )
        others = [label for label in rounds[0] if label != "v3"]
        print(
            "| round | "
            + " | ".join(f"{label} frames/s" for label in rounds[0])
            + " | "
            + " | ".join(f"{label} / v3 (time per frame)" for label in others)
            + " |"
        )
        print("|---|" + "---|" * (len(rounds[0]) + len(others)))
        for i, rate in enumerate(rounds):
            cells = [f"{r:,.0f}" for r in rate.values()]
            cells += [f"{rate['v3'] / rate[label]:.2f}" for label in others]
            print(f"| {i} | " + " | ".join(cells) + " |")
        print()
        for label in others:
            median = statistics.median(rate["v3"] / rate[label] for rate in rounds)
            print(
                f"{label}'s training time per frame over v3's: {median:.2f} "
                f"(median of {len(rounds)})"
            )
        return 0
    fps_real, fps_null = measure(args.steps, args.n_envs)
    print(f"PPO on PegInHole-v3 ({args.n_envs} envs): {fps_real:,.0f} frames/s")
    print(f"PPO on a null env, same spaces:   {fps_null:,.0f} frames/s")
    print(f"ratio env / null: {fps_real / fps_null:.2f}")
    if args.ablate:
        print(
            "\n| learner change undone | env: undone / this set-up beside it (frames/s) "
            "| this set-up's gain | null env: undone / this set-up | gain |\n|---|---|---|---|---|"
        )
        rows = ablation(args.steps, args.n_envs, args.rounds, args.changes)
        for label, (real, real_this, null, null_this) in rows.items():
            print(
                f"| {label} | {real:,.0f} / {real_this:,.0f} | {real_this / real:.2f} "
                f"| {null:,.0f} / {null_this:,.0f} | {null_this / null:.2f} |"
            )
        seconds: dict[type, list[float]] = {LearnedPolicy: [], PredictPolicy: []}
        for policy_class in (LearnedPolicy, PredictPolicy, PredictPolicy, LearnedPolicy):
            seconds[policy_class].append(curve_point_seconds(policy_class))
        print(
            f"\na curve point (50 episodes, median of 2): "
            f"{statistics.median(seconds[LearnedPolicy]):.2f} s with LearnedPolicy's actor, "
            f"{statistics.median(seconds[PredictPolicy]):.2f} s through model.predict"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
