"""PegInHole-v4's contact fidelity on the env's own model: a peg pressed against a wall of the hole
with a known force and slid down it, through the env's compiled model with its actuators set
directly (no controller, no cable, no joint friction). Prints, per coefficient, press and speed,
the summed normal force (mean, largest overshoot and undershoot in one physics step, steps with
the contact open) and the friction over ``mu N``; then, pressed with 5 N, the peg pushed along the
wall at a share of ``mu N``: its creep. ``tests/test_friction.py`` checks the same runs.

    python scripts/contact_fidelity.py
    python scripts/contact_fidelity.py --physics-timestep 0.0015625
    python scripts/contact_fidelity.py --rigid-wrist         # the overshoot's cause, looked for
    python scripts/contact_fidelity.py --start 0.01          # the slide on the wall alone
    python scripts/contact_fidelity.py --friction-damping 1
    python scripts/contact_fidelity.py --normal-damping 320    # the pairs' normal damping
    python scripts/contact_fidelity.py --trace 0.35 3 0.1      # one slide, step by step

The last line sums the slides up: how many leave the bound of max(20%, 1 N) in a physics step
(and how many, in how many steps, after the first 20 ms compared: the steady slide), the largest
steps, and the friction over ``mu N`` in the steps that slide with the contact closed
(the tip moving down at least half the slide's speed; the lowest step beside the mean).
"""

from __future__ import annotations

import argparse
import dataclasses
import sys

import mujoco
import numpy as np

from envs.tasks.peg_in_hole import PegInHoleEnv
from envs.tasks.peg_in_hole.config import VERSIONS
from envs.tasks.peg_in_hole.contact import set_pair_damping

SETTLE = 0.2  # s held pressed before the slide
SKIP = 0.03  # s of the slide's start not compared (the stick-slip transition)
END = 0.030  # m, the tip's depth when the slide ends (the hole is 35 mm deep)
START = 0.004  # m, the tip's depth when the slide starts (on the entry's fillet)
RIGID_WRIST_ARMATURE = 1000.0  # kg m^2 on the wrist's hinges: a wrist that cannot rock
TRACK = 20000.0  # N/m, the stiffness that drives the slide (along z) and holds y
EARLY = 0.02  # s, the compared slide's first part: the slide's start and the fillet behind it
BOUND_SHARE, BOUND_FLOOR = 0.2, 1.0  # a physics step's normal force: within max(20%, 1 N)


def rig_env(mu: float, clearance: float, physics_timestep: float = 0.003125) -> PegInHoleEnv:
    """The v4 env of a contact rig: the hole centred and untilted, the given clearance (m, per
    side) and coefficient, the robot's joint friction and the cable off (the rig's forces are the
    only ones)."""
    env = PegInHoleEnv(mode="scratch", task=VERSIONS["v4"], physics_timestep=physics_timestep)
    env.reset(seed=0)
    episode = dataclasses.replace(
        env.episode,
        hole_position=np.zeros(3),
        hole_tilt=np.zeros(2),
        clearance=clearance,
        friction_coefficient=mu,
    )
    env.task.apply(episode)
    env.robot.set_joint_friction(0.0)
    env.data.xfrc_applied[:] = 0.0
    return env


