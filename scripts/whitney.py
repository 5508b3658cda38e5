"""A tilted peg in PegInHole-v4's hole against Whitney's quasi-static conditions (Whitney, "Quasi-
static assembly of compliantly supported rigid parts", J. Dyn. Sys. Meas. Control 104, 1982), on
the env's own compiled model: its contacts, its hole, its peg. Per case (tilt, coefficient,
support), the floating peg starts tilted, its tip's corner on one wall just below the entry's
fillet (one-point contact), and is pushed down with a constant force; the case's outcome (insert:
the tip 20 mm deep; stall: short of it after ``--seconds``) is compared with the rigid analysis'
prediction. Prints the cases as a Markdown table and the count of matches.

    python scripts/whitney.py
    python scripts/whitney.py --physics-timestep 0.0015625
    python scripts/whitney.py --wall-stiffness 10     # a diagnostic: walls ten times as stiff

The rig (as ``scripts/contact_fidelity.py``'s): the env's v4 model with the hole centred and
untilted, the case's clearance and coefficient applied through ``env.task.apply``, joint friction
and the cable off, the impedance actuators re-purposed: k1 and k2 hold the tip's x and y (20 kN/m,
critically damped), k3 pushes down with a constant force P over a damping of P / (0.05 m/s) along
z (the free descent 0.05 m/s: quasi-static; the damping vanishes when the peg stops). The support
is the wrist hinge ry (its stiffness, its spring reference at the case's tilt) and k1's lateral
stiffness. The lateral spring acts at the tip (site tcp) and the hinge's spring is a pure couple,
so the support's stiffness about the tip is ``diag(K_x, K_theta)``: its compliance centre is the
tip, not the hinge 60 mm above it (``pos="0 0 0.06"`` in ``floating_peg.xml`` is where the peg
turns, not where it is compliant).

The rigid analysis (planar: a square peg tilted by theta about one axis; the peg's width d = 20 mm,
the hole's D = d + 2 clearance, Whitney's clearance ratio c = (D - d) / D; h the depth of the
peg's lower corner A below the wall's top, 3 mm down, where the entry's fillet meets the wall):

- Two-point contact: A on one wall, the peg's opposite face on the other wall's top corner B (the
  peg's box meets the wall's box there; a face tilted towards the wall touches that corner before
  the fillet above it): ``h_2 sin(theta) = D cos(theta) - d``, ``h_2 ~ (D - d) / theta`` (Whitney's
  ``l ~ c D / theta``). No two-point contact before the tip is 20 mm deep: insert.
- Wedging: at two-point contact the line from A to B makes the angle ``atan(s / d - theta)`` with
  A's normal and ``atan(s / d + theta)`` with B's (s: B's height above A along the peg, about
  h_2); if both are inside the friction cone ``atan(mu)`` (Whitney: ``l / D < mu``, i.e. ``theta
  > c / mu``), the two contact forces can balance each other along AB whatever the push: the peg
  can wedge. The rigid analysis says it can, not that it does; the prediction counts it a stall.
- Jamming: in two-point contact at depth h the tilt is forced, ``theta(h)`` from the equation
  above, so the support is deflected: a moment ``M = K_theta (theta_0 - theta(h))`` (theta_0 the
  support's tilt) and a lateral force ``F_x = K_x (x_ref - x_tip) = 0`` (the tip stays on A's
  wall, where it started). Sliding in, the wall's force on the peg at A is ``f_A (-1, mu)``
  (normal across the wall, friction up), B's ``f_B (e + mu u)`` (e the peg's width direction, u
  its axis); the lateral balance and the moments about the peg's bottom centre give f_A and f_B
  (theta -> 0: ``f_B = (M + mu r F_x) / l``, ``f_A = F_x + f_B``, r = d / 2, l = s), and the push
  moves the peg in while ``P >= mu f_A + f_B (sin(theta) + mu cos(theta))``. Where it is not, the
  peg jams: Whitney's two-point line ``M / (r P) + mu (1 + lambda) F_x / P = lambda``,
  ``lambda = l / (mu d)``, the jamming diagram's side. With ``F_x = 0`` the push needed is ``2 mu
  K_theta (theta_0 - (D - d) / l) / l``, largest, ``mu K_theta theta_0^2 / (2 (D - d))``, at ``l =
  2 h_2``: a stiff support that holds the tilt jams just past two-point contact; a compliant one (a
  few N m/rad) is turned towards the hole's axis by the contacts and inserts if P exceeds that.

The rigid analysis has rigid walls; the env's give way by about 7 um per newton of summed normal
force (the pairs' direct solref, ``envs/tasks/peg_in_hole/contact.py``; measured in the stiff
stalls), as much as the 0.2 mm of a 0.1 mm clearance at 30 N, so the table also gives each
case's largest summed normal force and the largest penetration per newton measured in a contact
(per pair of geoms).
"""

