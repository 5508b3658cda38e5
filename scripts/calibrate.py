"""Try a calibration of the task on its calibration episodes only (seeds 2,000,000 + i, never the
evaluation episodes): the rows the task's four requirements are about, for the task as it is and
for each setting given, so that a change of the operator model or of the teleimpedance gain is
judged before the stiffness map is published.

    python scripts/calibrate.py --robot arm --gain 2.3 --gain 2.6 --gain 3.0
    python scripts/calibrate.py --set strategy.load_deflection=0.0015,0.0025
    python scripts/calibrate.py --version v4 --set "coulomb_stop=true force_limit=1e9"  # one row
    python scripts/calibrate.py --robot arm --undo peg --undo lean --undo mount --undo gain
    python scripts/calibrate.py --version v4 --pair-contact 320:5 --pair-contact 180:4:0.3

``--undo`` measures each of ``v2``'s changes on its own: the task with that one change taken back
(``peg``: the square-edged peg, its box restored and its rounded edges out of the collision;
``lean``: the push's lean of ``v1``; ``mount``: the arm's 12 kN/m tool mount across; ``gain``: the
arm at the floating peg's gain). ``--pair-contact NORMAL:FRICTION[:IMPEDANCE]`` tries ``v4``'s
contact pairs with another normal and friction damping and impedance (the task's: 160:5:0.5;
docs/friction.md, "Why the contact opens").

Every setting after the first is paired with it on the same episodes: ``[-L +G]`` after a cell
counts the episodes that row loses and gains against the first setting's (``as it is``).

Rows: the study's non-learned rows but the scripted switch (``train.learners.non_learned_entries``):
the pure model, the expert replay, another episode's and the population-mean ``K_star``, and the
robot's published best constant (after a change that can move the constants, run
``train/stiffness_map.py --episode-set calibration`` for a new CMA-ES search).
"""

from __future__ import annotations

import argparse
import multiprocessing
import sys

import mujoco
import numpy as np

from agents.evaluation import evaluation_seeds, outcomes_text
from agents.stiffness_choices import evaluate_entries_records
from envs.config import override
from envs.robots import ROBOTS
from envs.tasks.peg_in_hole import PegInHoleEnv
from envs.tasks.peg_in_hole.config import DEFAULT_VERSION, VERSIONS
from envs.tasks.peg_in_hole.contact import check_pair_contact, set_pair_contact
from train.cli import parse_setting
from train.learners import non_learned_entries
from train.stored import DEFAULT_ROBOT

V1_LEAN = (0.06, 0.14)  # rad
V1_MOUNT = 12000.0  # N/m, the arm's tool mount across
V1_GAIN = 1.9


def square_peg(model: mujoco.MjModel) -> None:
    """``v1``'s peg in a loaded model: the box down to the tip, the rounded edges out."""
    box = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "peg")
    edges = [
        g
        for g in range(model.ngeom)
        if model.geom_bodyid[g] == model.geom_bodyid[box]
        and model.geom_type[g] == mujoco.mjtGeom.mjGEOM_CAPSULE
    ]
    radius = float(model.geom_size[edges[0], 0])
    towards_tip = np.sign(model.geom_pos[edges[0], 2] - model.geom_pos[box, 2])
    model.geom_size[box, 2] += radius / 2
    model.geom_pos[box, 2] += towards_tip * radius / 2
    # MuJoCo's broad phase reads the bounding box and sphere compiled from the old size
    model.geom_aabb[box, 3:] = model.geom_size[box]
    model.geom_rbound[box] = np.linalg.norm(model.geom_size[box])
    model.geom_contype[edges] = 0
    model.geom_conaffinity[edges] = 0


def stiff_mount(model: mujoco.MjModel) -> None:
    """``v1``'s tool mount on the arm: 12 kN/m across."""
    for name in ("wrist_x", "wrist_y"):
        model.jnt_stiffness[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)] = V1_MOUNT


UNDO = {  # v2's change taken back: (TaskConfig changes, a change of the loaded model)
    "peg": ({}, square_peg),
    "lean": ({"strategy.push_lean": V1_LEAN}, None),
    "mount": ({}, stiff_mount),
    "gain": ({"stiffness_gain": V1_GAIN}, None),
}


def pair_contact(text: str):
    """``NORMAL:FRICTION[:IMPEDANCE]`` (``--pair-contact``) as a change of a loaded ``v4`` model."""
    try:
        values = [float(part) for part in text.split(":")]
        if len(values) not in (2, 3):
            raise ValueError
    except ValueError:
        message = f"--pair-contact must be NORMAL:FRICTION[:IMPEDANCE], got {text!r}"
        raise ValueError(message) from None
    names = ("normal_damping", "friction_damping", "impedance")[: len(values)]
    settings = dict(zip(names, values, strict=True))
    check_pair_contact(**settings)

    def change(model: mujoco.MjModel) -> None:
        set_pair_contact(model, **settings)

    return change


def paired_text(before: list, after: list) -> str:
    """The episodes a setting's row loses and gains against the first setting's, episode by episode
    (the same seeds): ``" [-5 +3]"``."""
    lost = sum(a.success and not b.success for a, b in zip(before, after, strict=True))
    gained = sum(b.success and not a.success for a, b in zip(before, after, strict=True))
    return f" [-{lost} +{gained}]"