def pressed_peg(
    mu: float,
    press: float,
    physics_timestep: float = 0.003125,
    start: float = START,
    rigid_wrist: bool = False,
    friction_damping: float | None = None,
    normal_damping: float | None = None,
) -> tuple[PegInHoleEnv, list[int]]:
    """A v4 env whose peg is ``start`` deep in a centred, untilted hole (0.25 mm clearance), its
    tip pressed with ``press`` (N) against the +x wall by actuator k1; k2 and k3 hold y and z.
    The alternatives that look for the overshoot's cause: ``rigid_wrist`` (the wrist's hinges
    given a large armature), ``friction_damping`` (the pairs' ``B_t``, ``solreffriction``'s
    second number negated; the task's is 5) and ``normal_damping`` (``solref``'s; 160)."""
    env = rig_env(mu, 0.25e-3, physics_timestep)
    model, data = env.model, env.data
    if rigid_wrist:
        for name in ("rx", "ry", "rz"):
            joint = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)
            model.dof_armature[model.jnt_dofadr[joint]] = RIGID_WRIST_ARMATURE
    set_pair_damping(model, normal=normal_damping, friction=friction_damping)
    tip = env.robot.tip.copy()
    for axis, target in zip("xyz", (0.1e-3, 0.0, -start), strict=True):
        joint = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, axis)
        data.qpos[model.jnt_qposadr[joint]] += target - tip["xyz".index(axis)]
    data.qvel[:] = 0.0
    actuators = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, f"k{i}") for i in (1, 2, 3)]
    damping = 2.0 * np.sqrt(TRACK * 1.2)
    for axis, actuator in enumerate(actuators):
        model.actuator_gear[actuator] = 0.0
        model.actuator_gear[actuator, axis] = 1.0
        model.actuator_gainprm[actuator, 0] = TRACK
        model.actuator_biasprm[actuator, :3] = [0.0, -TRACK, -damping]
    model.actuator_gainprm[actuators[0], 0] = 0.0
    model.actuator_biasprm[actuators[0], :3] = [press, 0.0, -5.0]
    data.ctrl[actuators[1]], data.ctrl[actuators[2]] = 0.0, -start
    mujoco.mj_forward(model, data)
    for _ in range(int(SETTLE / model.opt.timestep)):
        mujoco.mj_step(model, data)
    return env, actuators