from __future__ import annotations

import argparse
import math
import sys
from dataclasses import dataclass

import mujoco
import numpy as np

from envs.tasks.peg_in_hole import PegInHoleEnv
from envs.tasks.peg_in_hole.config import HOLE_DEPTH, PEG_HALF_WIDTH, VERSIONS
from envs.tasks.peg_in_hole.contact import set_pair_contact
from scripts.contact_fidelity import (
    add_coulomb_stop_argument,
    add_friction_damping_argument,
    friction_against_slip,
    physics_step,
    rig_env,
    tip_velocity,
)

TRACK = 20000.0  # N/m, the lateral stiffness holding the tip's x and y
SPEED = 0.05  # m/s, the free descent (the push over a damping along z): quasi-static
START = 0.5e-3  # m, the lower corner's depth below the wall's top at the start
SUCCESS_DEPTH = VERSIONS["v4"].success_depth  # m, the tip's depth that counts as inserted
SLIDING_SPEED = 1e-3  # m/s down: a step that slides, where Coulomb's friction is mu N


@dataclass(frozen=True)
class Support:
    """The peg's support: the wrist's stiffness about the tilt axis and the lateral stiffness,
    both at the tip (the compliance centre)."""

    name: str
    wrist: float  # N m/rad, hinge ry
    lateral: float = TRACK  # N/m, actuator k1


STIFF = Support("stiff", 1000.0)
COMPLIANT = Support("compliant", 2.0)


@dataclass(frozen=True)
class Case:
    tilt: float  # rad, the support's (and the peg's starting) tilt
    clearance: float  # m, per side
    mu: float
    support: Support
    push: float = 15.0  # N, down

    @property
    def label(self) -> str:
        return (
            f"{self.support.name}, tilt {self.tilt:g}, clearance {1e3 * self.clearance:g} mm, "
            f"mu {self.mu:g}"
        )


@dataclass(frozen=True)
class Geometry:
    """The rig's lengths (m), read from the compiled model."""

    half_width: float  # the peg's, r = d / 2
    bottom: float  # the peg box's bottom above the tip (its rounded edges do not meet the walls)
    wall_top: float  # the wall's top below the part's top face, where the fillet ends

    def tip_depth(self, h: float, theta: float) -> float:
        """The tip's depth below the top face when the lower corner is ``h`` below the wall's
        top (the corner sits ``r sin(theta)`` above the bottom's centre)."""
        return h + self.wall_top + self.half_width * math.sin(theta) + self.bottom * math.cos(theta)


@dataclass(frozen=True)
class Prediction:
    outcome: str  # "insert" or "stall"
    reason: str
    two_point: float | None  # m, the tip's depth at two-point contact (None: not before 20 mm)


def geometry_of(env: PegInHoleEnv) -> Geometry:
    model = env.model
    name = mujoco.mj_name2id
    peg = name(model, mujoco.mjtObj.mjOBJ_GEOM, "peg")
    wall = name(model, mujoco.mjtObj.mjOBJ_GEOM, "wall_px")
    return Geometry(
        half_width=float(model.geom_size[peg, 0]),
        bottom=float(model.geom_pos[peg, 2] - model.geom_size[peg, 2]),
        wall_top=float(-(model.geom_pos[wall, 2] + model.geom_size[wall, 2])),
    )


