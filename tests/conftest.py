"""Shared fixtures and hypothesis strategies: reachable arm configurations; ``v4`` under Coulomb's
contact, pressed on the part.

Before anything imports MuJoCo: offscreen rendering through EGL on a machine without a display
(the env chooses it too; this is the belt-and-braces for a fresh clone), and MuJoCo's warnings go
to Python's logging instead of ``MUJOCO_LOG.TXT`` in the working directory (the physics blow-up
test provokes one)."""

from __future__ import annotations

import os

if not os.environ.get("DISPLAY"):
    os.environ.setdefault("MUJOCO_GL", "egl")

import logging  # noqa: E402
import signal  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from dataclasses import dataclass  # noqa: E402
from pathlib import Path  # noqa: E402

import gymnasium as gym  # noqa: E402
import mujoco  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402
from hypothesis import settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

import envs  # noqa: E402
from envs.tasks.peg_in_hole import coulomb_pass  # noqa: E402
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


TINY_RUN = [
    "--total-timesteps",
    "2048",
    "--eval-freq",
    "1024",
    "--checkpoint-freq",
    "1024",
    "--eval-episodes",
    "4",
    "--n-envs",
    "2",
    "--no-progress-bar",
]
"""A train/ppo.py run of a few seconds: eight rollouts of 2 envs x 128 steps, evaluated and saved
every 1024 steps."""


@pytest.fixture(scope="session")
def tiny_run(tmp_path_factory):
    """A finished tiny run folder, shared read-only: tests that change a run copy it first."""
    from train import ppo

    out = tmp_path_factory.mktemp("tiny") / "run"
    assert ppo.main([*TINY_RUN, "--out", str(out)]) == 0
    return out


REPO = Path(__file__).resolve().parents[1]


@dataclass
class Child:
    """A script running as a real child process (to be sent real signals)."""

    proc: subprocess.Popen
    out: Path  # its stdout
    err: Path  # its stderr

    def wait_until(self, condition, what: str, timeout: float = 180.0) -> None:
        """Poll ``condition()`` while the child runs; fail with its stderr if it ends first."""
        deadline = time.monotonic() + timeout
        while not condition():
            if self.proc.poll() is not None:
                pytest.fail(
                    f"the child exited with {self.proc.returncode} before {what}:\n"
                    f"{self.err.read_text()[-3000:]}"
                )
            if time.monotonic() > deadline:
                self.proc.kill()
                pytest.fail(f"no {what} after {timeout} s")
            time.sleep(0.05)


def _default_ctrl_c() -> None:
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def start_script(script: str, args: list[str], folder: Path, own_group: bool = False) -> Child:
    """``python train/<script> args`` in ``folder``, its output in ``<script>.out`` / ``.err``;
    ``own_group``: in a process group of its own, to be signalled with its children, with Ctrl-C
    handled as in a terminal's foreground job (a shell that runs the tests in the background
    leaves SIGINT ignored, and children inherit that)."""
    out, err = folder / f"{script}.out", folder / f"{script}.err"
    with out.open("w") as stdout, err.open("w") as stderr:
        proc = subprocess.Popen(
            [sys.executable, str(REPO / "train" / script), *args],
            stdout=stdout,
            stderr=stderr,
            cwd=folder,
            start_new_session=own_group,
            preexec_fn=_default_ctrl_c if own_group else None,
        )
    return Child(proc, out, err)


def coulomb_env(robot: str = "floating_peg", python: bool = False) -> gym.Env:
    """``v4`` under Coulomb's contact (``TaskConfig.coulomb_stop``), its step compiled where it can
    be, or in Python."""
    env = gym.make(envs.env_id("v4", robot), overrides={"task.coulomb_stop": True})
    if python:
        env.unwrapped.task.step_in_python(coulomb_pass.coulomb_step)
    return env


def pressed_state(robot: str = "floating_peg") -> gym.Env:
    """An expert episode under Coulomb's contact stepped until the peg has sliding contacts on the
    part."""
    env = coulomb_env(robot)
    env.reset(seed=20_001)
    unwrapped = env.unwrapped
    for _ in range(60):
        env.step(unwrapped.reference_action("expert"))
        contacts = unwrapped.data.contact
        if ((contacts.dim == 3) & (contacts.efc_address >= 0)).sum() >= 2:
            return env
    raise AssertionError("the expert never pressed the part")
