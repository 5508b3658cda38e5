"""The human strategy model: how a skilled operator demonstrates *this episode's* insertion.

``TaskConditions`` holds what the operator meets (the part's height, the cable's pull, what resists
the push), ``Operator`` one person and one style, and ``demonstrate`` / ``demonstrate_many`` the
teleimpedance session that records the operator's arm landmarks, EMG, hand path and endpoint
stiffness: ``K_star(t)`` the operator's true stiffness (the model's posture and co-contraction
part with the person's deviation, plus the selective stiffening along the cable and the insertion
axis that the upper-arm EMG does not see), ``K_hat(t)`` what equations (1)-(11) predict from the
same posture and EMG. The ranges were calibrated so that the gap matches the paper's section 4
(``tests/test_strategy.py``). The reasons and the literature: ``docs/human_strategy.md``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from human_prior._validation import check_config_ranges
from human_prior.demonstration import DEFAULT_GRIP_OFFSET, Demonstration
from human_prior.kinematics import elbow_position, rotation_matrix
from human_prior.metrics import StiffnessComparison, compare_stiffness
from human_prior.model import (
    SUBJECTS,
    ArmModelParams,
    compose_spd,
    endpoint_stiffness_eig,
)

VERTICAL = np.array([0.0, 0.0, 1.0])


@dataclass(frozen=True)
class TaskConditions:
    """What the operator meets on this part (task frame: origin at the nominal hole's top centre,
    ``z`` up, SI units)."""

    part_height: float  # m, height of the part's top face above the nominal one
    tether_force: np.ndarray  # (3,) N, the cable's pull on the peg (constant)
    insertion_resistance: float  # N, what resists the push in the bore

    def __post_init__(self) -> None:
        force = np.asarray(self.tether_force, dtype=float)
        if force.shape != (3,) or not np.all(np.isfinite(force)):
            raise ValueError(f"tether_force must be a finite (3,) vector, got {self.tether_force}")
        for name in ("part_height", "insertion_resistance"):
            if not np.isfinite(getattr(self, name)):
                raise ValueError(f"{name} must be finite, got {getattr(self, name)}")
        if self.insertion_resistance < 0:
            raise ValueError(
                f"insertion_resistance must be >= 0 N, got {self.insertion_resistance}"
            )


@dataclass(frozen=True)
class StrategyConfig:
    """Population ranges of operators (uniform unless noted) and the demonstration's time base."""

    rate: float = 100.0  # Hz
    duration: float = 2.5  # s
    start_height: float = 0.045  # m, peg tip above the nominal top face at t = 0
    entry_press: float = 0.005  # m, the pause is this far below the top face (in the entry)
    insertion_depth: float = 0.030  # m below the top face: the end of the push
    approach_speed: tuple[float, float] = (0.08, 0.14)  # m/s, peak speed of the approach
    dwell: tuple[float, float] = (0.10, 0.22)  # s, pause on contact before pushing
    insertion_time: tuple[float, float] = (0.40, 0.60)  # s
    push_lean: tuple[float, float] = (0.12, 0.22)  # rad, push direction from the hole's axis
    reaction_time: tuple[float, float] = (0.0, 0.04)  # s, from meeting the part to relaxing
    relax_time: tuple[float, float] = (0.03, 0.05)  # s, time constant of relaxing and of onsets
    relaxed_activation: tuple[float, float] = (0.005, 0.025)  # MVC
    load_gain: tuple[float, float] = (0.10, 0.14)  # MVC per N of cable load
    push_gain: tuple[float, float] = (0.008, 0.016)  # MVC per N pressed into the part
    load_deflection: tuple[float, float] = (2.5e-3, 3.5e-3)  # m, selective stiffness = load / it
    push_deflection: tuple[float, float] = (3.5e-3, 5.0e-3)  # m
    deviation_log_scale_mean: tuple[float, float, float] = (0.0, -0.15, -0.25)  # major .. minor
    deviation_log_scale_std: tuple[float, float, float] = (0.30, 0.25, 0.25)
    deviation_rotation_std: tuple[float, float, float] = (0.2, 0.2, 0.2)  # rad, rotation vector
    upper_arm: tuple[float, float] = (0.27, 0.33)  # m
    forearm: tuple[float, float] = (0.31, 0.37)  # elbow to grip, m
    shoulder_forward: tuple[float, float] = (0.15, 0.25)  # m, hole in front of the shoulder
    shoulder_right: tuple[float, float] = (0.08, 0.18)  # m, hole to the right of the shoulder
    shoulder_height: tuple[float, float] = (0.40, 0.50)  # m, shoulder above the nominal top face
    trunk_yaw: tuple[float, float] = (-0.2, 0.2)  # rad
    swivel: tuple[float, float] = (-0.8, -0.2)  # rad, elbow out and down (natural)
    tremor: float = 2e-4  # m, amplitude of an 8 Hz hand tremor
    subjects: tuple[str, ...] = ("A", "B", "C", "D")

    def __post_init__(self) -> None:
        subjects = tuple(self.subjects)
        object.__setattr__(self, "subjects", subjects)
        unknown = [s for s in subjects if s not in SUBJECTS]
        if not subjects or unknown:
            raise ValueError(f"subjects must be names from {sorted(SUBJECTS)}, got {subjects}")
        signed = ("trunk_yaw", "swivel", "deviation_log_scale_mean")
        check_config_ranges(self, skip=("subjects",), signed=signed)
        if self.rate <= 0 or self.duration <= 0:
            raise ValueError("StrategyConfig.rate and duration must be positive")