def two_point_depth(theta: float, clearance: float, geometry: Geometry) -> float:
    """``h_2``: the lower corner's depth below the wall's top at two-point contact (m)."""
    d = 2.0 * geometry.half_width
    big = d + 2.0 * clearance
    c, s = math.cos(theta), math.sin(theta)
    return (big * c - d) / s


def forced_tilt(h: float, clearance: float, geometry: Geometry) -> float:
    """The tilt two-point contact forces at depth ``h`` (the inverse of ``two_point_depth``)."""
    low, high = 1e-6, 0.5
    for _ in range(60):
        mid = 0.5 * (low + high)
        if two_point_depth(mid, clearance, geometry) > h:
            low = mid
        else:
            high = mid
    return 0.5 * (low + high)


def required_push(h: float, case: Case, geometry: Geometry) -> float:
    """The push that slides the peg in at two-point contact at depth ``h`` (N), with the contacts'
    forces from the lateral and moment balance of the support's deflection (``F_x = 0``)."""
    r, mu = geometry.half_width, case.mu
    theta = forced_tilt(h, case.clearance, geometry)
    c, s = math.cos(theta), math.sin(theta)
    e, u = np.array([c, s]), np.array([-s, c])
    arm = h * c + 2.0 * r * s  # B's distance up the peg's axis from the bottom (A sits r s up)
    a, b = r * e, -r * e + arm * u  # the contacts from the bottom's centre
    force_a, force_b = np.array([-1.0, mu]), e + mu * u  # per unit normal force, on the peg
    moment = case.support.wrist * (case.tilt - theta)

    def cross(p: np.ndarray, f: np.ndarray) -> float:
        return float(p[0] * f[1] - p[1] * f[0])

    # x: f_A fa_x + f_B fb_x = -F_x (= 0); moments: f_A (a x fa) + f_B (b x fb) = -M
    matrix = np.array([[force_a[0], force_b[0]], [cross(a, force_a), cross(b, force_b)]])
    f_a, f_b = np.linalg.solve(matrix, [0.0, -moment])
    if f_a < 0.0 or f_b < 0.0:
        return 0.0  # one contact lifts: one-point contact, the peg turns and slides
    return float(f_a * force_a[1] + f_b * force_b[1])


def can_wedge(case: Case, geometry: Geometry) -> bool:
    """Both contacts' forces along the line between them inside their friction cones."""
    theta = case.tilt
    h = two_point_depth(theta, case.clearance, geometry)
    d = 2.0 * geometry.half_width
    s = h * math.cos(theta) + d * math.sin(theta)  # B above A, along the peg's axis
    limit = math.atan(case.mu)
    return math.atan(s / d - theta) < limit and math.atan(s / d + theta) < limit


def predict(case: Case, geometry: Geometry) -> Prediction:
    """Whitney's conditions for the case: two-point contact before 20 mm, wedging, jamming (a
    stall if it can wedge or jams)."""
    h_2 = two_point_depth(case.tilt, case.clearance, geometry)
    tip_2 = geometry.tip_depth(h_2, case.tilt)
    if tip_2 >= min(SUCCESS_DEPTH, HOLE_DEPTH):
        return Prediction("insert", f"no two-point contact before {1e3 * SUCCESS_DEPTH:g} mm", None)
    reasons = []
    if can_wedge(case, geometry):
        reasons.append(f"can wedge, l/D {h_2 / (2 * geometry.half_width):.2f}")
    for h in np.linspace(h_2, h_2 + SUCCESS_DEPTH - tip_2, 200):
        if required_push(float(h), case, geometry) > case.push:
            depth = geometry.tip_depth(float(h), forced_tilt(float(h), case.clearance, geometry))
            reasons.append(f"jams at {1e3 * depth:.1f} mm")
            break
    if reasons:
        return Prediction("stall", "; ".join(reasons), tip_2)
    return Prediction("insert", "inside the jamming diagram", tip_2)


@dataclass
class Simulated:
    outcome: str
    depth: float  # m, the tip's final (or inserted) depth
    peak_normal: float  # N, the contacts' summed normal force, largest
    compliance: float  # m/N, the contacts' largest penetration per newton (contacts above 2 N)
    sliding_friction: float | None  # friction against the slip / (mu N), median over the steps
    # that slide (the tip down at 1 mm/s or more, over 1 N of summed normal force); None: none


