"""Where Coulomb's contact's time goes (docs/friction.md, "Its cost, compiled"): episodes under it,
each physics step taken as ``coulomb_pass.coulomb_step`` takes it but with the compiled pass
(``coulomb_compiled.contact_pass_at``), and ``mj_forward`` and the pass timed apart at every step
with contacts, the sweeps counted. Two ways, on the same seeds, each on its own episodes: warm, as
the task runs it (the pass starts from the forces its memory kept, ``contact_memory``), and cold,
the memory cleared before every pass, so that it starts from MuJoCo's solver's forces (the pass
before its warm start, bit for bit).

    python benchmarks/coulomb_pass_time.py
    python benchmarks/coulomb_pass_time.py --robot arm
    python benchmarks/coulomb_pass_time.py --policy random   # random residual actions
"""

from __future__ import annotations

import argparse
import sys
import time

import gymnasium as gym
import mujoco
import numpy as np

import envs
from benchmarks.env_speed import make_policy
from envs.robots import ROBOTS
from envs.tasks.peg_in_hole import coulomb_compiled, integrator_matrix
from train.stored import DEFAULT_ROBOT

FIRST_SEED = 20_000  # the episodes' seeds from here on (none that a choice of the task used)


def timed_episodes(
    robot: str, policy_name: str, episodes: int, warm: bool
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``mj_forward``'s and the pass's times (us) and the pass's sweeps at each physics step with
    sliding contacts, over ``episodes`` episodes of ``policy_name``; ``warm``: with the memory."""
    mode = "scratch" if policy_name == "expert" else "residual"  # random: residual actions
    env = gym.make(envs.env_id("v4", robot), mode=mode, overrides={"task.coulomb_stop": True})
    unwrapped = env.unwrapped
    clock, rows = time.perf_counter, []

    def step(model: mujoco.MjModel, data: mujoco.MjData) -> None:
        mujoco.mj_checkPos(model, data)
        mujoco.mj_checkVel(model, data)
        start = clock()
        mujoco.mj_forward(model, data)
        forward = clock() - start
        if not warm:
            data.userdata[:] = 0.0
        start = clock()
        sweeps = coulomb_compiled.contact_pass_at(model._address, data._address)
        if sweeps:
            rows.append((forward, clock() - start, sweeps))
            data.flg_rnepost = 0
        mujoco.mj_sensorAcc(model, data)
        mujoco.mj_checkAcc(model, data)
        data.qacc_warmstart[:] = data.qacc
        if model.opt.integrator in integrator_matrix.IMPLICIT_INTEGRATORS:
            mujoco.mj_implicit(model, data)
        else:
            mujoco.mj_Euler(model, data)

    unwrapped.task.step_in_python(step)
    policy, rng = make_policy(policy_name, env), np.random.default_rng(0)
    for seed in range(FIRST_SEED, FIRST_SEED + episodes):
        obs, _ = env.reset(seed=seed)
        done = False
        while not done:
            obs, _, terminated, truncated, _ = env.step(policy(obs, rng))
            done = terminated or truncated
    forward, passes, sweeps = (np.array(column) for column in zip(*rows, strict=True))
    return 1e6 * forward, 1e6 * passes, sweeps


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--robot", default=DEFAULT_ROBOT, choices=sorted(ROBOTS))
    parser.add_argument("--policy", default="expert", choices=("expert", "prior", "random"))
    parser.add_argument("--episodes", type=int, default=20, help="episodes each way")
    args = parser.parse_args(argv)
    if args.episodes < 1:
        parser.error(f"--episodes must be positive, got {args.episodes}")
    if not coulomb_compiled.AVAILABLE:
        print("the compiled pass needs numba and MuJoCo's library", file=sys.stderr)
        return 1
    timed_episodes(args.robot, args.policy, 1, True)  # compiled before the clock starts
    print(
        f"{args.robot}, {args.policy} policy, {args.episodes} episodes each way (seeds from "
        f"{FIRST_SEED}); per physics step with sliding contacts\n"
    )
    print(
        "| the pass starts | steps | mj_forward (us, mean) | the pass (us, mean) "
        "| sweeps: median | mean | max |"
    )
    print("|---|---|---|---|---|---|---|")
    for warm, label in ((False, "cold, from MuJoCo's forces"), (True, "warm, as in the task")):
        forward, passes, sweeps = timed_episodes(args.robot, args.policy, args.episodes, warm)
        print(
            f"| {label} | {sweeps.size} | {forward.mean():.1f} | {passes.mean():.1f} | "
            f"{np.median(sweeps):g} | {sweeps.mean():.1f} | {sweeps.max()} |"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
