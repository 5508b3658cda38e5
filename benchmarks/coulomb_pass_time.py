"""Where Coulomb's contact's time goes (docs/friction.md, "Its cost, compiled"): the physics states
of a few episodes under it are recorded, then ``mj_forward`` and the compiled pass
(``coulomb_compiled.contact_pass_at``) are timed on copies of them, side by side in one run, the
pass started two ways: warm, from the forces its memory kept at that state in the episode
(``contact_memory``, as the task runs it), and cold, its memory cleared, from MuJoCo's solver's
forces (the pass before the warm start). The sweeps it takes are counted both ways.

    python benchmarks/coulomb_pass_time.py
    python benchmarks/coulomb_pass_time.py --robot arm
    python benchmarks/coulomb_pass_time.py --policy random   # random residual actions
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time

import gymnasium as gym
import mujoco
import numpy as np

import envs
from benchmarks.env_speed import make_policy
from envs.robots import ROBOTS
from envs.tasks.peg_in_hole import coulomb_compiled, coulomb_pass
from train.stored import DEFAULT_ROBOT

FIRST_SEED = 20_000  # the episodes' seeds from here on (none that a choice of the task used)


def record_states(robot: str, policy_name: str, count: int) -> tuple[mujoco.MjModel, list]:
    """The first ``count`` physics states with a contact, as the step found them (before its
    ``mj_forward``), from episodes of ``policy_name`` under Coulomb's contact."""
    mode = "scratch" if policy_name == "expert" else "residual"  # random: residual actions
    env = gym.make(envs.env_id("v4", robot), mode=mode, overrides={"task.coulomb_stop": True})
    unwrapped = env.unwrapped
    model, states = unwrapped.model, []

    def step(model: mujoco.MjModel, data: mujoco.MjData) -> None:
        if len(states) < count and data.ncon:
            state = mujoco.MjData(model)
            mujoco.mj_copyData(state, model, data)
            states.append(state)
        coulomb_pass.coulomb_step(model, data)

    unwrapped.task.step_in_python(step)  # the same episodes as the compiled step (tested)
    policy, rng, seed = make_policy(policy_name, env), np.random.default_rng(0), FIRST_SEED
    while len(states) < count:
        obs, _ = env.reset(seed=seed)
        seed, done = seed + 1, False
        while not done:
            obs, _, terminated, truncated, _ = env.step(policy(obs, rng))
            done = terminated or truncated
    return model, states


def time_states(model: mujoco.MjModel, states: list, warm: bool) -> tuple[float, float, np.ndarray]:
    """``mj_forward`` and the pass on copies of ``states`` (us a state, each) and the sweeps of
    each state that has sliding contacts; ``warm``: the pass's memory as the episode left it."""
    copies = [mujoco.MjData(model) for _ in states]
    for copy, state in zip(copies, states, strict=True):
        mujoco.mj_copyData(copy, model, state)
        if not warm:
            copy.userdata[:] = 0.0
    start = time.perf_counter()
    for copy in copies:
        mujoco.mj_forward(model, copy)
    forward = time.perf_counter() - start
    start = time.perf_counter()
    sweeps = [coulomb_compiled.contact_pass_at(model._address, copy._address) for copy in copies]
    passes = time.perf_counter() - start
    sweeps = np.array(sweeps)
    return 1e6 * forward / len(states), 1e6 * passes / len(states), sweeps[sweeps > 0]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--robot", default=DEFAULT_ROBOT, choices=sorted(ROBOTS))
    parser.add_argument("--policy", default="expert", choices=("expert", "prior", "random"))
    parser.add_argument("--states", type=int, default=3000, help="physics states with contacts")
    parser.add_argument("--repeats", type=int, default=3, help="alternating passes (medians)")
    args = parser.parse_args(argv)
    if args.states < 1 or args.repeats < 1:
        parser.error(f"--states and --repeats must be positive, got {args.states}, {args.repeats}")
    if not coulomb_compiled.AVAILABLE:
        print("the compiled pass needs numba and MuJoCo's library", file=sys.stderr)
        return 1
    model, states = record_states(args.robot, args.policy, args.states)
    time_states(model, states[:10], True)  # compiled before the clock starts
    rows: dict[str, list] = {"warm": [], "cold": []}
    for repeat in range(args.repeats):
        for start in ("warm", "cold") if repeat % 2 == 0 else ("cold", "warm"):
            rows[start].append(time_states(model, states, start == "warm"))
    print(
        f"{args.robot}, {args.policy} policy, {len(states)} physics states with contacts "
        f"({args.repeats} passes, medians)\n"
    )
    print("| the pass starts | mj_forward (us) | the pass (us) | sweeps: median | mean | max |")
    print("|---|---|---|---|---|---|")
    for start, label in (("cold", "cold, from MuJoCo's forces"), ("warm", "warm, as in the task")):
        forward = statistics.median(row[0] for row in rows[start])
        passes = statistics.median(row[1] for row in rows[start])
        sweeps = rows[start][0][2]
        print(
            f"| {label} | {forward:.1f} | {passes:.1f} | {np.median(sweeps):g} | "
            f"{sweeps.mean():.1f} | {sweeps.max()} |"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
