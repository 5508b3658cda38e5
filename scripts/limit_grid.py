"""The part's limits, tried offline: each policy runs once on the calibration episodes with the
part's limits off, its net contact force, side load and summed normal force recorded at every
physics step; then the success each policy would have under each limit of a grid, read at single
physics steps or as their mean over a window, is counted from those records. The count is exact,
not an estimate: a limit only ends an episode, so an episode succeeds under it if and only if it
succeeded with the limits off and no step (or window) before its end exceeded it (tested against
the env with the limits on).

    python scripts/limit_grid.py --coulomb-stop --gain 2.6
    python scripts/limit_grid.py --robot arm --coulomb-stop --gain 4.2 --constant best.json
    python scripts/limit_grid.py --net 40 60 --side 10 15 --window-ms 3.125 50

Rows: the pure model, the expert replay, another episode's and the population-mean ``K_star``, and
constants: the eleven of ``CONSTANTS`` and each ``--constant`` (a map's ``best_constant.json``).
"The best constant" of a cell is the best of those, not a CMA-ES search for that cell, so it can
only understate what a search would find. Why: docs/friction.md, "Coulomb's contact", under
"Limits read over a window".
"""

from __future__ import annotations

import argparse
import itertools
import json
import sys

import gymnasium as gym
import mujoco
import numpy as np

import envs
from agents.evaluation import evaluation_seeds, run_episode
from agents.stiffness_choices import MapEntry, constant_entry, policy_factory
from envs import physics_loop
from envs.robots import ROBOTS
from envs.tasks.peg_in_hole import coulomb_pass
from train.stored import DEFAULT_ROBOT

# through the band where the best constants lay under Coulomb's contact (the stiffness maps of
# docs/friction.md's grid: isotropic 3000 and 8000, lateral 2000-3000 / axial 1500-3000)
CONSTANTS = [constant_entry(f"isotropic {k}", np.diag([k, k, k])) for k in (1500, 2000, 2500)]
CONSTANTS += [constant_entry(f"isotropic {k}", np.diag([k, k, k])) for k in (3000, 4000, 6000)]
CONSTANTS += [
    constant_entry(f"lateral {a} / axial {b}", np.diag([a, a, b]))
    for a, b in ((2000, 3000), (2500, 1500), (2500, 3000), (3000, 1500), (4000, 3000))
]
ROWS = [
    MapEntry("pure model K_hat", "prior", mode="residual"),
    MapEntry("expert replay K_star", "expert"),
    MapEntry("another episode's K_star", "expert", source="shuffled"),
    MapEntry("population-mean K_star", "expert", source="mean"),
]
OFF = 1e9  # N: a limit that never ends an episode


def recorded_episodes(robot: str, entry: MapEntry, seeds, overrides: dict) -> list[dict]:
    """``entry``'s episodes with the part's limits off: success, and each physics step's net
    force, side load and summed normal force (N), read as the task's loop reads them."""
    limits_off = {f"task.{name}": OFF for name in ("force_limit", "lateral_force_limit")}
    env = gym.make(
        envs.env_id("v4", robot),
        mode=entry.mode,
        stiffness_source=entry.source,
        overrides={**overrides, **limits_off, "task.normal_force_limit": OFF},
    )
    task = env.unwrapped.task
    step = coulomb_pass.coulomb_step if task.config.coulomb_stop else mujoco.mj_step
    trace: list[np.ndarray] = []

    def recording(model, data):
        step(model, data)
        normal = task.contact_forces.reshape(-1, 3)[:, 0].sum()
        trace.append(np.append(task.contact_force, normal))

    task.step_in_python(recording)
    policy = policy_factory(entry)(env)
    episodes = []
    for seed in seeds:
        trace.clear()
        record = run_episode(env, policy, seed)
        values = np.array(trace).reshape(-1, 4)
        axis = task.hole_frame[[physics_loop.N_X, physics_loop.N_Y, physics_loop.N_Z]]
        net = np.linalg.norm(values[:, :3], axis=1)
        side = np.sqrt(np.maximum(net**2 - (values[:, :3] @ axis) ** 2, 0.0))
        episodes.append(
            {"success": record.success, "loads": np.column_stack((net, side, values[:, 3]))}
        )
    env.close()
    return episodes


