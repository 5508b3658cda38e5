"""Offscreen rendering: the GL backend and the stiffness ellipsoid.

MuJoCo picks its OpenGL backend from ``MUJOCO_GL`` when ``mujoco`` is first imported. Without a
display, its default (GLFW) cannot start, so ``envs`` sets ``MUJOCO_GL=egl`` before importing MuJoCo
when neither ``MUJOCO_GL`` nor a display is set (``choose_gl_backend``). A user who imported
``mujoco`` first, or a machine without the EGL library, gets a one-line error that says what to do.
"""

from __future__ import annotations

import os
import sys

import numpy as np

GL_HELP = (
    "offscreen rendering needs an OpenGL backend: set MUJOCO_GL=egl (or osmesa) before importing "
    "mujoco, and install EGL (Debian/Ubuntu: apt-get install libegl1 libgl1 libegl-mesa0)"
)


def choose_gl_backend() -> None:
    """Default to EGL on a machine with no display, before MuJoCo is imported."""
    if "MUJOCO_GL" in os.environ or "mujoco" in sys.modules:
        return
    if sys.platform.startswith("linux") and not os.environ.get("DISPLAY"):
        os.environ["MUJOCO_GL"] = "egl"


def make_renderer(model, height: int, width: int):
    import mujoco

    try:
        return mujoco.Renderer(model, height, width)
    except Exception as error:  # GLFW, EGL and OSMesa each raise their own kind
        raise RuntimeError(f"{GL_HELP} ({type(error).__name__}: {error})") from error


def add_stiffness_ellipsoid(scene, position: np.ndarray, eigenvalues: np.ndarray, axes: np.ndarray):
    """The stiffness ellipsoid at ``position``: semi-axes proportional to the eigenvalues (15 mm
    for the largest), along the principal axes."""
    import mujoco

    if scene.ngeom >= scene.maxgeom:
        return
    mujoco.mjv_initGeom(
        scene.geoms[scene.ngeom],
        mujoco.mjtGeom.mjGEOM_ELLIPSOID,
        0.015 * eigenvalues / eigenvalues.max(),
        position,
        np.ascontiguousarray(axes).ravel(),
        np.array([0.1, 0.5, 1.0, 0.35]),
    )
    scene.ngeom += 1