def tilted_peg(
    case: Case,
    physics_timestep: float = 0.003125,
    wall_stiffness: float = 1.0,
    friction_damping: float | None = None,
    coulomb_stop: bool = False,
) -> tuple[PegInHoleEnv, list[int]]:
    """The v4 env with its peg tilted by the case's tilt (its top towards -x), its lower +x corner
    on the +x wall ``START`` below the wall's top, held by the case's support. ``wall_stiffness``
    scales the pairs' normal stiffness (their damping by its square root, the same damping ratio):
    a diagnostic of the walls' give, not the task's contact; ``friction_damping`` sets the pairs'
    friction rows' damping (``set_pair_contact``; ``None``: the task's), a diagnostic of the
    friction a slowing slide meets ("A slide let go"); ``coulomb_stop``: ``rig_env``'s."""
    env = rig_env(case.mu, case.clearance, physics_timestep, coulomb_stop)
    model, data = env.model, env.data
    model.pair_solref[:, 0] *= wall_stiffness
    model.pair_solref[:, 1] *= math.sqrt(wall_stiffness)
    set_pair_contact(model, friction_damping=friction_damping)
    joint = {n: mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, n) for n in "x y z ry".split()}
    qpos = {n: model.jnt_qposadr[j] for n, j in joint.items()}
    ry = joint["ry"]
    model.jnt_stiffness[ry] = case.support.wrist
    model.qpos_spring[qpos["ry"]] = -case.tilt  # ry > 0 leans the top towards +x
    inertia = 0.0022  # kg m^2, the handle and peg about the hinge, near enough for the damping
    model.dof_damping[model.jnt_dofadr[ry]] = 2.0 * math.sqrt(case.support.wrist * inertia)
    data.qpos[qpos["ry"]] = -case.tilt
    mujoco.mj_forward(model, data)
    # the peg box's lower +x corner (y = 0) onto the +x wall, START below the wall's top
    geometry = geometry_of(env)
    peg = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "peg")
    corner = data.geom_xpos[peg] + data.geom_xmat[peg].reshape(3, 3) @ np.array(
        [geometry.half_width, 0.0, -model.geom_size[peg, 2]]
    )
    data.qpos[qpos["x"]] += PEG_HALF_WIDTH + case.clearance - corner[0]
    data.qpos[qpos["y"]] -= env.robot.tip[1]
    data.qpos[qpos["z"]] += -geometry.wall_top - START - corner[2]
    data.qvel[:] = 0.0
    mujoco.mj_forward(model, data)
    actuators = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, f"k{i}") for i in (1, 2, 3)]
    for axis, actuator in enumerate(actuators):
        stiffness = case.support.lateral if axis == 0 else TRACK
        model.actuator_gear[actuator] = 0.0
        model.actuator_gear[actuator, axis] = 1.0
        model.actuator_gainprm[actuator, 0] = stiffness
        model.actuator_biasprm[actuator, :3] = [0.0, -stiffness, -2.0 * np.sqrt(stiffness * 1.2)]
    model.actuator_gainprm[actuators[2], 0] = 0.0
    model.actuator_biasprm[actuators[2], :3] = [-case.push, 0.0, -case.push / SPEED]
    data.ctrl[actuators[0]], data.ctrl[actuators[1]] = env.robot.tip[0], 0.0
    mujoco.mj_forward(model, data)
    return env, actuators


def _compliance(model: mujoco.MjModel, data: mujoco.MjData) -> float:
    """The contacts' largest penetration per newton (m/N), per pair of geoms (a face or an edge
    on a wall makes several contact points that share its load) carrying over 2 N."""
    force, pairs = np.zeros(6), {}
    for i in range(data.ncon):
        contact = data.contact[i]
        mujoco.mj_contactForce(model, data, i, force)
        load, depth = pairs.get((contact.geom1, contact.geom2), (0.0, 0.0))
        pairs[contact.geom1, contact.geom2] = (load + force[0], max(depth, -contact.dist))
    return max((depth / load for load, depth in pairs.values() if load > 2.0), default=0.0)


