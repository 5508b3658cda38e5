"""A broad phase for MuJoCo's explicit contact pairs, which MuJoCo itself collides at every step.

MuJoCo sends the geoms of dynamic contacts through a broad and a mid phase (bounding boxes,
oriented box tests), so only geoms that nearly touch reach the narrow phase. An explicit pair
(``<contact><pair>``, what ``v4``'s friction needs for its ``solreffriction``) skips both: only
a bounding-sphere test stands before the narrow phase, and the part's walls are large boxes whose
spheres always overlap the peg's. On ``v4`` 36 of its 45 pairs passed that test in an average
physics step while 2.6 touched, and the collision took 13-15 us of the step's 30
(``docs/friction.md``, "Speed").

``prune`` is that missing phase, run by the physics loop before each ``mj_step``: a pair whose
geoms' oriented bounding boxes (``geom_aabb`` in their frames) lie more than ``REACH`` apart, and
which moved less than half of it over the last physics step, cannot touch in the next one, so its
``pair_margin`` is set to what makes MuJoCo's own bounding-sphere test drop it (the radii's sum,
negated: a bound of zero); every other pair keeps its margin. ``restore`` puts every margin back
when the loop returns, so nothing outside the loop sees a changed model. The positions it reads
are the last step's (``mj_step`` computes them before integrating), hence the motion's allowance;
a pair it drops would have given no contact, so the rollout is bit-identical to colliding every
pair (``tests/test_friction.py`` checks it on both robots).
"""

from __future__ import annotations

import mujoco
import numpy as np

REACH = 0.002  # m: a pair is dropped only if its boxes lie this far apart ...
MOVED = 0.5 * REACH  # ... and its geoms moved less than this over the last physics step
ENABLED = True  # False: every pair collided at every step (the reference the tests compare to)

GEOM1, GEOM2, MARGIN, DROPPED = 0, 1, 2, 3  # the columns of ``table``


def table(model: mujoco.MjModel, active: bool = True) -> np.ndarray:
    """Each explicit pair's geoms, its own margin and the margin that drops it (one row each;
    no rows without pairs, with ``ENABLED`` off or not ``active``)."""
    if not (ENABLED and active) or model.npair == 0:
        return np.empty((0, 4))
    rows = np.empty((model.npair, 4))
    rows[:, GEOM1], rows[:, GEOM2] = model.pair_geom1, model.pair_geom2
    rows[:, MARGIN] = model.pair_margin
    rows[:, DROPPED] = -(model.geom_rbound[model.pair_geom1] + model.geom_rbound[model.pair_geom2])
    return rows


def arrays(model: mujoco.MjModel, data: mujoco.MjData, active: bool = True) -> tuple:
    """What ``prune`` reads and writes: the pair table, live views of the geoms' poses, their
    local boxes and bounding radii, of ``pair_margin``, and the last step's poses (scratch)."""
    last = np.full((model.ngeom, 12), np.inf)  # inf: the first step moves "far", prunes nothing
    return (
        table(model, active),
        data.geom_xpos,
        data.geom_xmat,
        model.geom_aabb,
        model.geom_rbound,
        model.pair_margin,
        last,
    )


def _moved(g: int, xpos, xmat, rbound, last) -> float:
    """How far any point of geom ``g`` moved since the last step, at most: its centre's shift
    plus its radius times a bound on the rotation's change (3 x the largest entry's)."""
    shift = 0.0
    for i in range(3):
        shift += (xpos[g, i] - last[g, i]) ** 2
    turn = 0.0
    for i in range(9):
        turn = max(turn, abs(xmat[g, i] - last[g, 3 + i]))
    return np.sqrt(shift) + 3.0 * rbound[g] * turn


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


def prune(pairs, xpos, xmat, aabb, rbound, margin, last) -> None:
    """Drop, for the next physics step, each pair that cannot touch in it (module docstring)."""
    for p in range(pairs.shape[0]):
        g1, g2 = int(pairs[p, GEOM1]), int(pairs[p, GEOM2])
        still = _moved(g1, xpos, xmat, rbound, last) + _moved(g2, xpos, xmat, rbound, last)
        far = still < MOVED and _apart(g1, g2, xpos, xmat, aabb, REACH)
        margin[p] = pairs[p, DROPPED] if far else pairs[p, MARGIN]
    if pairs.shape[0]:
        for g in range(xpos.shape[0]):
            for i in range(3):
                last[g, i] = xpos[g, i]
            for i in range(9):
                last[g, 3 + i] = xmat[g, i]


def restore(pairs, margin) -> None:
    """Every pair's own margin back."""
    for p in range(pairs.shape[0]):
        margin[p] = pairs[p, MARGIN]


try:
    import numba
except ImportError:  # optional, as in envs.physics_loop (which then passes no pairs)
    numba = None
if numba is not None:  # compiled in order: each function finds the compiled ones it calls
    _moved = numba.njit(nogil=True)(_moved)
    _apart = numba.njit(nogil=True)(_apart)
    prune = numba.njit(nogil=True)(prune)
    restore = numba.njit(nogil=True)(restore)
