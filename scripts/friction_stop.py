"""A slide let go: how far PegInHole-v4's friction lets a sliding peg run once nothing drives it,
against Coulomb's friction on the same rig. The rig of ``scripts/contact_fidelity.py``: the floating
peg pressed against the +x wall of a centred hole (on the wall, 10 mm deep, past the fillet) and
slid down at a speed by a stiff tracking; then the tracking is let go and the peg runs on until
friction stops it. The reference: the same run with the pairs' friction off and Coulomb's applied
explicitly instead, ``mu N`` at the tip against its motion until the peg first stops (N the
contacts' summed normal force of the step before). Prints, per coefficient and speed, how far the
peg runs in each and their ratio (1: Coulomb's).

    python scripts/friction_stop.py
    python scripts/friction_stop.py --friction-damping 50   # the friction rows' damping raised
    python scripts/friction_stop.py --physics-timestep 0.001
    python scripts/friction_stop.py --task-episodes 100   # and the task's own sliding contacts
    python scripts/friction_stop.py --coulomb-stop   # v4 with Coulomb's stop (coulomb_pass.py)

``--task-episodes N`` also tables the task's own contacts (``v4``, the expert and the pure model on
N calibration episodes, every physics step): of those that carry load and slide, the share whose
friction against the slip is at ``mu N`` (Coulomb's), under it, or along the slip.

Why it matters: a jam is friction stopping the peg. MuJoCo's friction rows have damping only
(``solreffriction``'s), so below the friction cone their force is what decelerates the slip at
about ``B_t`` times its speed, not ``mu N`` (``B_t`` about twice that damping, 10 1/s at the
task's 5, measured): with ``v4``'s small damping (chosen so that a
sliding contact keeps its normal force, docs/friction.md) a peg let go runs on farther than
Coulomb's friction lets it.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys

import mujoco
import numpy as np

import envs
from agents.evaluation import evaluation_seeds, run_episode
from agents.stiffness_choices import MapEntry, policy_factory
from envs.robots import ROBOTS
from envs.tasks.peg_in_hole.config import VERSIONS
from envs.tasks.peg_in_hole.contact import PEG_BODY
from envs.tasks.peg_in_hole.task import PhysicsOutcome
from scripts.contact_fidelity import (
    add_coulomb_stop_argument,
    add_friction_damping_argument,
    peg_contact_slips,
    physics_step,
    pressed_peg,
    tip_velocity,
)
from train.stored import DEFAULT_ROBOT

START = 0.01  # m, the tip's depth when the slide starts: on the wall, past the 3 mm fillet
DRIVEN = 0.05  # s of the driven slide before it is let go (the speed reached in about 30 ms)
RUN = 1.0  # s after it is let go at most (every run here stops within 0.75 s)
STOPPED = 1e-4  # m/s: the peg has stopped
SLIDING = 2e-3  # m/s: a contact point's slip that counts as sliding, in the task's episodes
LOAD = 0.5  # N: a contact that carries load
COULOMB = 0.95  # a sliding contact's friction at mu N, to within 5%
ENTRIES = (MapEntry("expert", "expert"), MapEntry("pure model", "prior", mode="residual"))
MUS, SPEEDS = (0.1, 0.35, 0.6), (0.02, 0.05, 0.1)  # 0.1 m/s ends 25 mm deep of 35
PRESS = 5.0  # N


def let_go(
    mu: float,
    speed: float,
    coulomb: bool = False,
    physics_timestep: float = 0.003125,
    friction_damping: float | None = None,
    coulomb_stop: bool = False,
) -> tuple[float, float]:
    """Slide the pressed peg down at ``speed`` for ``DRIVEN`` s, let it go and return its speed
    then (m/s, down) and how far it runs (m) before it first stops (or in ``RUN`` s); with
    ``coulomb`` the pairs' friction is off and ``mu N`` is applied at the tip against its motion
    instead; ``coulomb_stop``: the task's contact with Coulomb's stop (``coulomb_pass``)."""
    env, actuators = pressed_peg(
        0.0 if coulomb else mu,
        PRESS,
        physics_timestep,
        start=START,
        friction_damping=friction_damping,
        coulomb_stop=coulomb_stop,
    )
    model, data = env.model, env.data
    step = physics_step(env)
    dt = model.opt.timestep
    peg = model.body(PEG_BODY).id
    for k in range(int(round(DRIVEN / dt))):
        data.ctrl[actuators[2]] = -START - speed * (k + 1) * dt
        step(model, data)
    model.actuator_gainprm[actuators[2], 0] = 0.0  # let go: k3 applies nothing
    model.actuator_biasprm[actuators[2], :3] = 0.0
    start, released = env.robot.tip[2], -tip_velocity(env)[2]
    for _ in range(int(round(RUN / dt))):
        if coulomb:  # Coulomb's friction at the tip, against its motion, until it stops
            normal, _ = env.task.contact_load()
            data.qfrc_applied[:] = 0.0
            force = np.array([0.0, 0.0, mu * normal])  # the peg runs down (-z)
            mujoco.mj_applyFT(
                model, data, force, np.zeros(3), env.robot.tip, peg, data.qfrc_applied
            )
        step(model, data)
        if tip_velocity(env)[2] > -STOPPED:
            break
    return released, start - env.robot.tip[2]


def record_every_physics_step(task, record) -> None:
    """Make ``task.advance`` (``PegInHoleTask``'s, one control step's physics) run its physics steps
    one at a time and call ``record()`` after each, its outcome as the whole step's: the same
    episodes (tested), seen at every physics step instead of at the control step's end."""
    whole_step = task.advance

    def advance(nstep: int, *args) -> PhysicsOutcome:
        steps = []
        for _ in range(nstep):
            steps.append(whole_step(1, *args))
            record()
            if steps[-1].success or steps[-1].failure is not None:
                break
        last = steps[-1]
        return PhysicsOutcome(
            peak_force=max(step.peak_force for step in steps),
            peak_lateral=max(step.peak_lateral for step in steps),
            peak_normal=max(step.peak_normal for step in steps),
            success=last.success,
            failure=last.failure,
            substeps=sum(step.substeps for step in steps),
            depth=last.depth,
            saturated_substeps=sum(step.saturated_substeps for step in steps),
        )

    task.advance = advance


