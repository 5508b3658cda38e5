"""Human arm active endpoint stiffness (Wu, Zhao, Kim, Ajoudani): the model, its identification,
its error metrics, stiffness estimation from perturbations, EMG processing, demonstrations and the
human strategy model that generates them.

Needs only NumPy and SciPy, so the model can be used without MuJoCo or torch.
"""

from human_prior.demonstration import Demonstration, load_demonstration
from human_prior.emg import co_contraction, emg_activation, emg_envelope, mvc_level
from human_prior.estimation import (
    PROTOCOL_DIRECTIONS,
    directional_stiffness,
    estimate_stiffness,
    stiffness_from_directional,
)
from human_prior.identify import IdentificationResult, identify
from human_prior.kinematics import elbow_position
from human_prior.metrics import (
    StiffnessComparison,
    compare_stiffness,
    ellipse_area_error,
    log_frobenius,
    model_error,
    principal_axis_angle_error,
    spd_exp,
    spd_log,
)
from human_prior.model import (
    PAPER_MODEL_ERROR,
    SUBJECTS,
    ArmModelParams,
    arm_geometry,
    endpoint_stiffness,
    endpoint_stiffness_eig,
    endpoint_stiffness_log,
    principal_axes,
    rotate_stiffness,
)
from human_prior.strategy import (
    Operator,
    StrategyConfig,
    StrategyDemonstration,
    TaskConditions,
    demonstrate,
    demonstrate_many,
    sample_operator,
)

__all__ = [
    "PAPER_MODEL_ERROR",
    "Demonstration",
    "Operator",
    "StrategyConfig",
    "StrategyDemonstration",
    "TaskConditions",
    "demonstrate",
    "demonstrate_many",
    "load_demonstration",
    "sample_operator",
    "PROTOCOL_DIRECTIONS",
    "SUBJECTS",
    "ArmModelParams",
    "IdentificationResult",
    "StiffnessComparison",
    "arm_geometry",
    "co_contraction",
    "compare_stiffness",
    "directional_stiffness",
    "elbow_position",
    "ellipse_area_error",
    "emg_activation",
    "emg_envelope",
    "endpoint_stiffness",
    "endpoint_stiffness_eig",
    "endpoint_stiffness_log",
    "estimate_stiffness",
    "identify",
    "log_frobenius",
    "model_error",
    "mvc_level",
    "principal_axes",
    "principal_axis_angle_error",
    "rotate_stiffness",
    "spd_exp",
    "spd_log",
    "stiffness_from_directional",
]
