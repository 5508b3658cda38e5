"""PegInHole-v4's contact fidelity on the env's own model: a peg pressed against a wall of the hole
with a known force and slid down it, through the env's compiled model with its actuators set
directly (no controller, no cable, no joint friction). Prints, per coefficient, press and speed,
the summed normal force (mean, largest overshoot and undershoot in one physics step, steps with
the contact open, the last step outside the bound) and the friction over ``mu N``; then,
pressed with 5 N, the peg pushed along the wall at a share of ``mu N``: its creep.
``tests/test_friction.py`` checks the same runs.

    python scripts/contact_fidelity.py
    python scripts/contact_fidelity.py --physics-timestep 0.0015625
    python scripts/contact_fidelity.py --rigid-wrist         # the overshoot's cause, looked for
    python scripts/contact_fidelity.py --start 0.01          # the slide on the wall alone
    python scripts/contact_fidelity.py --friction-damping 1
    python scripts/contact_fidelity.py --normal-damping 320    # the pairs' normal damping
    python scripts/contact_fidelity.py --impedance 0.3         # the pairs' solimp
    python scripts/contact_fidelity.py --trace 0.35 3 0.1      # one slide, step by step
    python scripts/contact_fidelity.py --end 0.0345            # a longer slide
    python scripts/contact_fidelity.py --ramp 0.05             # the speed reached over 50 ms
    python scripts/contact_fidelity.py --ramp 0.09 --physics-timestep 0.001  # sliding at 1 ms
    python scripts/contact_fidelity.py --coulomb-stop          # with Coulomb's stop

The summary line: how many slides leave the bound of max(20%, 1 N) in a physics step after the
first 30 ms (and counting those too), the last such step's time, the steps outside at 0.1-0.2
m/s, the largest step, and the friction against the slip over ``mu N`` in the steps that slide
with the contact closed (the tip moving down at least half the slide's speed; the friction
measured per contact against the peg's slip there, so that friction pushing the peg on reads
negative; the lowest step beside the mean). The variants apply to the creep too.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys

import mujoco
import numpy as np

from envs.tasks.peg_in_hole import PegInHoleEnv, coulomb_pass
from envs.tasks.peg_in_hole.config import VERSIONS
from envs.tasks.peg_in_hole.contact import PEG_BODY, check_pair_contact, set_pair_contact

SETTLE = 0.2  # s held pressed before the slide
SKIP = 0.03  # s of the slide's start not compared (the breakaway and the acceleration)
END = 0.030  # m, the tip's depth when the slide ends (the hole is 35 mm deep)
START = 0.004  # m, the tip's depth when the slide starts (on the entry's fillet)
RIGID_WRIST_ARMATURE = 1000.0  # kg m^2 on the wrist's hinges: a wrist that cannot rock
TRACK = 20000.0  # N/m, the stiffness that drives the slide (along z) and holds y
DEEPEST = 0.0345  # m, the deepest a slide may end (the hole's bottom at 35 mm)
BOUND_SHARE, BOUND_FLOOR = 0.2, 1.0  # a physics step's normal force: within max(20%, 1 N)
MUS, PRESSES, SPEEDS = (0.1, 0.35, 0.6), (3.0, 10.0), (0.05, 0.1, 0.2)  # the slides' grid


def friction_damping(text: str) -> float:
    """``--friction-damping``'s value, refused (naming it) where ``set_pair_contact`` cannot
    take it."""
    value = float(text)
    try:
        check_pair_contact(friction_damping=value)
    except ValueError as error:
        raise argparse.ArgumentTypeError(str(error)) from None
    return value


def add_friction_damping_argument(parser: argparse.ArgumentParser) -> None:
    """``--friction-damping``, the pairs' friction rows' damping (a diagnostic of the rigs that
    build on this one; ``None``: the task's)."""
    parser.add_argument(
        "--friction-damping",
        type=friction_damping,
        default=None,
        help="the pairs' friction rows' damping, solreffriction's (the task's: 5; the rate B_t "
        "at which they brake a slowing slide about twice it, 1/s)",
    )


def add_coulomb_stop_argument(parser: argparse.ArgumentParser) -> None:
    """``--coulomb-stop``: the rig on ``v4`` with Coulomb's contact (``TaskConfig.coulomb_stop``,
    each contact's rows re-solved after MuJoCo's solver; a diagnostic of the rigs that build on
    this one)."""
    parser.add_argument(
        "--coulomb-stop",
        action="store_true",
        help="v4 with Coulomb's contact: each contact's normal row re-solved on its own after "
        "MuJoCo's solver and its friction on that normal's cone, so that a slip stops as "
        "Coulomb's friction stops it and a slide does not push the contact open (coulomb_pass.py)",
    )


def rig_env(
    mu: float, clearance: float, physics_timestep: float = 0.003125, coulomb_stop: bool = False
) -> PegInHoleEnv:
    """The v4 env of a contact rig: the hole centred and untilted, the given clearance (m, per
    side) and coefficient, the robot's joint friction and the cable off (the rig's forces are the
    only ones); ``coulomb_stop``: with Coulomb's stop (step it with ``physics_step``)."""
    task = dataclasses.replace(VERSIONS["v4"], coulomb_stop=coulomb_stop)
    env = PegInHoleEnv(mode="scratch", task=task, physics_timestep=physics_timestep)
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


def physics_step(env: PegInHoleEnv):
    """The physics step a rig takes on ``env``: ``coulomb_pass.coulomb_step`` where its task has
    Coulomb's stop, else ``mj_step`` (either takes ``(model, data)``)."""
    return coulomb_pass.coulomb_step if env.task_config.coulomb_stop else mujoco.mj_step


def pressed_peg(
    mu: float,
    press: float,
    physics_timestep: float = 0.003125,
    start: float = START,
    rigid_wrist: bool = False,
    friction_damping: float | None = None,
    normal_damping: float | None = None,
    impedance: float | None = None,
    coulomb_stop: bool = False,
) -> tuple[PegInHoleEnv, list[int]]:
    """A v4 env whose peg is ``start`` deep in a centred, untilted hole (0.25 mm clearance), its
    tip pressed with ``press`` (N) against the +x wall by actuator k1; k2 and k3 hold y and z.
    The alternatives that look for the overshoot's cause: ``rigid_wrist`` (the wrist's hinges
    given a large armature), ``friction_damping`` (the pairs' friction rows' damping,
    ``solreffriction``'s second number negated; the task's is 5), ``normal_damping``
    (``solref``'s; 160), ``impedance`` (``solimp``'s constant; 0.5) and ``coulomb_stop``
    (``rig_env``'s)."""
    env = rig_env(mu, 0.25e-3, physics_timestep, coulomb_stop)
    model, data = env.model, env.data
    if rigid_wrist:
        for name in ("rx", "ry", "rz"):
            joint = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)
            model.dof_armature[model.jnt_dofadr[joint]] = RIGID_WRIST_ARMATURE
    set_pair_contact(model, normal_damping, friction_damping, impedance)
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
    step = physics_step(env)
    for _ in range(int(SETTLE / model.opt.timestep)):
        step(model, data)
    return env, actuators


