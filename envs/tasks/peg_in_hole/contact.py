"""Coulomb friction between the peg and the part (``PegInHole-v4``): explicit contact pairs whose
settings keep a sliding contact's normal force what it is pressed with.

With the scene's default contact (``solref="0.01 1"``) a sliding contact with friction chatters:
MuJoCo's friction rows have damping only (the reference damping ``b = 2 / (d_max timeconst)``, about
200 1/s), and in the elliptic cone's sliding zone its convex soft contact couples slip to normal
motion, so a sliding contact is driven apart at about ``mu b v_t``, opens and re-impacts (a 3.5 N
side load at 0.1 m/s read 10.6 N in single physics steps). The pairs below give the friction rows a
small damping (``solreffriction``), a lower impedance and a direct (stiffness, damping) normal
``solref``, and MuJoCo's no-slip pass stops a sticking contact's creep; ``docs/friction.md`` has the
measurements (``tests/test_friction.py`` checks them on the env's own model). The cost of the small
friction damping: below the cone the friction rows are a damper of about 10 1/s, so a sliding
contact whose drive falls under ``mu N`` is braked at that rate, not by ``mu N`` (it runs on 1.2-19
times as far; "A slide let go"): the rate is the reference MuJoCo's no-slip pass solves against,
which ``coulomb_pass`` replaces with Coulomb's where ``TaskConfig.coulomb_stop`` asks for it.

Only the pairs' model carries them: ``noslip_iterations`` is global in MuJoCo, so it is set on the
``v4`` model alone and ``v3``'s model is compiled from the MJCF unchanged."""

from __future__ import annotations

import mujoco

# The pairs' contact settings (the values that held on the env's model, docs/friction.md).
CONDIM = 3  # sliding friction; no torsional or rolling friction
SOLREF = (-2.5e4, -160.0)  # direct normal stiffness (N/m per unit mass) and damping
SOLIMP = (0.5, 0.5, 0.001, 0.5, 2.0)  # constant impedance 0.5
SOLREFFRICTION = (-1.0, -5.0)  # friction rows: no stiffness, damping 5 (their rate about 10 1/s)
TORSION, ROLLING = 0.005, 1e-4  # the pair's unused friction entries (condim 3)
NOSLIP_ITERATIONS = 5  # MuJoCo's no-slip pass: sticking without creep

PEG_BODY, PART_BODY = "peg", "hole"
CONTACT_SENSOR = "peg_contacts"  # per-contact force (normal first) of up to MAX_CONTACTS
MAX_CONTACTS = 32  # the expert reached 18 at mu 0.6; a stiff push in a tilted hole 16+


def _collides(first: mujoco.MjsGeom, second: mujoco.MjsGeom) -> bool:
    """MuJoCo's own filter of dynamic contacts (contype against conaffinity, either way)."""
    return bool((first.contype & second.conaffinity) or (second.contype & first.conaffinity))


def add_friction(spec: mujoco.MjSpec, noslip_iterations: int = NOSLIP_ITERATIONS) -> None:
    """Turn the peg's contacts with the part into explicit frictional pairs (one per pair of
    geoms that collide dynamically; an explicit pair replaces the dynamic contact between its
    geoms), turn on the no-slip pass and add the per-contact force sensor the summed normal force
    is read from. The coefficient is each episode's (``PegInHoleTask.apply`` writes
    ``pair_friction``). ``noslip_iterations`` 0: MuJoCo's no-slip pass off (where
    ``coulomb_pass`` replaces it)."""
    peg, part = spec.body(PEG_BODY), spec.body(PART_BODY)
    if peg is None or part is None:
        raise ValueError(f"the model has no body {PEG_BODY!r} or {PART_BODY!r}")
    for index, geom in enumerate(peg.geoms):
        if not geom.name:
            geom.name = f"peg_geom_{index}"  # a pair names its geoms
    for peg_geom in peg.geoms:
        for part_geom in part.geoms:
            if not _collides(peg_geom, part_geom):
                continue
            pair = spec.add_pair(geomname1=peg_geom.name, geomname2=part_geom.name)
            pair.condim = CONDIM
            pair.friction = [0.0, 0.0, TORSION, ROLLING, ROLLING]
            pair.solref = list(SOLREF)
            pair.solimp = list(SOLIMP)
            pair.solreffriction = list(SOLREFFRICTION)
    spec.option.noslip_iterations = noslip_iterations
    sensor = spec.add_sensor()
    sensor.name = CONTACT_SENSOR
    sensor.type = mujoco.mjtSensor.mjSENS_CONTACT
    sensor.objtype = mujoco.mjtObj.mjOBJ_BODY
    sensor.objname = PEG_BODY
    # intprm: the data (2: the force in the contact frame, normal first), the reduction (2: the
    # largest forces first) and the number of contacts reported (the rest read zero).
    sensor.intprm[:3] = [2, 2, MAX_CONTACTS]


def check_pair_contact(
    normal_damping: float | None = None,
    friction_damping: float | None = None,
    impedance: float | None = None,
) -> None:
    """Refuse a pair setting ``set_pair_contact`` cannot take (``ValueError`` naming it)."""
    for name, value in (("normal damping", normal_damping), ("friction damping", friction_damping)):
        if value is not None and not value >= 0.0:
            raise ValueError(f"the pairs' {name} must be >= 0, got {value}")
    if impedance is not None and not 0.0 < impedance < 1.0:
        raise ValueError(f"the pairs' impedance must lie in (0, 1), got {impedance}")


def set_pair_contact(
    model: mujoco.MjModel,
    normal_damping: float | None = None,
    friction_damping: float | None = None,
    impedance: float | None = None,
) -> None:
    """Set the pairs' normal damping (``solref``'s second number negated; the task's is
    ``-SOLREF[1]``), their friction rows' damping (``solreffriction``'s; ``-SOLREFFRICTION[1]``)
    and their constant impedance (``solimp``'s first two numbers; ``SOLIMP[0]``) in a compiled
    model: the levers of a sliding contact's chatter (``docs/friction.md``, "Why the contact
    opens"), for the scripts that measure them. ``None`` keeps the value."""
    check_pair_contact(normal_damping, friction_damping, impedance)
    if normal_damping is not None:
        model.pair_solref[:, 1] = -normal_damping
    if friction_damping is not None:
        model.pair_solreffriction[:, 1] = -friction_damping
    if impedance is not None:
        model.pair_solimp[:, :2] = impedance