def sliding_contacts(
    entry: MapEntry, robot: str, episodes: int, coulomb_stop: bool = False
) -> np.ndarray:
    """The task's own episodes (``v4``, calibration seeds): at every physics step, each contact of
    the peg that carries over ``LOAD`` and slips faster than ``SLIDING`` at its point, its friction
    against its slip over ``mu N`` (Coulomb's: 1 for every such contact; negative: the friction
    pushes the peg along its slip). ``coulomb_stop``: ``v4`` with Coulomb's stop."""
    task = dataclasses.replace(VERSIONS["v4"], coulomb_stop=coulomb_stop)
    env = envs.make(mode=entry.mode, robot=robot, task=task)
    policy, unwrapped, ratios = policy_factory(entry)(env), env.unwrapped, []

    def record() -> None:
        mu = unwrapped.episode.friction_coefficient
        ratios.extend(
            against / (mu * normal)
            for normal, against, speed in peg_contact_slips(unwrapped)
            if normal > LOAD and speed >= SLIDING
        )

    record_every_physics_step(unwrapped.task, record)
    try:
        for seed in evaluation_seeds(episodes, "calibration"):
            run_episode(env, policy, seed)
    finally:
        env.close()
    return np.array(ratios)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--physics-timestep", type=float, default=0.003125, help="s")
    add_friction_damping_argument(parser)
    add_coulomb_stop_argument(parser)
    parser.add_argument(
        "--task-episodes", type=int, default=0, help="also the task's sliding contacts (episodes)"
    )
    parser.add_argument("--robot", default=DEFAULT_ROBOT, choices=sorted(ROBOTS))
    args = parser.parse_args(argv)
    if args.task_episodes < 0:
        parser.error(f"--task-episodes must be >= 0, got {args.task_episodes}")
    if not args.physics_timestep > 0:
        parser.error(f"--physics-timestep must be positive, got {args.physics_timestep}")
    print(
        "| mu | slide (m/s) | speed let go (m/s) | runs on, the contact (mm) "
        "| runs on, Coulomb's (mm) | ratio |"
    )
    print("|---|---|---|---|---|---|")
    for mu in MUS:
        for speed in SPEEDS:
            released, ran = let_go(
                mu, speed, False, args.physics_timestep, args.friction_damping, args.coulomb_stop
            )
            _, reference = let_go(mu, speed, True, args.physics_timestep)
            print(
                f"| {mu} | {speed} | {released:.3f} | {1e3 * ran:.2f} | {1e3 * reference:.2f} "
                f"| {ran / reference:.2f} |",
                flush=True,
            )
    if args.task_episodes:
        print(
            f"\nThe task's own sliding contacts ({args.robot}, {args.task_episodes} calibration "
            "episodes, every physics step; over 0.5 N, slipping over 2 mm/s):\n"
        )
        print(
            "| policy | sliding contacts | friction against the slip at mu N (within 5%) "
            "| under it, against the slip | along the slip | median, all |"
        )
        print("|---|---|---|---|---|---|")
        for entry in ENTRIES:
            ratios = sliding_contacts(entry, args.robot, args.task_episodes, args.coulomb_stop)
            coulomb, along = ratios >= COULOMB, ratios < 0.0
            print(
                f"| {entry.name} | {len(ratios)} | {np.mean(coulomb):.0%} "
                f"| {np.mean(~coulomb & ~along):.0%} | {np.mean(along):.0%} "
                f"| {np.median(ratios):.2f} mu N |",
                flush=True,
            )
    return 0


if __name__ == "__main__":
    sys.exit(main())
