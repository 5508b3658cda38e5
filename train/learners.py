"""The study's learners, one record each (``Learner``): its PPO set-up (an action mode, env options,
PPO options), the question it answers, its group in the study, its colour in the figures, the
pairs it is compared in and whose tuning it takes. The study (``train/benchmark.py``), its
statistics (``train.analysis``), its figures and the tuning (``train/tune.py``) read these
records, so that a new learner is one entry here. (The non-learned rows beside them and each
robot's best constant are ``train.stored``'s.)"""

from __future__ import annotations

from agents.ppo import EXPLORATION
from train.learner_record import GROUPS, THE_BEST_CONSTANT, Learner, Pair
from train.stored import BEST_CONSTANT as BEST_CONSTANT  # the scripts read these from here
from train.stored import BEST_CONSTANTS as BEST_CONSTANTS
from train.stored import best_constant
from train.stored import non_learned_entries as non_learned_entries

# The own K_hat's time course on the best constant's level (residual-recentred and its control).
RECENTRED_ON_BEST_CONSTANT = (
    ("stiffness_source", "recentred"),
    ("constant_stiffness", THE_BEST_CONSTANT),
)
TWICE_THE_NOISE = tuple(
    (key, 2 * EXPLORATION[key]) for key in ("noise_log_stiffness", "noise_rotation")
)

