"""The observation's layout, named once: ``PegInHoleEnv``'s docstring table, the compiled kernel
that fills it (``envs.kernels.observation``) and the policies that read it all use these names.

``OBSERVATION_STRUCTURE`` maps each field to its size, in order (Gymnasium's MuJoCo envs expose
the same as ``env.observation_structure``); the prior's two fields are present only in the modes
that observe the prior. The start indices below are what the kernel compiles in: numba's on-disk
cache does not notice a change to them, so after editing the layout delete ``envs/__pycache__``
(``tests/test_env.py`` checks every field lands where the structure says).
"""

from __future__ import annotations

OBSERVATION_STRUCTURE = {
    "tip_position": 3,  # m, peg tip relative to the hole as demonstrated
    "tip_velocity": 3,  # m/s
    "tool_rotation": 3,  # rad, wrist angles from upright
    "wrench": 6,  # N, N m: the wrist force/torque sensor, tared at reset
    "reference_error": 3,  # m, the reference minus the peg tip
    "phase": 1,  # t / T
    "log_stiffness": 6,  # log K in use, upper triangle row-major (K in N/m)
    "prior_log_eigenvalues": 3,  # residual and prior modes only
    "prior_axes": 9,  # column-major, signs canonical; residual and prior modes only
}
PRIOR_FIELDS = ("prior_log_eigenvalues", "prior_axes")


def _starts() -> dict[str, int]:
    starts, index = {}, 0
    for name, size in OBSERVATION_STRUCTURE.items():
        starts[name] = index
        index += size
    return starts


START = _starts()
TIP_POSITION = START["tip_position"]
TIP_VELOCITY = START["tip_velocity"]
TOOL_ROTATION = START["tool_rotation"]
WRENCH = START["wrench"]
AXIAL_FORCE = WRENCH + 2  # the wrench's z force: along the hole as demonstrated
REFERENCE_ERROR = START["reference_error"]
PHASE = START["phase"]
LOG_STIFFNESS = START["log_stiffness"]
PRIOR = START["prior_log_eigenvalues"]
PRIOR_SIZE = sum(OBSERVATION_STRUCTURE[name] for name in PRIOR_FIELDS)
SIZE_WITHOUT_PRIOR = PRIOR
SIZE_WITH_PRIOR = PRIOR + PRIOR_SIZE


def observation_structure(observes_prior: bool) -> dict[str, int]:
    """The fields an env's observation has (``env.observation_structure``)."""
    return {
        name: size
        for name, size in OBSERVATION_STRUCTURE.items()
        if observes_prior or name not in PRIOR_FIELDS
    }


def observation_size(observes_prior: bool) -> int:
    return SIZE_WITH_PRIOR if observes_prior else SIZE_WITHOUT_PRIOR