@dataclasses.dataclass(frozen=True)
class Slide:
    """One slide, per physics step from the reference's first move to the slide's end."""

    time: np.ndarray  # s since the reference started moving
    normal: np.ndarray  # the summed normal force (N)
    friction: np.ndarray  # the friction against the tip's slip (N; negative: along the slip)
    sliding: np.ndarray  # the tip moving down at least half the slide's speed, the contact closed
    skip: int  # the first steps, not compared with the press (the slide's start)

    @property
    def compared(self) -> np.ndarray:
        """The steps compared with the press."""
        return np.arange(len(self.time)) >= self.skip

    def friction_ratio(self, mu: float) -> np.ndarray:
        """The friction against the slip over ``mu N`` in the compared steps that slide."""
        held = self.compared & self.sliding
        return self.friction[held] / (mu * self.normal[held])


def tip_velocity(env: PegInHoleEnv) -> np.ndarray:
    """The peg's velocity at its tip (world frame, m/s; the hinges' turn included)."""
    velocity = np.zeros(6)
    mujoco.mj_objectVelocity(
        env.model, env.data, mujoco.mjtObj.mjOBJ_SITE, env.robot.tcp_id, velocity, 0
    )
    return velocity[3:]


def peg_contact_slips(env: PegInHoleEnv) -> list[tuple[float, float, float]]:
    """Each contact of the peg: its normal force (N), its friction on the peg along minus its
    slip there (N: ``mu N`` for a Coulomb contact that slides, less where it sticks, negative
    where it pushes the peg on) and its slip speed (m/s; 0 and no friction term: not slipping)."""
    model, data = env.model, env.data
    peg = model.body(PEG_BODY).id
    jacobian = np.zeros((3, model.nv))
    force = np.zeros(6)
    contacts = []
    for i in range(data.ncon):
        contact = data.contact[i]
        bodies = model.geom_bodyid[contact.geom1], model.geom_bodyid[contact.geom2]
        if peg not in bodies:
            continue
        mujoco.mj_contactForce(model, data, i, force)  # on geom2, in the contact frame
        frame = contact.frame.reshape(3, 3)
        mujoco.mj_jac(model, data, jacobian, None, contact.pos, peg)
        velocity = jacobian @ data.qvel  # the peg's point at the contact (the part stands still)
        slip = velocity - (velocity @ frame[0]) * frame[0]
        speed = float(np.linalg.norm(slip))
        against = 0.0
        if speed >= 1e-9:
            on_peg = frame[1:].T @ force[1:3]  # the tangential part, in the world frame
            if bodies[0] == peg:
                on_peg = -on_peg
            against = -float(on_peg @ slip) / speed
        contacts.append((float(force[0]), against, speed))
    return contacts


