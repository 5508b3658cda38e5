"""Shared fixtures and hypothesis strategies: reachable arm configurations.

Before anything imports MuJoCo: offscreen rendering through EGL on a machine without a display
(the env chooses it too; this is the belt-and-braces for a fresh clone), and MuJoCo's warnings go
to Python's logging instead of ``MUJOCO_LOG.TXT`` in the working directory (the physics blow-up
test provokes one)."""

from __future__ import annotations

import os

if not os.environ.get("DISPLAY"):
    os.environ.setdefault("MUJOCO_GL", "egl")

import logging  # noqa: E402

import mujoco  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402
from hypothesis import settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

from human_prior.kinematics import elbow_position  # noqa: E402

mujoco.set_mju_user_warning(logging.getLogger("mujoco").warning)

settings.register_profile("ci", max_examples=60, deadline=None)
settings.load_profile("ci")


@st.composite
def arm_configurations(draw):
    """(l, r, p): a right arm with anthropometric segments reaching somewhere in its workspace
    with a natural or unusual elbow swivel, away from the straight-arm singularity."""
    upper_arm = draw(st.floats(0.25, 0.36))
    forearm = draw(st.floats(0.28, 0.40))
    azimuth = draw(st.floats(-1.5, 1.0))
    elevation = draw(st.floats(-1.2, 0.8))
    low = abs(upper_arm - forearm) + 0.05
    reach = draw(st.floats(low, upper_arm + forearm - 0.03))
    hand = reach * np.array(
        [
            np.cos(elevation) * np.cos(azimuth),
            np.cos(elevation) * np.sin(azimuth),
            np.sin(elevation),
        ]
    )
    swivel = draw(st.floats(-2.5, 2.5))
    elbow = elbow_position(hand, upper_arm, forearm, np.array(swivel))
    p = draw(st.floats(0.0, 1.0))
    return hand, elbow, p


@pytest.fixture
def rng():
    return np.random.default_rng(12345)