def patch_models(change) -> None:
    """Apply ``change`` to every env's model from now on (``None``: the models as they load)
    (workers fork after this)."""
    if change is None:
        return

    def patched(self, *args, **kwargs):
        ORIGINAL_INIT(self, *args, **kwargs)
        change(self.model)

    PegInHoleEnv.__init__ = patched


ORIGINAL_INIT = PegInHoleEnv.__init__


GAIN_RULE = 0.9
"""The gain rule (docs/friction.md, "Calibration"): the smallest gain tried whose expert replay
inserts at least this share of the calibration episodes."""


def gain_rule_line(exact: list[tuple[str, int]], episodes: int) -> str:
    """The expert replay's insertions per setting, exactly (the table rounds to whole percent,
    which can hide a miss of the gain rule by half a point), each against the rule."""
    parts = []
    for name, count in exact:
        verdict = "meets" if count >= GAIN_RULE * episodes else "under"
        parts.append(f"{name} {count} of {episodes} ({100 * count / episodes:.1f}%, {verdict})")
    return f"expert replay against the gain rule (at least {GAIN_RULE:.0%}): " + "; ".join(parts)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--robot", default=DEFAULT_ROBOT, choices=sorted(ROBOTS))
    parser.add_argument("--episodes", type=int, default=200, help="calibration episodes")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--gain", type=float, action="append", default=[], help="a gain to try")
    parser.add_argument(
        "--set",
        action="append",
        default=[],
        help="name=value[,high] to try; several, space-separated, make one setting",
    )
    parser.add_argument("--undo", action="append", default=[], choices=tuple(UNDO))
    parser.add_argument(
        "--pair-contact",
        action="append",
        default=[],
        metavar="NORMAL:FRICTION[:IMPEDANCE]",
        help="v4's contact pairs' normal and friction damping and impedance to try (160:5:0.5)",
    )
    parser.add_argument(
        "--version",
        default=DEFAULT_VERSION,
        choices=tuple(VERSIONS),
        help="the task version calibrated",
    )
    parser.add_argument(
        "--coulomb-stop",
        action="store_true",
        help="also v4 with Coulomb's contact (TaskConfig.coulomb_stop: each contact's normal row "
        "re-solved on its own and its friction on that normal's cone, so that a slip stops as "
        "Coulomb's friction stops it and a slide does not push the contact open; "
        "docs/friction.md)",
    )
    args = parser.parse_args(argv)
    if args.episodes < 1 or args.workers < 1:
        parser.error("--episodes and --workers must be positive")
    if args.pair_contact and VERSIONS[args.version].friction is None:
        parser.error(f"--pair-contact changes v4's contact pairs; {args.version} has none")
    if args.robot != "arm" and {"mount", "gain"} & set(args.undo):
        parser.error("--undo mount and --undo gain are changes of the arm (--robot arm)")
    try:  # name -> (TaskConfig changes, model change)
        settings = {"as it is": ({}, None)}
        settings |= {f"gain {g:g}": ({"stiffness_gain": g}, None) for g in args.gain}
        settings |= {text: (dict(map(parse_setting, text.split())), None) for text in args.set}
        settings |= {f"v2 without its {u}": UNDO[u] for u in args.undo}
        settings |= {f"pairs {text}": ({}, pair_contact(text)) for text in args.pair_contact}
        if args.coulomb_stop:
            settings["Coulomb's contact"] = ({"coulomb_stop": True}, None)
        tasks = {
            name: (override(VERSIONS[args.version], changes), model_change)
            for name, (changes, model_change) in settings.items()
        }
    except (TypeError, ValueError) as error:
        parser.error(str(error))
    entries = [e for e in non_learned_entries(args.robot) if e.kind != "switch"]
    seeds = evaluation_seeds(args.episodes, "calibration")
    print(f"{args.robot} {args.version}, {args.episodes} calibration episodes: success (outcomes)")
    print()
    print("| setting | " + " | ".join(e.name for e in entries) + " |")
    print("|---|" + "---|" * len(entries))
    workers = args.workers
    patched = any(model_change for _, model_change in tasks.values())
    if patched and multiprocessing.get_start_method() != "fork":
        print("(--undo peg/mount patch the model in this process: the rows run in it alone)")
        workers = 1
    baseline = None  # the first setting's records: the others are paired with them
    expert = next(i for i, e in enumerate(entries) if e.name == "expert replay K_star")
    exact = []  # the expert's insertions per setting, as the gain rule reads them
    try:
        for name, (task, model_change) in tasks.items():
            PegInHoleEnv.__init__ = ORIGINAL_INIT
            patch_models(model_change)
            overrides = {"robot": args.robot, "task": task}
            results = evaluate_entries_records(entries, seeds, workers, overrides)
            cells = [
                f"{100 * s.success_rate:.0f}% ({outcomes_text(s.outcomes, ('success',))})"
                + ("" if baseline is None else paired_text(baseline[i], records))
                for i, (s, records) in enumerate(results)
            ]
            baseline = baseline or [records for _, records in results]
            print(f"| {name} | " + " | ".join(cells) + " |", flush=True)
            exact.append((name, results[expert][0].outcomes.get("success", 0)))
    finally:  # a caller's envs (a test's, a notebook's) load as before
        PegInHoleEnv.__init__ = ORIGINAL_INIT
    print()
    print(gain_rule_line(exact, len(seeds)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