def slide(
    mu: float, press: float, speed: float, physics_timestep: float = 0.003125, trace=None, **rig
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per physics step while sliding down at ``speed`` from ``rig["start"]`` to END: the summed
    normal force and the friction force (N), and whether the step slides (the tip moving down at
    least half the slide's speed). ``rig``: ``pressed_peg``'s alternatives; ``trace(step, env)``,
    if given, sees every step."""
    env, actuators = pressed_peg(mu, press, physics_timestep, **rig)
    model, data, dt = env.model, env.data, env.model.opt.timestep
    z_dof = model.jnt_dofadr[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, "z")]
    start = rig.get("start", START)
    normals, frictions, sliding = [], [], []
    for k in range(int((END - start) / speed / dt)):
        data.ctrl[actuators[2]] = -start - speed * k * dt
        mujoco.mj_step(model, data)
        normal, use = env.task.contact_load()
        normals.append(normal)
        frictions.append(use * mu * normal)
        sliding.append(data.qvel[z_dof] < -0.5 * speed)
        if trace is not None:
            trace(k, env)
    skip = int(SKIP / dt)
    return np.array(normals[skip:]), np.array(frictions[skip:]), np.array(sliding[skip:])


def print_trace(step: int, env: PegInHoleEnv) -> None:
    """One physics step of a slide: the summed normal force, the tip's distance from the hole's
    axis towards the pressed wall and its speed there, and the deepest penetration."""
    model, data = env.model, env.data
    x_dof = model.jnt_dofadr[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, "x")]
    normal, _ = env.task.contact_load()
    deepest = -min((data.contact[i].dist for i in range(data.ncon)), default=0.0)
    print(
        f"| {step} | {1e3 * step * model.opt.timestep:.1f} | {normal:.2f} "
        f"| {1e6 * env.robot.tip[0]:.1f} | {1e3 * data.qvel[x_dof]:+.2f} "
        f"| {1e6 * deepest:.1f} | {data.ncon} |"
    )


def creep(mu: float, press: float, share: float, seconds: float = 0.5) -> tuple[float, float]:
    """Pressed with ``press`` against the +x wall, the peg pushed along the wall (+y, a direction
    with no fillet: the contacts' normals are across it) by ``share`` of ``mu N``: its creep over
    the last half of ``seconds`` (m/s) and how far it moved in all (m; the +y wall is 0.25-0.3 mm
    away, where a sliding peg stops)."""
    env, actuators = pressed_peg(mu, press)
    model, data = env.model, env.data
    model.actuator_gainprm[actuators[1], 0] = 0.0
    model.actuator_biasprm[actuators[1], :3] = [share * mu * press, 0.0, 0.0]
    start = env.robot.tip[1]
    steps = int(seconds / model.opt.timestep)
    y = []
    for _ in range(steps):
        mujoco.mj_step(model, data)
        y.append(env.robot.tip[1])
    half = seconds - (steps // 2 + 1) * model.opt.timestep  # s from y[steps // 2] to y[-1]
    return (y[-1] - y[steps // 2]) / half, y[-1] - start


def outside_bound(normals: np.ndarray, press: float) -> int:
    """The physics steps whose summed normal force leaves the press by more than max(20%, 1 N)."""
    return int((np.abs(normals - press) > max(BOUND_SHARE * press, BOUND_FLOOR)).sum())


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--physics-timestep", type=float, default=0.003125, help="s")
    parser.add_argument(
        "--start", type=float, default=START, help="m, the slide's first depth (0.01: the wall)"
    )
    parser.add_argument("--rigid-wrist", action="store_true", help="a wrist that cannot rock")
    parser.add_argument(
        "--friction-damping", type=float, default=None, help="the pairs' B_t (the task's: 5)"
    )
    parser.add_argument(
        "--normal-damping", type=float, default=None, help="the pairs' normal damping (160)"
    )
    parser.add_argument(
        "--trace",
        type=float,
        nargs=3,
        metavar=("MU", "PRESS", "SPEED"),
        help="print one slide step by step instead of the grid",
    )
    args = parser.parse_args(argv)
    if not 0.0 < args.start < END:
        parser.error(f"--start must lie in (0, {END}) m, got {args.start}")
    for flag in ("friction_damping", "normal_damping"):
        value = getattr(args, flag)
        if value is not None and not value >= 0.0:
            parser.error(f"--{flag.replace('_', '-')} must be >= 0, got {value}")
    rig = {
        "start": args.start,
        "rigid_wrist": args.rigid_wrist,
        "friction_damping": args.friction_damping,
        "normal_damping": args.normal_damping,
    }
    if args.trace is not None:
        mu, press, speed = args.trace
        if not (mu >= 0.0 and press > 0.0 and speed > 0.0):
            parser.error(f"--trace needs MU >= 0, PRESS > 0 and SPEED > 0, got {args.trace}")
        print(
            "| step | t (ms) | normal (N) | tip x (um) | tip vx (mm/s) | deepest (um) | contacts |"
        )
        print("|---|---|---|---|---|---|---|")
        slide(mu, press, speed, args.physics_timestep, trace=print_trace, **rig)
        return 0
    print(
        "| mu | press (N) | speed (m/s) | mean normal | largest step above the press "
        "| largest step below | steps open | friction / (mu N), sliding (lowest step) |"
    )
    print("|---|---|---|---|---|---|---|---|")
    outside, above, ratios = 0, 0.0, []
    late_slides, late_steps, steps = 0, 0, 0  # after each slide's first EARLY s compared
    early = int(EARLY / args.physics_timestep)
    for mu in (0.1, 0.35, 0.6):
        for press in (3.0, 10.0):
            for speed in (0.05, 0.1, 0.2):
                normals, frictions, sliding = slide(mu, press, speed, args.physics_timestep, **rig)
                mean = normals.mean()
                held = sliding & (normals > 0.0)  # sliding with the contact closed
                ratio = frictions[held] / (mu * normals[held])
                outside += outside_bound(normals, press) > 0
                late = outside_bound(normals[early:], press)
                late_slides, late_steps = late_slides + (late > 0), late_steps + late
                steps += len(normals) - early
                above = max(above, normals.max() - press)
                ratios.append(ratio)
                print(
                    f"| {mu} | {press:g} | {speed} | {mean:.3f} ({100 * (mean / press - 1):+.1f}%) "
                    f"| {normals.max() - press:+.2f} N | {normals.min() - press:+.2f} N "
                    f"| {int((normals < 0.5 * press).sum())}/"
                    f"{len(normals)} | {ratio.mean():.3f} ({ratio.min():.3f}) |",
                    flush=True,
                )
    ratios = np.concatenate(ratios)
    print(
        f"\nslides outside max(20%, 1 N) in a physics step: {outside} of 18 (after their first "
        f"{1e3 * EARLY:.0f} ms compared: {late_slides}, in {late_steps} of {steps} steps); the "
        f"largest step above the press {above:+.2f} N; friction / (mu N) in the sliding steps: "
        f"mean {ratios.mean():.3f}, lowest {ratios.min():.3f}"
    )
    print("\n| mu | push along the wall | creep, last 0.25 s | moved in 0.5 s |")
    print("|---|---|---|---|")
    for mu in (0.1, 0.35, 0.6):
        for share in (0.5, 0.9, 1.1, 1.5):
            rate, moved = creep(mu, 5.0, share)
            print(f"| {mu} | {share} mu N | {1e3 * rate:+.4f} mm/s | {1e3 * moved:.3f} mm |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
