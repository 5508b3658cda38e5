"""A broad phase for MuJoCo's explicit contact pairs, which MuJoCo itself collides at every step.

MuJoCo sends the geoms of dynamic contacts through a broad and a mid phase (bounding boxes,
oriented box tests), so only geoms that nearly touch reach the narrow phase. An explicit pair
(``<contact><pair>``, what ``v4``'s friction needs for its ``solreffriction``) skips both: only
a bounding-sphere test stands before the narrow phase, and the part's walls are large boxes whose
spheres always overlap the peg's. On ``v4`` 36 of its 45 pairs pass that test in an average
control step while 2-3 touch, and a collision pass takes 13-14 us instead of 3-4
(``scripts/pair_counts.py``; ``docs/friction.md``, "Speed").

``prune`` is the missing phase, run by the physics loop before each ``mj_step`` on the poses that
step is about to collide (the loop computes them first with ``mj_kinematics``; ``mj_step``
computes the same ones again): a pair whose geoms' oriented bounding boxes (``geom_aabb`` in
their frames) are separated by more than its own margin plus ``SLACK`` along one of their face
normals (the test of MuJoCo's own mid phase, ``mj_collideOBB``) has geoms farther apart than its
margin, so the narrow phase would give it no contact. Its ``pair_margin`` is set, for that step,
to the bounding radii's sum negated, which makes MuJoCo's sphere test drop it (a bound of zero);
the other pairs keep their margins. The loop remembers the margins it found (``remember``) and
puts them back when it returns (``restore``), so nothing outside it sees a changed model. A
dropped pair gives no contact, so a rollout is the same with and without it, bit for bit
(``tests/test_pair_broadphase.py``; MuJoCo's arena bookkeeping, ``maxuse_arena``, aside).

It tests the poses at the step's start, which are the ones MuJoCo collides with its Euler and
implicit integrators; RK4 collides at intermediate stages too, so with RK4 (and with MuJoCo's
override flag, ``mjENBL_OVERRIDE``: one margin for all contacts) there is no broad phase
(``usable``, checked at every control step). The boxes are the compiled model's ``geom_aabb``: a
caller who changes a geom's size after compiling turns it off (``ENABLED``) before building the
env. The model is written while it steps: two ``MjData`` stepping one ``MjModel`` at once
(threads) would see each other's dropped pairs; every env here has a model of its own.
"""

from __future__ import annotations

import mujoco
import numpy as np

SLACK = 1e-4  # m: boxes this much farther apart than the pair's margin are dropped
ENABLED = True  # False: every pair collided at every step (the reference the tests compare to)


def usable(model: mujoco.MjModel) -> bool:
    """Whether the model's options leave the broad phase exact: an integrator that collides at
    the step's start only (not RK4) and no override flag."""
    override = model.opt.enableflags & mujoco.mjtEnableBit.mjENBL_OVERRIDE
    return model.opt.integrator != mujoco.mjtIntegrator.mjINT_RK4 and not override


def table(model: mujoco.MjModel, active: bool = True) -> np.ndarray:
    """Each explicit pair's two geoms (one row each, as integers); no rows without pairs, with
    ``ENABLED`` off or not ``active``."""
    if not (ENABLED and active) or model.npair == 0:
        return np.empty((0, 2), dtype=np.int64)
    return np.stack((model.pair_geom1, model.pair_geom2), axis=1).astype(np.int64)


def arrays(model: mujoco.MjModel, data: mujoco.MjData, active: bool = True) -> tuple:
    """What ``prune`` reads and writes: the pairs, live views of the geoms' poses, their local
    boxes and bounding radii and of ``pair_margin``, and room for the margins as found."""
    pairs = table(model, active)
    return (
        pairs,
        data.geom_xpos,
        data.geom_xmat,
        model.geom_aabb,
        model.geom_rbound,
        model.pair_margin,
        np.zeros(model.npair),
    )


def _apart(g1: int, g2: int, xpos, xmat, aabb, gap: float) -> bool:
    """Whether the two geoms' oriented boxes are separated by more than ``gap`` along one of
    their six face normals (the test MuJoCo's mid phase uses, ``mj_collideOBB``)."""
    # from box 1's centre to box 2's (world), as scalars: nothing allocated in the loop
    bx = xpos[g2, 0] - xpos[g1, 0]
    by = xpos[g2, 1] - xpos[g1, 1]
    bz = xpos[g2, 2] - xpos[g1, 2]
    for j in range(3):
        bx += xmat[g2, j] * aabb[g2, j] - xmat[g1, j] * aabb[g1, j]
        by += xmat[g2, 3 + j] * aabb[g2, j] - xmat[g1, 3 + j] * aabb[g1, j]
        bz += xmat[g2, 6 + j] * aabb[g2, j] - xmat[g1, 6 + j] * aabb[g1, j]
    for g in (g1, g2):
        for k in range(3):  # the normal: column k of geom g's rotation
            offset = bx * xmat[g, k] + by * xmat[g, 3 + k] + bz * xmat[g, 6 + k]
            reach = 0.0
            for j in range(3):
                along1, along2 = 0.0, 0.0
                for i in range(3):
                    along1 += xmat[g1, 3 * i + j] * xmat[g, 3 * i + k]
                    along2 += xmat[g2, 3 * i + j] * xmat[g, 3 * i + k]
                reach += aabb[g1, 3 + j] * abs(along1) + aabb[g2, 3 + j] * abs(along2)
            if abs(offset) > reach + gap:
                return True
    return False


def remember(margin, own) -> None:
    """Keep the pairs' margins as the loop found them (``own``)."""
    for p in range(margin.shape[0]):
        own[p] = margin[p]


def prune(pairs, xpos, xmat, aabb, rbound, margin, own) -> None:
    """Drop, for the coming physics step, each pair whose boxes lie too far apart to touch
    (module docstring); ``xpos`` and ``xmat`` must be that step's poses."""
    for p in range(pairs.shape[0]):
        g1, g2 = pairs[p, 0], pairs[p, 1]
        far = _apart(g1, g2, xpos, xmat, aabb, max(own[p], 0.0) + SLACK)
        margin[p] = -(rbound[g1] + rbound[g2]) if far else own[p]


def restore(margin, own) -> None:
    """Every pair's margin as the loop found it."""
    for p in range(margin.shape[0]):
        margin[p] = own[p]


try:
    import numba
except ImportError:  # optional, as in envs.physics_loop (which then passes no pairs)
    numba = None
if numba is not None:  # compiled in order: each function finds the compiled ones it calls
    _apart = numba.njit(nogil=True)(_apart)
    remember = numba.njit(nogil=True)(remember)
    prune = numba.njit(nogil=True)(prune)
    restore = numba.njit(nogil=True)(restore)