def friction_against_slip(env: PegInHoleEnv) -> float:
    """The contacts' friction on the peg along minus its slip at each contact (N): ``mu N`` for a
    Coulomb contact that slides, less where it sticks, negative where it pushes the peg on."""
    return sum(against for _, against, _ in peg_contact_slips(env))


def slide(
    mu: float,
    press: float,
    speed: float,
    physics_timestep: float = 0.003125,
    trace=None,
    end: float = END,
    ramp: float = 0.0,
    **rig,
) -> Slide:
    """Slide the pressed peg down at ``speed`` from ``rig["start"]`` to ``end`` (m), the
    reference's speed reached at once or, with ``ramp`` (s), at a constant acceleration over it;
    compared from SKIP after it. ``rig``: ``pressed_peg``'s alternatives; ``trace(step, env)``, if
    given, sees every step."""
    env, actuators = pressed_peg(mu, press, physics_timestep, **rig)
    model, data, dt = env.model, env.data, env.model.opt.timestep
    step = physics_step(env)
    start = rig.get("start", START)
    normals, frictions, sliding = [], [], []
    steps = int(((end - start) / speed + ramp / 2) / dt)
    for k in range(steps):
        t = k * dt
        travel = speed * (t * t / (2 * ramp) if t < ramp else t - ramp / 2)
        data.ctrl[actuators[2]] = -start - travel
        step(model, data)
        normal, _ = env.task.contact_load()
        normals.append(normal)
        frictions.append(friction_against_slip(env))
        sliding.append(tip_velocity(env)[2] < -0.5 * speed and normal > 0.0)
        if trace is not None:
            trace(k, env)
    skip = int((ramp + SKIP) / dt + 1e-9)
    return Slide(
        np.arange(steps) * dt, np.array(normals), np.array(frictions), np.array(sliding), skip
    )


