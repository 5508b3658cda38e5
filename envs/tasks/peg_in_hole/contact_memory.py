"""The last physics step's contact forces, kept in ``mjData.userdata``, from which Coulomb's contact
(``coulomb_pass``) starts a contact it finds again: its warm start.

Why. The pass's Gauss-Seidel sweeps started from MuJoCo's solver's forces, which differ from
Coulomb's by what the pass corrects (the friction's damper below the cone, the slip pushing the
normal on it), so every step swept the same correction again: a mean of 16 sweeps a step on the
floating peg's expert episodes and 84 on the arm's. Started from the forces the same contact ended
the last step with, they take 6.5 and 18 (``benchmarks/coulomb_pass_time.py``; docs/friction.md,
"A warm start"). Projected Gauss-Seidel contact solvers commonly start from the last step's
impulses (Box2D, Bullet); MuJoCo's own solver starts from the last acceleration
(``qacc_warmstart``).

What is kept: each contact of the step with sliding friction (``condim`` 3; the first
``CONTACTS``), its two geoms, its position, its normal force and its friction as a vector in the
world frame, so that a contact whose frame turned between the steps is projected onto its new
tangents. A contact of this step takes the force of the last step's contact between the same two
geoms nearest to it, if that is within ``RADIUS``; any other starts from the solver's force, as
before. ``mj_resetData`` zeroes ``userdata``, so an episode starts with nothing kept. The kernels
are compiled with numba where it is installed, and are the same in the Python and the compiled
step (``coulomb_compiled``), so both keep giving the same episodes."""

from __future__ import annotations

import mujoco
import numpy as np

try:
    import numba
except ImportError:  # optional: the same kernels then run as plain Python
    numba = None

CONTACTS = 64  # contacts kept at most (the task's steps have a median of 12 with friction)
FIELDS = 9  # a contact's: geom1, geom2, position (3), normal force, friction in the world (3)
SIZE = 1 + CONTACTS * FIELDS  # userdata's entries: the count, then the contacts
# m: the farthest a contact is taken for the last step's (the peg moves at most about 0.6 mm in a
# 3.125 ms step at the task's speeds; the contact points of one pair of geoms lie millimetres apart)
RADIUS = 1e-3


def reserve(spec: mujoco.MjSpec) -> None:
    """Make room for the memory in the model's ``userdata`` (``nuserdata`` at least ``SIZE``)."""
    spec.nuserdata = max(spec.nuserdata, SIZE)


def memory_of(model: mujoco.MjModel, data: mujoco.MjData) -> np.ndarray:
    """The memory (a view of ``data.userdata``), or an empty array where the model has no room for
    it (``reserve``): the pass then starts from the solver's forces at every step."""
    return data.userdata[:SIZE] if model.nuserdata >= SIZE else np.empty(0)


def recall(force, normal_rows, geoms, positions, frames, memory):
    """Start each contact ``k`` (rows ``normal_rows[k]`` to ``+2`` of ``force``; its geoms, its
    position and its frame, normal first) from the force of the nearest contact of the last step
    between the same geoms within ``RADIUS``. Returns the contacts so started."""
    if memory.shape[0] < SIZE:
        return 0
    kept, started = int(memory[0]), 0
    for k in range(normal_rows.shape[0]):
        best, nearest = RADIUS * RADIUS, -1
        for j in range(kept):
            entry = 1 + j * FIELDS
            if memory[entry] != geoms[k, 0] or memory[entry + 1] != geoms[k, 1]:
                continue
            dx = memory[entry + 2] - positions[k, 0]
            dy = memory[entry + 3] - positions[k, 1]
            dz = memory[entry + 4] - positions[k, 2]
            distance = dx * dx + dy * dy + dz * dz
            if distance < best:
                best, nearest = distance, entry
        if nearest < 0:
            continue
        n = normal_rows[k]
        force[n] = memory[nearest + 5]
        for t in range(2):  # the world friction on this step's tangents
            axis = 3 + 3 * t
            force[n + 1 + t] = (
                memory[nearest + 6] * frames[k, axis]
                + memory[nearest + 7] * frames[k, axis + 1]
                + memory[nearest + 8] * frames[k, axis + 2]
            )
        started += 1
    return started


def forget(memory):
    """Keep no contact for the next step (a step with no sliding contact)."""
    if memory.shape[0] >= SIZE:
        memory[0] = 0.0


def remember(force, normal_rows, geoms, positions, frames, memory):
    """Keep this step's contacts' forces for the next step (``recall``)."""
    if memory.shape[0] < SIZE:
        return
    kept = min(normal_rows.shape[0], CONTACTS)
    memory[0] = kept
    for k in range(kept):
        entry, n = 1 + k * FIELDS, normal_rows[k]
        memory[entry], memory[entry + 1] = geoms[k, 0], geoms[k, 1]
        for i in range(3):
            memory[entry + 2 + i] = positions[k, i]
            memory[entry + 6 + i] = (
                force[n + 1] * frames[k, 3 + i] + force[n + 2] * frames[k, 6 + i]
            )
        memory[entry + 5] = force[n]


if numba is not None:
    forget = numba.njit(cache=True)(forget)
    recall = numba.njit(cache=True)(recall)
    remember = numba.njit(cache=True)(remember)