def simulate(
    case: Case,
    seconds: float = 1.0,
    physics_timestep: float = 0.003125,
    wall_stiffness: float = 1.0,
    friction_damping: float | None = None,
    coulomb_stop: bool = False,
) -> Simulated:
    """Push the tilted peg for ``seconds``: inserted when the tip reaches 20 mm."""
    env, _ = tilted_peg(case, physics_timestep, wall_stiffness, friction_damping, coulomb_stop)
    model, data = env.model, env.data
    step = physics_step(env)
    peak, compliance, ratios = 0.0, 0.0, []
    depth = env.task.depth(env.robot.tip)
    for _ in range(int(round(seconds / model.opt.timestep))):
        step(model, data)
        depth = env.task.depth(env.robot.tip)
        normal = env.task.contact_load()[0]
        peak = max(peak, normal)
        compliance = max(compliance, _compliance(model, data))
        if normal > 1.0 and tip_velocity(env)[2] <= -SLIDING_SPEED and case.mu > 0:
            ratios.append(friction_against_slip(env) / (case.mu * normal))
        if depth >= SUCCESS_DEPTH:
            break
    outcome = "insert" if depth >= SUCCESS_DEPTH else "stall"
    sliding = float(np.median(ratios)) if ratios else None
    return Simulated(outcome, depth, peak, compliance, sliding)


def cases(clearance: float, push: float) -> list[Case]:
    return [
        Case(tilt, clearance, mu, support, push)
        for support in (STIFF, COMPLIANT)
        for tilt in (0.01, 0.02, 0.04)
        for mu in (0.1, 0.35, 0.6)
    ]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--physics-timestep", type=float, default=0.003125, help="s")
    parser.add_argument("--clearance", type=float, default=0.1e-3, help="m per side")
    parser.add_argument("--push", type=float, default=15.0, help="N")
    parser.add_argument("--seconds", type=float, default=1.0, help="s of pushing per case")
    parser.add_argument(
        "--wall-stiffness",
        type=float,
        default=1.0,
        help="a factor on the pairs' normal stiffness (a diagnostic; the task's: 1)",
    )
    add_friction_damping_argument(parser)
    add_coulomb_stop_argument(parser)
    args = parser.parse_args(argv)
    if not args.wall_stiffness > 0:
        parser.error(f"--wall-stiffness must be > 0, got {args.wall_stiffness}")
    env = PegInHoleEnv(mode="scratch", task=VERSIONS["v4"])
    geometry = geometry_of(env)
    env.close()
    print(
        "| case | two-point contact (tip) | predicted | simulated | peak summed normal "
        "| contact compliance | friction / (mu N) while sliding | match |"
    )
    print("|---|---|---|---|---|---|---|---|")
    matches, all_cases, two_point = 0, cases(args.clearance, args.push), [0, 0]
    for case in all_cases:
        prediction = predict(case, geometry)
        result = simulate(
            case,
            args.seconds,
            args.physics_timestep,
            args.wall_stiffness,
            args.friction_damping,
            args.coulomb_stop,
        )
        match = prediction.outcome == result.outcome
        matches += match
        if prediction.two_point is not None:  # the cases the conditions decide
            two_point[0] += match
            two_point[1] += 1
        depth = "-" if prediction.two_point is None else f"{1e3 * prediction.two_point:.1f} mm"
        sliding = "-" if result.sliding_friction is None else f"{result.sliding_friction:.2f}"
        print(
            f"| {case.label} | {depth} | {prediction.outcome} ({prediction.reason}) "
            f"| {result.outcome} at {1e3 * result.depth:.1f} mm | {result.peak_normal:.0f} N "
            f"| {1e6 * result.compliance:.1f} um/N | {sliding} | {'yes' if match else 'no'} |",
            flush=True,
        )
    print(
        f"\nmatches: {matches} of {len(all_cases)} ({two_point[0]} of the {two_point[1]} with "
        f"two-point contact before {1e3 * SUCCESS_DEPTH:g} mm)"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