@dataclass(frozen=True)
class Operator:
    """One person and their style on one demonstration."""

    subject: str
    upper_arm: float
    forearm: float
    shoulder: np.ndarray  # (3,) task frame, relative to the nominal hole
    trunk_yaw: float
    swivel: float
    swivel_phase: float
    tremor_phase: np.ndarray  # (2,)
    approach_speed: float
    dwell: float
    insertion_time: float
    push_lean: float
    reaction_time: float
    relax_time: float
    relaxed_activation: float
    load_gain: float
    push_gain: float
    load_deflection: float
    push_deflection: float
    deviation_log_scale: np.ndarray  # (3,)
    deviation_rotation: np.ndarray  # (3,) rotation vector, rad

    @property
    def params(self) -> ArmModelParams:
        return SUBJECTS[self.subject]


_UNIFORM = (
    "trunk_yaw", "shoulder_forward", "shoulder_right", "shoulder_height", "upper_arm", "forearm",
    "swivel", "approach_speed", "dwell", "insertion_time", "push_lean", "reaction_time",
    "relax_time", "relaxed_activation", "load_gain", "push_gain", "load_deflection",
    "push_deflection",
)  # fmt: skip


def sample_operator(
    rng: np.random.Generator, config: StrategyConfig = StrategyConfig()
) -> Operator:
    """Draw a person (Table 1 subject, anthropometrics, stance) and their style."""
    ranges = np.array([getattr(config, name) for name in _UNIFORM], dtype=float)
    drawn = dict(zip(_UNIFORM, rng.uniform(ranges[:, 0], ranges[:, 1]).tolist(), strict=True))
    yaw = drawn.pop("trunk_yaw")
    shoulder = _rotation_z(yaw) @ np.array(
        [-drawn.pop("shoulder_forward"), drawn.pop("shoulder_right"), drawn.pop("shoulder_height")]
    )
    phases = rng.uniform(0.0, 2.0 * np.pi, size=3)
    return Operator(
        subject=config.subjects[rng.integers(len(config.subjects))],
        shoulder=shoulder,
        trunk_yaw=yaw,
        swivel_phase=float(phases[0]),
        tremor_phase=phases[1:],
        deviation_log_scale=rng.normal(
            config.deviation_log_scale_mean, config.deviation_log_scale_std
        ),
        deviation_rotation=rng.normal(0.0, config.deviation_rotation_std),
        **drawn,
    )


@dataclass(frozen=True)
class StrategyDemonstration:
    """A demonstration and the operator's true stiffness along it (task frame, human N/m)."""

    demonstration: Demonstration
    operator: Operator
    conditions: TaskConditions
    expert_stiffness: np.ndarray  # (T, 3, 3) N/m, K_star(t)
    prior_eigenvalues: np.ndarray  # (T, 3) K_hat, the model's eigenvalues, descending
    prior_axes: np.ndarray  # (T, 3, 3) task-frame axes of K_hat
    contact_time: float  # s, the hand reaches the entry (and pauses)
    touch_time: float  # s, the path crosses the top face: the peg meets the part
    relax_time: float  # s, the operator starts relaxing
    push_time: float  # s, the push starts

    def prior_eig(self) -> tuple[np.ndarray, np.ndarray]:
        """``K_hat(t)``: the model's eigenvalues and task-frame axes (equations 1-11 from the
        demonstration's posture and EMG)."""
        return self.prior_eigenvalues, self.prior_axes


