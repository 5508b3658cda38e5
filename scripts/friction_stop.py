"""A slide let go: how far PegInHole-v4's friction lets a sliding peg run once nothing drives it,
against Coulomb's friction on the same rig. The rig of ``scripts/contact_fidelity.py``: the floating
peg pressed against the +x wall of a centred hole (on the wall, 10 mm deep, past the fillet) and
slid down at a speed by a stiff tracking; then the tracking is let go and the peg runs on until
friction stops it. The reference: the same run with the pairs' friction off and Coulomb's applied
explicitly instead, ``mu N`` at the tip against its motion until the peg first stops (N the
contacts' summed normal force of the step before). Prints, per coefficient and speed, how far the
peg runs in each and their ratio (1: Coulomb's).

    python scripts/friction_stop.py
    python scripts/friction_stop.py --friction-damping 1000   # the pairs' B_t raised
    python scripts/friction_stop.py --physics-timestep 0.001

Why it matters: a jam is friction stopping the peg. MuJoCo's friction rows have damping only
(``solreffriction``'s ``B_t``), so below the friction cone their force is what decelerates the slip
at about ``B_t`` times its speed, not ``mu N``: with ``v4``'s small ``B_t`` (chosen so that a
sliding contact keeps its normal force, docs/friction.md) a peg let go runs on farther than
Coulomb's friction lets it.
"""

from __future__ import annotations

import argparse
import sys

import mujoco
import numpy as np

from envs.tasks.peg_in_hole.contact import check_pair_contact
from scripts.contact_fidelity import pressed_peg, tip_velocity

START = 0.01  # m, the tip's depth when the slide starts: on the wall, past the 3 mm fillet
DRIVEN = 0.05  # s of the driven slide before it is let go (the speed reached in about 30 ms)
RUN = 1.0  # s after it is let go at most (every run here stops within 0.75 s)
STOPPED = 1e-4  # m/s: the peg has stopped
MUS, SPEEDS = (0.1, 0.35, 0.6), (0.02, 0.05, 0.1)  # 0.1 m/s ends 25 mm deep of 35
PRESS = 5.0  # N


def let_go(
    mu: float,
    speed: float,
    coulomb: bool = False,
    physics_timestep: float = 0.003125,
    friction_damping: float | None = None,
) -> tuple[float, float]:
    """Slide the pressed peg down at ``speed`` for ``DRIVEN`` s, let it go and return its speed
    then (m/s, down) and how far it runs (m) before it first stops (or in ``RUN`` s); with
    ``coulomb`` the pairs' friction is off and ``mu N`` is applied at the tip against its motion
    instead."""
    env, actuators = pressed_peg(
        0.0 if coulomb else mu,
        PRESS,
        physics_timestep,
        start=START,
        friction_damping=friction_damping,
    )
    model, data = env.model, env.data
    dt = model.opt.timestep
    peg = model.body("peg").id
    for k in range(int(round(DRIVEN / dt))):
        data.ctrl[actuators[2]] = -START - speed * (k + 1) * dt
        mujoco.mj_step(model, data)
    model.actuator_gainprm[actuators[2], 0] = 0.0  # let go: k3 applies nothing
    model.actuator_biasprm[actuators[2], :3] = 0.0
    start, released = env.robot.tip[2], -tip_velocity(env)[2]
    for _ in range(int(round(RUN / dt))):
        normal, _ = env.task.contact_load()
        if coulomb:  # Coulomb's friction at the tip, against its motion, until it stops
            data.qfrc_applied[:] = 0.0
            force = np.array([0.0, 0.0, mu * normal])  # the peg runs down (-z)
            mujoco.mj_applyFT(
                model, data, force, np.zeros(3), env.robot.tip, peg, data.qfrc_applied
            )
        mujoco.mj_step(model, data)
        if tip_velocity(env)[2] > -STOPPED:
            break
    return released, start - env.robot.tip[2]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--physics-timestep", type=float, default=0.003125, help="s")
    parser.add_argument(
        "--friction-damping", type=float, default=None, help="the pairs' B_t (the task's: 5)"
    )
    args = parser.parse_args(argv)
    if not args.physics_timestep > 0:
        parser.error(f"--physics-timestep must be positive, got {args.physics_timestep}")
    try:
        check_pair_contact(friction_damping=args.friction_damping)
    except ValueError as error:
        parser.error(str(error))
    print(
        "| mu | slide (m/s) | speed let go (m/s) | runs on, the contact (mm) "
        "| runs on, Coulomb's (mm) | ratio |"
    )
    print("|---|---|---|---|---|---|")
    for mu in MUS:
        for speed in SPEEDS:
            released, ran = let_go(mu, speed, False, args.physics_timestep, args.friction_damping)
            _, reference = let_go(mu, speed, True, args.physics_timestep)
            print(
                f"| {mu} | {speed} | {released:.3f} | {1e3 * ran:.2f} | {1e3 * reference:.2f} "
                f"| {ran / reference:.2f} |",
                flush=True,
            )
    return 0


if __name__ == "__main__":
    sys.exit(main())
