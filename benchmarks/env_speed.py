"""Environment steps per second against the raw MuJoCo rate of the same model, the same episodes
and the same number of physics steps, measured side by side in one run, resets included.

The env runs a policy (``--policy``: expert replay in ``scratch`` mode, or random residual actions)
over fixed episodes, recording every control step's actuator settings (gear, gain, bias, ctrl) and
applied joint torques (the arm's null-space term), the applied cable force and each episode's model
changes and initial state. The raw run replays exactly that: per episode ``mj_resetData``, the
episode's model changes and initial state, then per control step the recorded actuator settings and
``mj_step(model, data, nstep)`` as many times as the env stepped. It does what any simulation of
these episodes must do and nothing more: no episode sampling, no observation, reward or per-
physics-step checks. For the arm, whose env moves the reference at every physics step, the replay
holds each control step's last control instead (MuJoCo has no native interpolation, and a Python
loop per physics step would slow the raw side), so its contacts differ slightly; ``--breakdown``
shows the env's own physics time per step beside it. Env and raw episodes are interleaved one by
one (so that both see the same machine), ``--repeats`` passes over the episodes; the median of the
passes' ratios is reported.

    python benchmarks/env_speed.py                 # the pure model
    python benchmarks/env_speed.py --policy random # or expert
    python benchmarks/env_speed.py --vector 2      # also gym.make_vec async over 2 processes
    python benchmarks/env_speed.py --robot arm     # the 7-DoF arm
    python benchmarks/env_speed.py --breakdown     # and where an env step's time goes
    python benchmarks/env_speed.py --reseed        # every episode seeded, as in evaluation
    python benchmarks/env_speed.py --stages        # and mj_step's own stages (MuJoCo's timers)
    python benchmarks/env_speed.py --physics-timestep 0.002   # another physics step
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
from envs import kernels, physics_loop
from envs.robots import ROBOTS
from train.stored import DEFAULT_ROBOT

SEED0 = 2_000_000


def make_policy(name: str, env: gym.Env):
    unwrapped = env.unwrapped
    if name == "expert":
        return lambda obs, rng: unwrapped.reference_action("expert")
    if name == "prior":
        zero = np.zeros(env.action_space.shape, dtype=np.float32)
        return lambda obs, rng: zero
    return lambda obs, rng: rng.uniform(-0.5, 0.5, env.action_space.shape).astype(np.float32)


def env_episode(env: gym.Env, policy, seed: int, rng: np.random.Generator, record: bool):
    """One episode: the time spent in the env's ``reset`` and in its ``step`` (not in the
    policy), the number of steps and, if asked, the recording to replay."""
    unwrapped = env.unwrapped
    model, data = unwrapped.model, unwrapped.data
    clock = time.perf_counter
    start = clock()
    obs, _ = env.reset(seed=seed) if seed is not None else env.reset()
    reset_time, step_time = clock() - start, 0.0
    episode = {
        "body_pos": model.body_pos.copy(),
        "body_quat": model.body_quat.copy(),
        "geom_pos": model.geom_pos.copy(),
        "frictionloss": model.dof_frictionloss.copy(),
        "qpos": data.qpos.copy(),
        "qvel": data.qvel.copy(),
        "xfrc": data.xfrc_applied.copy(),
        "steps": [],
    }
    while True:
        action = policy(obs, rng)
        start = clock()
        obs, _, terminated, truncated, _ = env.step(action)
        step_time += clock() - start
        if record:
            episode["steps"].append(
                (
                    model.actuator_gear.copy(),
                    model.actuator_gainprm.copy(),
                    model.actuator_biasprm.copy(),
                    data.ctrl.copy(),
                    data.qfrc_applied.copy(),  # the arm's null-space posture torque
                )
            )
        else:
            episode["steps"].append(None)
        if terminated or truncated:
            return reset_time, step_time, len(episode["steps"]), episode


def raw_episode(model: mujoco.MjModel, data: mujoco.MjData, episode: dict, nstep: int) -> float:
    """The time of the bare physics of one recorded episode, its reset included."""
    start = time.perf_counter()
    mujoco.mj_resetData(model, data)
    model.body_pos[:] = episode["body_pos"]
    model.body_quat[:] = episode["body_quat"]
    model.geom_pos[:] = episode["geom_pos"]
    model.dof_frictionloss[:] = episode["frictionloss"]
    data.qpos[:] = episode["qpos"]
    data.qvel[:] = episode["qvel"]
    data.xfrc_applied[:] = episode["xfrc"]
    mujoco.mj_forward(model, data)
    for gear, gain, bias, ctrl, applied in episode["steps"]:
        model.actuator_gear[:] = gear
        model.actuator_gainprm[:] = gain
        model.actuator_biasprm[:] = bias
        data.ctrl[:] = ctrl
        data.qfrc_applied[:] = applied
        mujoco.mj_step(model, data, nstep=nstep)
    return time.perf_counter() - start


def episode_seed(i: int, first_seed: int, reseed: bool) -> int | None:
    """Seeded once, as in training, or every episode, as evaluation on fixed episodes does."""
    return first_seed + i if reseed else (first_seed if i == 0 else None)


def measure(
    env: gym.Env, policy, recording: list, first_seed: int, reseed: bool
) -> tuple[float, float]:
    """Env and raw steps per second over the recorded episodes, interleaved episode by episode so
    that both see the same machine."""
    unwrapped = env.unwrapped
    rng = np.random.default_rng(0)
    env_time = raw_time = 0.0
    steps = 0
    for i, recorded in enumerate(recording):  # seeded once, as in training
        seed = episode_seed(i, first_seed, reseed)
        reset_time, step_time, n, _ = env_episode(env, policy, seed, rng, record=False)
        env_time += reset_time + step_time
        steps += n
        raw_time += raw_episode(unwrapped.model, unwrapped.data, recorded, unwrapped.frame_skip)
    raw_steps = sum(len(r["steps"]) for r in recording)
    return steps / env_time, raw_steps / raw_time


def breakdown(
    env: gym.Env, policy, episodes: int, first_seed: int, reseed: bool
) -> dict[str, float]:
    """Where an env step's time goes, in us per env step: the physics (``task.advance``, the
    compiled loop of substeps and checks), the rest of ``step`` (action to stiffness, actuator
    update, observation, reward, info) and the resets (per episode, spread over its steps)."""
    unwrapped = env.unwrapped
    advance = unwrapped.task.advance
    spent = {"physics": 0.0, "step": 0.0, "reset": 0.0}
    clock = time.perf_counter

    def timed_advance(*args):
        start = clock()
        outcome = advance(*args)
        spent["physics"] += clock() - start
        return outcome

    unwrapped.task.advance = timed_advance
    rng = np.random.default_rng(0)
    steps = 0
    try:
        for i in range(episodes):
            seed = episode_seed(i, first_seed, reseed)
            reset_time, step_time, n, _ = env_episode(env, policy, seed, rng, record=False)
            spent["reset"] += reset_time
            spent["step"] += step_time
            steps += n
    finally:
        del unwrapped.task.advance  # the method again
    spent["step"] -= spent["physics"]
    result = {name: 1e6 * value / steps for name, value in spent.items()}
    result["reset per episode"] = 1e6 * spent["reset"] / episodes
    result["steps per episode"] = steps / episodes
    return result


STAGES = (
    ("mj_step", "STEP"),
    ("  position: kinematics", "POS_KINEMATICS"),
    ("  position: inertia", "POS_INERTIA"),
    ("  position: collision (broad phase)", "COL_BROAD"),
    ("  position: collision (narrow phase)", "COL_NARROW"),
    ("  position: constraint assembly", "POS_MAKE"),
    ("  velocity", "VELOCITY"),
    ("  actuation", "ACTUATION"),
    ("  constraint solver", "CONSTRAINT"),
    ("  integration", "ADVANCE"),
)


def stage_times(model: mujoco.MjModel, data: mujoco.MjData, recording: list, nstep: int) -> dict:
    """Where ``mj_step``'s own time goes (MuJoCo's ``data.timer``, which ``mj_resetData`` clears,
    so it is read after each replayed episode): us per physics step for each stage of
    :data:`STAGES`. The timers themselves cost a little, so the stages are read as shares."""
    spent = dict.fromkeys((name for _, name in STAGES), 0.0)
    steps = 0
    for episode in recording:
        raw_episode(model, data, episode, nstep)
        for _, name in STAGES:
            spent[name] += data.timer[int(getattr(mujoco.mjtTimer, f"mjTIMER_{name}"))].duration
        steps += data.timer[int(mujoco.mjtTimer.mjTIMER_STEP)].number
    return {label: 1e6 * spent[name] / steps for label, name in STAGES}


def vector_rate(n_envs: int, steps: int, robot: str) -> float:
    vec = gym.make_vec(
        "envs:PegInHole-v3", num_envs=n_envs, vectorization_mode="async", robot=robot
    )
    vec.reset(seed=SEED0)
    actions = np.zeros((n_envs, *vec.single_action_space.shape), dtype=np.float32)
    start = time.perf_counter()
    for _ in range(steps // n_envs):
        vec.step(actions)
    rate = (steps // n_envs) * n_envs / (time.perf_counter() - start)
    vec.close()
    return rate


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument(
        "--policy",
        choices=("prior", "random", "expert"),
        default="prior",
        help="pure model (a = 0, residual mode), random residual actions, or expert replay "
        "(scratch mode; its eigen-decomposition per step runs between the timed calls)",
    )
    parser.add_argument("--robot", choices=sorted(ROBOTS), default=DEFAULT_ROBOT)
    parser.add_argument("--episodes", type=int, default=100, help="episodes per timed run")
    parser.add_argument("--repeats", type=int, default=5, help="alternating env/raw pairs")
    parser.add_argument("--vector", type=int, default=0, help="also time make_vec async")
    parser.add_argument(
        "--reseed",
        action="store_true",
        help="seed every episode (as evaluation on fixed episodes does) instead of once",
    )
    parser.add_argument(
        "--breakdown",
        action="store_true",
        help="also say where an env step's time goes (physics, the rest of step, resets)",
    )
    parser.add_argument(
        "--stages",
        action="store_true",
        help="also say where mj_step's own time goes (MuJoCo's timers, per physics step)",
    )
    parser.add_argument(
        "--physics-timestep",
        type=float,
        default=None,
        help="s per physics step (default: the env's)",
    )
    args = parser.parse_args(argv)
    if min(args.episodes, args.repeats) < 1 or args.vector < 0:
        print("error: --episodes and --repeats must be positive, --vector >= 0", file=sys.stderr)
        return 2
    mode = "scratch" if args.policy == "expert" else "residual"
    timestep = {} if args.physics_timestep is None else {"physics_timestep": args.physics_timestep}
    env = gym.make(envs.DEFAULT_ID, mode=mode, robot=args.robot, **timestep)
    policy = make_policy(args.policy, env)
    unwrapped = env.unwrapped
    rng = np.random.default_rng(0)
    recording = [
        env_episode(env, policy, episode_seed(i, SEED0, args.reseed), rng, record=True)[3]
        for i in range(args.episodes)
    ]
    pairs = [measure(env, policy, recording, SEED0, args.reseed) for _ in range(args.repeats)]
    ratios = [e / r for e, r in pairs]
    print(
        f"robot {args.robot}, policy {args.policy} ({mode} mode), "
        f"{args.episodes} episodes x {args.repeats} pairs, "
        f"{'seeded every episode' if args.reseed else 'seeded once'}, "
        f"{unwrapped.frame_skip} physics steps of {1000 * unwrapped.model.opt.timestep:g} ms per "
        f"env step, MuJoCo {mujoco.__version__}; compiled physics loop: "
        f"{physics_loop.COMPILED}, compiled control step: {kernels.COMPILED}"
    )
    print("| measured | steps/s (median) |")
    print("|---|---|")
    print(f"| env, gym.make, resets included | {statistics.median(e for e, _ in pairs):,.0f} |")
    print(
        f"| raw mj_step replay of the same episodes | "
        f"{statistics.median(r for _, r in pairs):,.0f} |"
    )
    if args.vector:
        print(
            f"| env, gym.make_vec async, {args.vector} processes | "
            f"{vector_rate(args.vector, 20_000, args.robot):,.0f} |"
        )
    print(
        f"\nratio env / raw: {statistics.median(ratios):.2f} "
        f"(pairs: {', '.join(f'{r:.2f}' for r in ratios)})"
    )
    if args.breakdown:
        parts = breakdown(env, policy, args.episodes, SEED0, args.reseed)
        print(
            f"\nper env step: physics {parts['physics']:.0f} us, the rest of step "
            f"{parts['step']:.0f} us, resets {parts['reset']:.0f} us "
            f"({parts['reset per episode']:.0f} us per episode of "
            f"{parts['steps per episode']:.1f} steps)"
        )
    if args.stages:
        stages = stage_times(unwrapped.model, unwrapped.data, recording, unwrapped.frame_skip)
        print("\n| mj_step's stage (MuJoCo's timers) | us per physics step |\n|---|---|")
        for label, value in stages.items():
            print(f"| {label} | {value:.2f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