LEARNERS = {
    learner.name: learner
    for learner in (
        Learner(
            "residual",
            "residual",
            "tab:orange",
            "main",
            role="fine-tunes the human prior K_hat(t): the log-Euclidean correction in the "
            "prior's axes (the frame the tuning chose)",
            tuned_as="residual-prior-axes",
        ),
        Learner(
            "prior",
            "prior",
            "tab:purple",
            "main",
            role="full authority, observes and is pulled towards K_hat",
            pairs=("residual > prior: residual, or full authority pulled towards the prior?",),
            tuned=True,
        ),
        Learner(
            "scratch",
            "scratch",
            "tab:gray",
            "main",
            role="full authority, no prior",
            pairs=(
                "residual > scratch: does the human prior help against learning from nothing?",
                "prior > scratch: does observing the prior help a full-authority learner?",
            ),
            on_curve=("residual > scratch",),
            tuned=True,
        ),
        Learner(
            "diagonal",
            "diagonal",
            "tab:blue",
            "main",
            role="task-frame diagonal gains (robosuite variable_kp)",
            pairs=("residual > diagonal: the prior, or the gains most users would try first?",),
            tuned=True,
        ),
        Learner(
            "scratch-best-constant",
            "scratch",
            "tab:green",
            "control",
            env=(("origin_stiffness", THE_BEST_CONSTANT),),
            role="control: scratch started at the best constant (an engineer's start)",
            pairs=(
                "residual > scratch-best-constant: the prior, or an engineer's best constant as "
                "start?",
            ),
            tuned=True,
        ),
        Learner(
            "residual-best-constant",
            "residual",
            "limegreen",
            "control",
            env=(("stiffness_source", "constant"), ("constant_stiffness", THE_BEST_CONSTANT)),
            role="control: the same residual on the best constant instead of K_hat(t) (a base "
            "that is not the human's; it observes the constant)",
            pairs=(
                "residual > residual-best-constant: the same residual: on the human schedule, or "
                "on the best constant?",
                "residual-best-constant > scratch-best-constant: from the best constant: the "
                "bounded residual, or full authority?",
            ),
            on_curve=("residual > residual-best-constant",),
        ),
        Learner(
            "residual-flattened",
            "residual",
            "coral",
            "control",
            env=(("stiffness_source", "flattened"),),
            role="control: the same residual on the time-average of the episode's own K_hat (the "
            "human's level without its time course; it observes that constant)",
            pairs=(
                "residual > residual-flattened: the human level: does the human prior's time "
                "course help the residual?",
                "residual-best-constant > residual-flattened: a constant base: the best constant, "
                "or the human prior's time-average?",
            ),
        ),
        Learner(
            "residual-recentred",
            "residual",
            "darkseagreen",
            "control",
            env=RECENTRED_ON_BEST_CONSTANT,
            role="control: the same residual on the episode's K_hat time course moved onto the "
            "best constant's level (the human's shape without its level)",
            pairs=(
                "residual-recentred > residual-best-constant: the best constant's level: does the "
                "human prior's time course help the residual?",
                "residual-recentred > residual: the human time course: on the best constant's "
                "level, or on the human's?",
            ),
        ),
        Learner(
            "residual-shuffled",
            "residual",
            "tab:red",
            "control",
            env=(("stiffness_source", "shuffled"),),
            role="control: residual on another episode's prior (same quality, no information)",
            pairs=(
                "residual > residual-shuffled: information: this episode's prior, or another's?",
            ),
            tuned_as="residual",
        ),
        Learner(
            "residual-best-constant-observes-own",
            "residual",
            "olivedrab",
            "extra",
            env=(
                ("stiffness_source", "constant"),
                ("constant_stiffness", THE_BEST_CONSTANT),
                ("observed_prior", "own"),
            ),
            role="control: the residual on the best constant, observing the episode's own K_hat "
            "(the human schedule as information, not as the base)",
            pairs=(
                "residual-best-constant-observes-own > residual-best-constant: on the best "
                "constant: does observing the human schedule help?",
            ),
            tuned_as="residual-best-constant",
        ),
        Learner(
            "residual-recentred-constant-setting",
            "residual",
            "seagreen",
            "extra",
            env=RECENTRED_ON_BEST_CONSTANT,
            role="control: residual-recentred at the constant-base residual's tuned setting (the "
            "two then differ only in the base)",
            pairs=(
                "residual-recentred-constant-setting > residual-best-constant: at one setting: the "
                "best constant's level with the human time course, or without?",
            ),
            tuned_as="residual-best-constant",
        ),
        Learner(
            "residual-recentred-task-frame",
            "residual",
            "darkcyan",
            "extra",
            env=(*RECENTRED_ON_BEST_CONSTANT, ("residual_frame", "task")),
            role="control: residual-recentred with its correction written in the task frame "
            "(the human time course's axes turn over the episode; the task frame does not)",
            pairs=(
                "residual-recentred-task-frame > residual-best-constant: the best constant's "
                "level, the correction in the task frame: does the time course help?",
                "residual-recentred-task-frame > residual-recentred: the human time course on the "
                "best constant: the correction in the task frame or the prior's turning axes?",
            ),
        ),
        Learner(
            "residual-recentred-task-frame-mean",
            "residual",
            "cadetblue",
            "extra",
            env=(
                ("stiffness_source", "recentred-mean"),
                ("constant_stiffness", THE_BEST_CONSTANT),
                ("residual_frame", "task"),
            ),
            role="control: residual-recentred-task-frame on the population mean's K_hat time "
            "course instead of the episode's own (information on the best constant's level)",
            pairs=(
                "residual-recentred-task-frame > residual-recentred-task-frame-mean: information "
                "on the best constant's level: this episode's time course, or the population "
                "mean's?",
            ),
            tuned_as="residual-recentred-task-frame",
        ),
        Learner(
            "scratch-low-lr",
            "scratch",
            "crimson",
            "extra",
            ppo=(("learning_rate", 3e-4),),
            role="control (long budgets): scratch at its tuning's runner-up learning rate, 3e-4 "
            "(the tuning chose 1e-3 at 150k steps; a faster rate may not hold to 1M)",
            pairs=(
                "residual > scratch-low-lr: against scratch at its slower learning rate (long "
                "budgets)",
                "scratch-low-lr > scratch: scratch: the slower learning rate, or the tuned one?",
            ),
            on_curve=("residual > scratch-low-lr",),
            tuned_as="scratch",
        ),
        Learner(
            "residual-mean",
            "residual",
            "tab:pink",
            "extra",
            env=(("stiffness_source", "mean"),),
            role="control: residual on the population-mean prior",
            pairs=(
                "residual > residual-mean: information: this episode's prior, or the population's "
                "mean?",
            ),
            tuned_as="residual",
        ),
        Learner(
            "residual-observes-mean",
            "residual",
            "orchid",
            "extra",
            env=(("observed_prior", "mean"),),
            role="control: residual on its own prior, observing the population mean's",
            pairs=(
                "residual-observes-mean > residual: observation: on its own prior, seeing the "
                "population mean's instead of its own",
            ),
            tuned_as="residual",
        ),
        Learner(
            "residual-observes-none",
            "residual",
            "teal",
            "extra",
            env=(("observed_prior", "none"),),
            role="control: residual on its own prior, its prior fields held at zero",
            pairs=(
                "residual-observes-none > residual: observation: on its own prior, its prior "
                "fields held at zero",
            ),
            tuned_as="residual",
        ),
        Learner(
            "scratch-action-noise",
            "scratch",
            "tab:olive",
            "extra",
            ppo=(("noise_units", "action"),),
            role="exploration: scratch with the same noise per action unit as the residual "
            "(2.8x more in stiffness units)",
            pairs=(
                "scratch-action-noise > scratch: exploration: 2.8x more noise in stiffness units",
            ),
        ),
        Learner(
            "residual-beta2",
            "residual",
            "tab:brown",
            "extra",
            env=(("residual_parameterization", "eigen"), ("beta", 2.0)),
            role="plateau (bounds): v2's residual with eigenvalue factors up to e^2",
            pairs=(
                "residual-beta2 > residual: plateau (bounds): does a wider residual go further?",
            ),
            tuned_as="residual-eigen",
        ),
        Learner(
            "residual-noise2",
            "residual",
            "tab:cyan",
            "extra",
            ppo=TWICE_THE_NOISE,
            role="plateau (exploration): the residual with twice the initial noise",
            pairs=(
                "residual-noise2 > residual: plateau (exploration): does more initial noise help?",
            ),
        ),
        Learner(
            "residual-no-rotation",
            "residual",
            "darkblue",
            "extra",
            env=(("residual_parameterization", "eigen"), ("residual_rotation", False)),
            role="plateau (time-varying axes): v2's eigenvalue factors only, on the prior's axes",
            pairs=(
                "residual-no-rotation > residual: plateau (axes): does turning the axes help or "
                "hurt?",
            ),
            tuned_as="residual-eigen",
        ),
        Learner(
            "scratch-noise2",
            "scratch",
            "black",
            "extra",
            ppo=TWICE_THE_NOISE,
            role="exploration: scratch with twice the initial noise (the fair partner of "
            "residual-noise2)",
            pairs=(
                "residual-noise2 > scratch-noise2: with twice the noise in both: prior or nothing?",
            ),
        ),
        Learner(
            "residual-prior-axes",
            "residual",
            "darkorange",
            "variant",
            env=(("residual_parameterization", "log_euclidean"), ("residual_frame", "prior")),
            role="log-Euclidean correction of K_hat written in the prior's own axes",
            tuned=True,
        ),
        Learner(
            "residual-task-frame",
            "residual",
            "gold",
            "variant",
            env=(("residual_parameterization", "log_euclidean"), ("residual_frame", "task")),
            role="log-Euclidean correction of K_hat written in the task frame (the wrist sensor's)",
            pairs=(
                "residual-prior-axes > residual-task-frame: the correction in the prior's axes or "
                "the task frame?",
                "residual > residual-task-frame: on the human prior: the correction in the prior's "
                "axes (the study's) or the task frame?",
            ),
            tuned=True,
        ),
        Learner(
            "residual-eigen",
            "residual",
            "saddlebrown",
            "variant",
            env=(("residual_parameterization", "eigen"),),
            role="v2's residual: eigenvalue factors e^(beta a) and a turn of the prior's axes",
            pairs=(
                "residual > residual-eigen: the log-Euclidean residual, or v2's eigen residual?",
            ),
            on_curve=("residual > residual-eigen",),
            tuned=True,
        ),
    )
}