def _rotation_z(angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _min_jerk(phase: np.ndarray) -> np.ndarray:
    phase = np.clip(phase, 0.0, 1.0)
    return phase**3 * (10.0 - 15.0 * phase + 6.0 * phase**2)


_PHASE = np.linspace(0.0, 1.0, 2001)
_MIN_JERK = _min_jerk(_PHASE)  # increasing: its inverse is an interpolation


def demonstrate(
    conditions: TaskConditions,
    operator: Operator,
    config: StrategyConfig = StrategyConfig(),
) -> StrategyDemonstration:
    """The operator's demonstration on this part and their true stiffness ``K_star(t)``."""
    return demonstrate_many([conditions], [operator], config)[0]


def demonstrate_many(
    conditions: Sequence[TaskConditions],
    operators: Sequence[Operator],
    config: StrategyConfig = StrategyConfig(),
) -> list[StrategyDemonstration]:
    """``demonstrate`` for many (part, operator) pairs at once: the same formulas on arrays with
    a leading demonstration axis, so that the per-call overhead is paid once (16 cost about what 4
    single ones do; an env draws its episodes 16 at a time)."""
    if len(conditions) != len(operators) or not operators:
        raise ValueError(
            f"conditions and operators must be non-empty and pair up, got {len(conditions)} "
            f"and {len(operators)}"
        )

    def column(values) -> np.ndarray:  # (B, 1): one value per demonstration, over time
        return np.array(values, dtype=float)[:, None]

    def per_operator(name: str) -> np.ndarray:
        return column([getattr(operator, name) for operator in operators])

    time = np.arange(0.0, config.duration + 1e-9, 1.0 / config.rate)
    top = column([c.part_height for c in conditions])
    entry = top - config.entry_press
    distance = config.start_height - entry
    contact = 1.875 * distance / per_operator("approach_speed")  # min-jerk: peak 1.875 d / T
    push = contact + per_operator("dwell")
    # The peg meets the part when the path crosses the top face; the operator feels it then.
    touch = contact * np.interp((config.start_height - top) / distance, _MIN_JERK, _PHASE)
    relax = touch + per_operator("reaction_time")

    tip = np.zeros((len(operators), time.size, 3))
    pushed = (config.insertion_depth - config.entry_press) * _min_jerk(
        (time - push) / per_operator("insertion_time")
    )
    tip[..., 2] = np.where(
        time < push, config.start_height - distance * _min_jerk(time / contact), entry - pushed
    )
    shoulders = np.array([operator.shoulder for operator in operators])
    away = -shoulders[:, :2] / np.linalg.norm(shoulders[:, :2], axis=1, keepdims=True)
    tip[..., :2] = (np.tan(per_operator("push_lean")) * pushed)[..., None] * away[:, None, :]
    tremor_phase = np.array([operator.tremor_phase for operator in operators])[:, None, :]
    tip[..., :2] += config.tremor * np.sin(2 * np.pi * 8.0 * time[:, None] + tremor_phase)
    hand = tip + DEFAULT_GRIP_OFFSET
    shoulder = np.broadcast_to(shoulders[:, None, :], hand.shape).copy()
    rotation = np.array([_rotation_z(operator.trunk_yaw).T for operator in operators])  # task->sh
    l_sh = (hand - shoulder) @ np.swapaxes(rotation, 1, 2)
    swivel = per_operator("swivel") + 0.1 * np.sin(
        np.pi * time / config.duration + per_operator("swivel_phase")
    )
    r_sh = elbow_position(l_sh, per_operator("upper_arm"), per_operator("forearm"), swivel)
    elbow = shoulder + r_sh @ rotation

    # Co-contraction: loaded from the start, relaxed after contact, raised again by the push.
    tau = per_operator("relax_time")
    after = np.maximum(time - relax, 0.0)
    load_level = np.where(time < relax, 1.0, np.exp(-after / tau))
    push_level = np.where(time < relax, 0.0, 1.0 - np.exp(-after / tau))
    tether = np.array([c.tether_force for c in conditions], dtype=float)
    load = np.linalg.norm(tether, axis=1)[:, None]
    press = load + column([c.insertion_resistance for c in conditions])  # the part takes it now
    activation = np.clip(
        per_operator("relaxed_activation")
        + per_operator("load_gain") * load * load_level
        + per_operator("push_gain") * press * push_level,
        0.0,
        1.0,
    )

    # K_hat: equations 1-11 from the recorded posture and EMG (``Demonstration.model_eig``: the
    # model's axes back in the task frame), one call per subject (the parameters are its own).
    r_sh = (elbow - shoulder) @ np.swapaxes(rotation, 1, 2)
    eigenvalues = np.empty_like(hand)
    axes = np.empty(hand.shape + (3,))
    for subject in sorted({operator.subject for operator in operators}):
        rows = [i for i, operator in enumerate(operators) if operator.subject == subject]
        eigenvalues[rows], axes_sh = endpoint_stiffness_eig(
            l_sh[rows], r_sh[rows], activation[rows], SUBJECTS[subject]
        )
        axes[rows] = np.swapaxes(rotation[rows], 1, 2)[:, None] @ axes_sh

    # True stiffness: the arm's (model structure, personal deviation) + the selective parts.
    deviation = np.array([rotation_matrix(*o.deviation_rotation) for o in operators])[:, None]
    log_scale = np.array([o.deviation_log_scale for o in operators])[:, None, :]
    arm = compose_spd(eigenvalues * np.exp(log_scale), deviation @ axes)
    direction = np.divide(tether, load, out=np.zeros_like(tether), where=load > 0)
    along_cable = direction[:, :, None] * direction[:, None, :]  # no cable: no selective part
    selective = (load / per_operator("load_deflection") * load_level)[..., None, None] * (
        along_cable[:, None]
    )
    push_stiffness = press / per_operator("push_deflection") * push_level
    selective += push_stiffness[..., None, None] * np.outer(VERTICAL, VERTICAL)
    expert = arm + selective
    return [
        StrategyDemonstration(
            demonstration=Demonstration.trusted(
                time=time,
                shoulder=shoulder[i],
                elbow=elbow[i],
                hand=hand[i],
                activation=activation[i],
                shoulder_rotation=rotation[i],
                grip_offset=DEFAULT_GRIP_OFFSET.copy(),
            ),
            operator=operator,
            conditions=conditions[i],
            expert_stiffness=expert[i],
            prior_eigenvalues=eigenvalues[i],
            prior_axes=axes[i],
            contact_time=float(contact[i, 0]),
            touch_time=float(touch[i, 0]),
            relax_time=float(relax[i, 0]),
            push_time=float(push[i, 0]),
        )
        for i, operator in enumerate(operators)
    ]


PRIOR_FEATURES = ("load", "activation", "log_major", "subject", "touch", "drop")


def prior_features(demonstrations: list[StrategyDemonstration]) -> dict[str, np.ndarray]:
    """What a learner can read from ``K_hat`` (and the EMG behind it) about each demonstration's
    hidden episode, next to the episode's truth: the cable's pull (``load``, N) and the upper-arm
    co-contraction and K_hat's major eigenvalue (log N/m) 0.1 s before the peg meets the part; the
    time it meets the part (``touch``, s) and the time of K_hat's steepest drop (``drop``, s);
    the subject's index."""
    rows = []
    for d in demonstrations:
        eigenvalues, _ = d.prior_eig()
        time = d.demonstration.time
        k = np.searchsorted(time, d.touch_time - 0.1)
        rows.append(
            (
                np.linalg.norm(d.conditions.tether_force),
                d.demonstration.activation[k],
                np.log(eigenvalues[k, 0]),
                "ABCD".find(d.operator.subject),
                d.touch_time,
                time[int(np.argmin(np.diff(eigenvalues[:, 0])))],
            )
        )
    return dict(zip(PRIOR_FEATURES, np.array(rows, dtype=float).T, strict=True))


def prior_expert_gap(
    demonstrations: list[StrategyDemonstration], every: int = 5
) -> tuple[StiffnessComparison, dict[str, StiffnessComparison]]:
    """``K_hat`` against ``K_star`` with the paper's section-4 figures in the shoulder frame, on
    every ``every``-th sample: over all demonstrations, and per subject."""
    samples = []
    for d in demonstrations:
        to_shoulder = d.demonstration.to_shoulder_frame
        prior = to_shoulder(compose_spd(*d.prior_eig()))[::every]
        samples.append((d.operator.subject, prior, to_shoulder(d.expert_stiffness)[::every]))
    return compare_by_subject(samples)


def compare_by_subject(
    samples: Sequence[tuple[str, np.ndarray, np.ndarray]],
) -> tuple[StiffnessComparison, dict[str, StiffnessComparison]]:
    """``compare_stiffness`` of model against measured stiffness, ``(subject, K_model (n, 3, 3),
    K_measured (n, 3, 3))`` per demonstration: pooled over all of them, and per subject."""

    def compare(rows: list) -> StiffnessComparison:
        return compare_stiffness(
            np.concatenate([row[1] for row in rows]), np.concatenate([row[2] for row in rows])
        )

    subjects = sorted({row[0] for row in samples})
    return compare(list(samples)), {
        s: compare([row for row in samples if row[0] == s]) for s in subjects
    }
