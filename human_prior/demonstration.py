"""Human demonstrations of the insertion: a generator of realistic ones and a loader for recorded
ones, and the two stiffness profiles that come out of one demonstration.

Frames. Positions are in the *task frame*: origin at the centre of the hole's top face, ``z`` up
(the peg is inserted along ``-z``), ``x`` pointing away from the person, ``y`` to their left. The
model needs ``l`` and ``r`` in the *shoulder frame*; ``shoulder_rotation`` maps task-frame vectors
into it (``v_SH = R v_task``), and equation (11) brings the stiffness back,
``K_task = R^T K_SH R``.

Schema of a recorded demonstration (NPZ keys, or CSV columns for the time series):

=====================  =========  =====================================================
key                    shape      meaning
=====================  =========  =====================================================
``time``               (T,)       seconds, strictly increasing
``shoulder``           (T, 3)     shoulder joint centre, task frame, m
``elbow``              (T, 3)     elbow joint centre, task frame, m
``hand``               (T, 3)     grip point, task frame, m
``activation``         (T,)       upper-arm co-contraction, fraction of MVC, [0, 1]
``shoulder_rotation``  (3, 3)     task -> shoulder frame rotation (NPZ only; CSV: identity
                                  unless ``r00 ... r22`` columns are present, constant)
``grip_offset``        (3,)       hand minus peg tip, m (NPZ only; CSV: ``grip_*`` columns)
=====================  =========  =====================================================

CSV columns: ``time, shoulder_x, shoulder_y, shoulder_z, elbow_x, ..., hand_z, activation``.
"""

from __future__ import annotations

import csv
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from human_prior._validation import as_activation, as_finite
from human_prior.kinematics import elbow_position
from human_prior.model import SUBJECTS, ArmModelParams, compose_spd, endpoint_stiffness_eig

KEYS = ("time", "shoulder", "elbow", "hand", "activation")
POINTS = ("shoulder", "elbow", "hand")
DEFAULT_GRIP_OFFSET = np.array([0.0, 0.0, 0.06])