def _check_records() -> None:
    """Every pair names learners that exist, each pair once; no two learners share a colour."""
    keys = [pair.key for pair in PAIRS]
    for pair in PAIRS:
        if {pair.first, pair.second} - set(LEARNERS) or keys.count(pair.key) > 1:
            raise ValueError(f"pair {pair.key!r}: an unknown learner, or listed twice")
    colours = [learner.colour for learner in LEARNERS.values()]
    if len(set(colours)) != len(colours):
        raise ValueError(f"two learners share a colour: {colours}")


def env_kwargs_on(name: str, robot: str, version: str) -> dict:
    """Learner ``name``'s env on ``robot`` and task ``version``: one that builds on the best
    constant builds on that of the robot's map on that version (``train.stored.best_constant``,
    which refuses a robot without one)."""
    learner = LEARNERS[name]
    if not learner.builds_on_the_best_constant:
        return learner.env_kwargs() | {"robot": robot}
    return learner.env_kwargs(best_constant(robot, version)) | {"robot": robot}


def in_group(group: str) -> tuple[str, ...]:
    """The learners of one group, in the records' order."""
    return tuple(name for name, learner in LEARNERS.items() if learner.group == group)


PAIRS: tuple[Pair, ...] = tuple(p for learner in LEARNERS.values() for p in learner.comparisons)
"""The study's questions, in the records' order (the report's order)."""
STUDY = tuple(name for group in GROUPS[:3] for name in in_group(group))
"""The learners a study runs by default: the modes, the controls and the experiments."""
TUNED_LEARNERS = tuple(name for name, learner in LEARNERS.items() if learner.tuned)
"""The learners ``train/tune.py`` tunes by default (the others take one of theirs)."""
_check_records()