def print_trace(step: int, env: PegInHoleEnv) -> None:
    """One physics step of a slide: the summed normal force, the tip's distance from the hole's
    axis towards the pressed wall and its speed there, and the deepest penetration."""
    model, data = env.model, env.data
    normal, _ = env.task.contact_load()
    deepest = -min((data.contact[i].dist for i in range(data.ncon)), default=0.0)
    print(
        f"| {step} | {1e3 * step * model.opt.timestep:.1f} | {normal:.2f} "
        f"| {1e6 * env.robot.tip[0]:.1f} | {1e3 * tip_velocity(env)[0]:+.2f} "
        f"| {1e6 * deepest:.1f} | {data.ncon} |"
    )


def creep(
    mu: float,
    press: float,
    share: float,
    seconds: float = 0.5,
    physics_timestep: float = 0.003125,
    **rig,
) -> tuple[float, float]:
    """Pressed with ``press`` against the +x wall, the peg pushed along the wall (+y, a direction
    with no fillet: the contacts' normals are across it) by ``share`` of ``mu N``: its creep over
    the last half of ``seconds`` (m/s) and how far it moved in all (m; the +y wall is 0.25-0.3 mm
    away, where a sliding peg stops). ``rig``: ``pressed_peg``'s alternatives."""
    env, actuators = pressed_peg(mu, press, physics_timestep, **rig)
    model, data = env.model, env.data
    model.actuator_gainprm[actuators[1], 0] = 0.0
    model.actuator_biasprm[actuators[1], :3] = [share * mu * press, 0.0, 0.0]
    start, step = env.robot.tip[1], physics_step(env)
    steps = int(seconds / model.opt.timestep)
    y = []
    for _ in range(steps):
        step(model, data)
        y.append(env.robot.tip[1])
    half = seconds - (steps // 2 + 1) * model.opt.timestep  # s from y[steps // 2] to y[-1]
    return (y[-1] - y[steps // 2]) / half, y[-1] - start


def outside_bound(normals: np.ndarray, press: float) -> np.ndarray:
    """The physics steps whose summed normal force leaves the press by more than max(20%, 1 N)."""
    return np.abs(normals - press) > max(BOUND_SHARE * press, BOUND_FLOOR)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--physics-timestep", type=float, default=0.003125, help="s")
    parser.add_argument(
        "--start", type=float, default=START, help="m, the slide's first depth (0.01: the wall)"
    )
    parser.add_argument("--end", type=float, default=END, help="m, the slide's last depth")
    parser.add_argument(
        "--ramp", type=float, default=0.0, help="s over which the slide reaches its speed"
    )
    parser.add_argument("--rigid-wrist", action="store_true", help="a wrist that cannot rock")
    add_friction_damping_argument(parser)
    parser.add_argument(
        "--normal-damping", type=float, default=None, help="the pairs' normal damping (160)"
    )
    parser.add_argument("--impedance", type=float, default=None, help="the pairs' solimp (0.5)")
    add_coulomb_stop_argument(parser)
    parser.add_argument("--mu", type=float, nargs="+", default=list(MUS), help="the grid's mu")
    parser.add_argument(
        "--press", type=float, nargs="+", default=list(PRESSES), help="the grid's presses (N)"
    )
    parser.add_argument(
        "--speed", type=float, nargs="+", default=list(SPEEDS), help="the grid's speeds (m/s)"
    )
    parser.add_argument(
        "--trace",
        type=float,
        nargs=3,
        metavar=("MU", "PRESS", "SPEED"),
        help="print one slide step by step instead of the grid",
    )
    args = parser.parse_args(argv)
    if not 0.0 < args.start < args.end <= DEEPEST:
        parser.error(
            f"--start and --end must satisfy 0 < start < end <= {DEEPEST} m, "
            f"got {args.start} and {args.end}"
        )
    for name in ("mu", "press", "speed"):
        values = getattr(args, name)
        if not all(v >= 0.0 if name == "mu" else v > 0.0 for v in values):
            parser.error(f"--{name} must be {'>= 0' if name == 'mu' else 'positive'}, got {values}")
    slides = len(args.mu) * len(args.press) * len(args.speed)
    if not 0.0 <= args.ramp < 0.1:
        parser.error(f"--ramp must lie in [0, 0.1) s, got {args.ramp}")
    try:
        check_pair_contact(args.normal_damping, args.friction_damping, args.impedance)
    except ValueError as error:
        parser.error(str(error))
    contact = {  # pressed_peg's alternatives, for the slides and the creep
        "rigid_wrist": args.rigid_wrist,
        "friction_damping": args.friction_damping,
        "normal_damping": args.normal_damping,
        "impedance": args.impedance,
        "coulomb_stop": args.coulomb_stop,
    }
    rig = contact | {"start": args.start, "end": args.end, "ramp": args.ramp}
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
        "| largest step below | steps open | last step outside (ms) "
        "| friction against the slip / (mu N), sliding (lowest step) |"
    )
    print("|---|---|---|---|---|---|---|---|---|")
    outside, outside_all, above, last, ratios = 0, 0, 0.0, 0.0, []
    fast_outside, fast_steps = 0, 0
    for mu in args.mu:
        for press in args.press:
            for speed in args.speed:
                run = slide(mu, press, speed, args.physics_timestep, **rig)
                normals = run.normal[run.compared]
                bad = outside_bound(normals, press)
                outside += bad.any()
                outside_all += outside_bound(run.normal, press).any()
                if speed >= 0.1:
                    fast_outside, fast_steps = fast_outside + bad.sum(), fast_steps + len(bad)
                when = run.time[run.compared][bad].max() if bad.any() else None
                last = max(last, when or 0.0)
                above = max(above, normals.max() - press)
                ratio = run.friction_ratio(mu)
                ratios.append(ratio)
                mean = normals.mean()
                print(
                    f"| {mu} | {press:g} | {speed} | {mean:.3f} ({100 * (mean / press - 1):+.1f}%) "
                    f"| {normals.max() - press:+.2f} N | {normals.min() - press:+.2f} N "
                    f"| {int((normals < 0.5 * press).sum())}/{len(normals)} "
                    f"| {'-' if when is None else f'{1e3 * when:.0f}'} "
                    f"| {ratio.mean():.3f} ({ratio.min():.3f}) |",
                    flush=True,
                )
    ratios = np.concatenate(ratios)
    latest = (
        f"the last such step {1e3 * last:.0f} ms after the slide starts"
        if outside
        else "no such step after them"
    )
    print(
        f"\nslides outside max(20%, 1 N) in a physics step: {outside} of {slides} ({outside_all} "
        f"counting the first {1e3 * (SKIP + args.ramp):.0f} ms); {latest}; at 0.1-0.2 m/s "
        f"{fast_outside} of "
        f"{fast_steps} steps outside; the largest step above the press {above:+.2f} N; friction "
        f"against the slip / (mu N) in the sliding steps: mean {ratios.mean():.3f}, lowest "
        f"{ratios.min():.3f}, "
        f"{100 * np.mean(np.abs(ratios - 1.0) <= 0.05):.1f}% of them within 5%"
    )
    print("\n| mu | push along the wall | creep, last 0.25 s | moved in 0.5 s |")
    print("|---|---|---|---|")
    for mu in (0.1, 0.35, 0.6):
        for share in (0.5, 0.9, 1.1, 1.5):
            rate, moved = creep(mu, 5.0, share, 0.5, args.physics_timestep, **contact)
            print(f"| {mu} | {share} mu N | {1e3 * rate:+.4f} mm/s | {1e3 * moved:.3f} mm |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