def _rotation_z(angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _min_jerk(phase: np.ndarray) -> np.ndarray:
    phase = np.clip(phase, 0.0, 1.0)
    return phase**3 * (10.0 - 15.0 * phase + 6.0 * phase**2)


@dataclass(frozen=True)
class Demonstration:
    """One insertion by a person: arm landmarks and upper-arm activation over time."""

    time: np.ndarray
    shoulder: np.ndarray
    elbow: np.ndarray
    hand: np.ndarray
    activation: np.ndarray
    shoulder_rotation: np.ndarray = field(default_factory=lambda: np.eye(3))
    grip_offset: np.ndarray = field(default_factory=lambda: DEFAULT_GRIP_OFFSET.copy())

    def __post_init__(self) -> None:
        time = as_finite("time", self.time)
        if time.ndim != 1 or time.size < 2:
            raise ValueError(f"time must have shape (T,) with T >= 2, got {time.shape}")
        if np.any(np.diff(time) <= 0):
            index = int(np.argmin(np.diff(time)))
            raise ValueError(f"time must be strictly increasing, it decreases at index {index + 1}")
        for name in POINTS:
            value = as_finite(name, getattr(self, name))
            if value.shape != (time.size, 3):
                raise ValueError(f"{name} must have shape ({time.size}, 3), got {value.shape}")
        activation = as_activation("activation", self.activation)
        if activation.shape != time.shape:
            raise ValueError(f"activation must have shape ({time.size},), got {activation.shape}")
        rotation = as_finite("shoulder_rotation", self.shoulder_rotation)
        if rotation.shape != (3, 3) or not np.allclose(rotation @ rotation.T, np.eye(3), atol=1e-6):
            raise ValueError("shoulder_rotation must be a 3x3 rotation matrix")
        if as_finite("grip_offset", self.grip_offset).shape != (3,):
            raise ValueError("grip_offset must have shape (3,)")

    @property
    def l(self) -> np.ndarray:
        """Shoulder -> hand in the shoulder frame, (T, 3)."""
        return (self.hand - self.shoulder) @ self.shoulder_rotation.T

    @property
    def r(self) -> np.ndarray:
        """Shoulder -> elbow in the shoulder frame, (T, 3)."""
        return (self.elbow - self.shoulder) @ self.shoulder_rotation.T

    @property
    def peg_tip(self) -> np.ndarray:
        """The demonstrated peg path (task frame): the hand path minus the grip offset."""
        return self.hand - self.grip_offset

    def model_eig(self, params: ArmModelParams) -> tuple[np.ndarray, np.ndarray]:
        """Eigenvalues (T, 3) and task-frame axes (T, 3, 3) of the model's ``K_hat(t)``."""
        eigenvalues, axes_sh = endpoint_stiffness_eig(self.l, self.r, self.activation, params)
        return eigenvalues, self.shoulder_rotation.T @ axes_sh

    def prior_stiffness(self, params: ArmModelParams) -> np.ndarray:
        """``K_hat(t)`` in the task frame, (T, 3, 3) N/m: equation (10), then (11)."""
        return compose_spd(*self.model_eig(params))

    def to_shoulder_frame(self, K_task: np.ndarray) -> np.ndarray:
        """Equation (11) from the task frame to the shoulder frame (where the paper's metrics are
        defined)."""
        R = self.shoulder_rotation
        return R @ K_task @ R.T

    def save_npz(self, path: str | Path) -> None:
        np.savez(
            path,
            **{name: getattr(self, name) for name in (*KEYS, "shoulder_rotation", "grip_offset")},
        )

    def save_csv(self, path: str | Path) -> None:
        header = ["time"] + [f"{p}_{a}" for p in POINTS for a in "xyz"] + ["activation"]
        header += [f"r{i}{j}" for i in range(3) for j in range(3)] + [f"grip_{a}" for a in "xyz"]
        extra = np.concatenate((self.shoulder_rotation.ravel(), self.grip_offset))
        rows = np.column_stack(
            [
                self.time,
                self.shoulder,
                self.elbow,
                self.hand,
                self.activation,
                np.broadcast_to(extra, (self.time.size, extra.size)),
            ]
        )
        with open(path, "w", newline="") as handle:
            writer = csv.writer(handle)
            writer.writerow(header)
            writer.writerows(rows.tolist())


def load_demonstration(path: str | Path) -> Demonstration:
    """Load a recorded demonstration from ``.npz`` (``allow_pickle=False``) or ``.csv``; see the
    module docstring for the schema. Raises ``ValueError`` naming a missing key, a wrong shape, a
    non-finite value or a non-monotonic time axis."""
    path = Path(path)
    if not path.is_file():
        raise ValueError(f"path: no demonstration file at {path}")
    if path.suffix == ".npz":
        with np.load(path, allow_pickle=False) as archive:
            missing = [key for key in KEYS if key not in archive.files]
            if missing:
                raise ValueError(f"{path}: missing key(s) {missing}; expected {KEYS}")
            arrays = {key: archive[key] for key in archive.files}
        extra = {k: arrays[k] for k in ("shoulder_rotation", "grip_offset") if k in arrays}
        return Demonstration(**{key: arrays[key] for key in KEYS}, **extra)
    if path.suffix == ".csv":
        with open(path, newline="") as handle:
            reader = csv.reader(handle)
            header = next(reader, None)
            if header is None:
                raise ValueError(f"{path}: empty CSV file")
            try:
                table = np.array([[float(v) for v in row] for row in reader if row])
            except ValueError as error:
                raise ValueError(f"{path}: non-numeric value ({error})") from error
        columns = {name: i for i, name in enumerate(header)}
        needed = ["time", *(f"{p}_{a}" for p in POINTS for a in "xyz"), "activation"]
        missing = [name for name in needed if name not in columns]
        if missing:
            raise ValueError(f"{path}: missing column(s) {missing}")
        if table.ndim != 2 or table.shape[0] < 2:
            raise ValueError(f"{path}: needs at least two rows of data")

        def column(*names: str) -> np.ndarray:
            return table[:, [columns[name] for name in names]]

        extra = {}
        rotation_columns = [f"r{i}{j}" for i in range(3) for j in range(3)]
        if all(name in columns for name in rotation_columns):
            extra["shoulder_rotation"] = column(*rotation_columns)[0].reshape(3, 3)
        if all(f"grip_{a}" in columns for a in "xyz"):
            extra["grip_offset"] = column(*(f"grip_{a}" for a in "xyz"))[0]
        return Demonstration(
            time=table[:, columns["time"]],
            **{p: column(*(f"{p}_{a}" for a in "xyz")) for p in POINTS},
            activation=table[:, columns["activation"]],
            **extra,
        )
    raise ValueError(f"path must end in .npz or .csv, got {path.name}")


@dataclass(frozen=True)
class DemonstrationConfig:
    """Ranges the generator samples from (uniform unless noted)."""

    duration: float = 2.0  # s
    rate: float = 50.0  # Hz
    upper_arm: tuple[float, float] = (0.27, 0.33)  # m
    forearm: tuple[float, float] = (0.31, 0.37)  # elbow to grip, m
    shoulder_forward: tuple[float, float] = (0.22, 0.32)  # hole distance in front of the shoulder
    shoulder_right: tuple[float, float] = (0.10, 0.22)  # hole to the right of the shoulder
    shoulder_height: tuple[float, float] = (0.38, 0.48)  # shoulder above the hole (standing)
    trunk_yaw: tuple[float, float] = (-0.2, 0.2)  # rad
    swivel: tuple[float, float] = (-0.8, -0.2)  # rad, elbow out and down (natural)
    relaxed_activation: tuple[float, float] = (0.02, 0.06)
    contact_activation: tuple[float, float] = (0.08, 0.30)  # co-contraction at contact
    start_height: float = 0.03  # peg tip above the hole at t=0, m
    insertion_depth: float = 0.03  # demonstrated final depth of the peg tip, m
    tremor: float = 3e-4  # m, hand tremor amplitude


def generate_demonstration(
    rng: np.random.Generator, config: DemonstrationConfig = DemonstrationConfig()
) -> Demonstration:
    """A realistic insertion: a minimum-jerk descent of the peg onto the hole and into it, the
    elbow swivelling slowly, co-contraction rising at contact."""
    time = np.arange(0.0, config.duration + 1e-9, 1.0 / config.rate)
    phase = time / config.duration
    upper_arm = rng.uniform(*config.upper_arm)
    forearm = rng.uniform(*config.forearm)
    yaw = rng.uniform(*config.trunk_yaw)
    shoulder_point = _rotation_z(yaw) @ np.array(
        [
            -rng.uniform(*config.shoulder_forward),
            rng.uniform(*config.shoulder_right),
            rng.uniform(*config.shoulder_height),
        ]
    )
    # Peg tip: approach (min-jerk) to the entrance by 40% of the demo, insertion until 80%, hold.
    approach = _min_jerk(phase / 0.4)
    insert = _min_jerk((phase - 0.4) / 0.4)
    tip = np.zeros((time.size, 3))
    tip[:, 2] = config.start_height * (1.0 - approach) - config.insertion_depth * insert
    tremor_phase = rng.uniform(0, 2 * np.pi, size=3)
    tip[:, :2] += config.tremor * np.sin(2 * np.pi * 8.0 * time[:, None] + tremor_phase[:2])
    hand = tip + DEFAULT_GRIP_OFFSET
    shoulder = np.broadcast_to(shoulder_point, hand.shape).copy()
    rotation = _rotation_z(yaw).T  # task -> shoulder frame
    l_sh = (hand - shoulder) @ rotation.T
    swivel = rng.uniform(*config.swivel) + 0.1 * np.sin(np.pi * phase + tremor_phase[2])
    r_sh = elbow_position(l_sh, upper_arm, forearm, swivel)
    elbow = shoulder + r_sh @ rotation
    relaxed = rng.uniform(*config.relaxed_activation)
    contact = rng.uniform(*config.contact_activation)
    onset = 1.0 / (1.0 + np.exp(-(phase - 0.4) / 0.04))  # rises as the peg meets the hole
    activation = np.clip(relaxed + (contact - relaxed) * onset, 0.0, 1.0)
    return Demonstration(time, shoulder, elbow, hand, activation, rotation, DEFAULT_GRIP_OFFSET)


def subject_params(name: str) -> ArmModelParams:
    if name not in SUBJECTS:
        raise ValueError(f"subject must be one of {sorted(SUBJECTS)}, got {name!r}")
    return SUBJECTS[name]