def peak(loads: np.ndarray, steps: int) -> np.ndarray:
    """The largest mean of each load over ``steps`` consecutive physics steps (0: too short)."""
    if len(loads) < steps:
        return np.zeros(loads.shape[1])
    kernel = np.ones(steps) / steps
    return np.array([np.convolve(column, kernel, "valid").max() for column in loads.T])


def windowed(episodes: list[dict], steps: int) -> tuple[np.ndarray, np.ndarray]:
    """Each episode's success with the limits off and its loads' ``peak`` over ``steps`` physics
    steps, ``(episodes,)`` and ``(episodes, 3)``: what every limit read over that window needs."""
    success = np.array([e["success"] for e in episodes])
    return success, np.array([peak(e["loads"], steps) for e in episodes])


def share_under(peaks: tuple[np.ndarray, np.ndarray], limits: tuple[float, float, float]) -> float:
    """The share of episodes that succeed under ``limits`` (net, side, summed normal), from
    ``windowed``'s successes and peaks."""
    success, loads = peaks
    return float(np.mean(success & np.all(loads <= limits, axis=1)))


def success_under(episodes: list[dict], limits: tuple[float, float, float], steps: int) -> float:
    """The share of ``episodes`` that succeed with the limits (net, side, summed normal) read as
    means over ``steps`` physics steps."""
    return share_under(windowed(episodes, steps), limits)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--robot", choices=sorted(ROBOTS), default=DEFAULT_ROBOT)
    parser.add_argument("--episodes", type=int, default=200, help="calibration episodes")
    parser.add_argument("--gain", type=float, help="the teleimpedance gain (default: v4's)")
    parser.add_argument("--coulomb-stop", action="store_true", help="with Coulomb's contact")
    parser.add_argument("--constant", action="append", default=[], help="a best_constant.json")
    parser.add_argument("--net", type=float, nargs="+", default=[40.0, 50.0, 60.0])
    parser.add_argument("--side", type=float, nargs="+", default=[10.0, 12.5, 15.0, 20.0])
    parser.add_argument("--normal", type=float, default=60.0, help="summed normal force limit")
    parser.add_argument("--window-ms", type=float, nargs="+", default=[3.125, 12.5, 50.0])
    args = parser.parse_args(argv)
    if args.episodes < 1:
        parser.error(f"--episodes must be positive, got {args.episodes}")
    for name in ("net", "side", "window_ms"):
        if min(getattr(args, name)) <= 0:
            parser.error(f"--{name.replace('_', '-')} must be positive, got {getattr(args, name)}")
    overrides = {"task.coulomb_stop": args.coulomb_stop}
    if args.gain is not None:
        overrides["task.stiffness_gain"] = args.gain
    constants = list(CONSTANTS)
    for path in args.constant:
        with open(path) as file:
            constants.append(constant_entry(path, np.array(json.load(file)["stiffness"])))
    timestep = gym.make(envs.env_id("v4", args.robot)).unwrapped.model.opt.timestep
    seeds = evaluation_seeds(args.episodes, "calibration")
    runs = {e.name: recorded_episodes(args.robot, e, seeds, overrides) for e in ROWS + constants}
    names = [e.name for e in ROWS]
    print(f"{args.robot} v4, {args.episodes} calibration episodes, {overrides}: success")
    print(f"with the limits read over each window; summed normal force at {args.normal:g} N\n")
    print("| window (ms) | net / side (N) | " + " | ".join(names) + " | best constant (which) |")
    print("|---|---|" + "---|" * (len(names) + 1))
    for window in args.window_ms:
        steps = max(1, round(window * 1e-3 / timestep))
        peaks = {name: windowed(episodes, steps) for name, episodes in runs.items()}
        for net, side in itertools.product(args.net, args.side):
            limits = (net, side, args.normal)
            rates = {name: share_under(peaks[name], limits) for name in runs}
            best = max((e.name for e in constants), key=rates.__getitem__)
            cells = " | ".join(f"{rates[name]:.1%}" for name in names)
            best_cell = f"{rates[best]:.1%} ({best})"
            print(f"| {steps * timestep * 1e3:g} | {net:g} / {side:g} | {cells} | {best_cell} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
