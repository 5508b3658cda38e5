"""The benchmark's runs: one PPO training per (learner, seed), evaluated at regular intervals on the
fixed evaluation episodes (the learning curve) and once at the end on more of them, executed in a
local process pool or as Ray tasks. A learner (``LEARNERS``) is an action mode with env and PPO
options: the four modes, and the controls that separate what the prior informs from where it
starts a learner.

Results folder semantics (the same for both executors): a run's curve is written atomically to
``runs/<learner>-s<seed>/curve.json`` when, and only when, the run finished. A re-run skips runs
whose curve matches the requested budget and evaluation settings, and redoes runs that died half way
(their folder has no curve; it is wiped first), so no result is lost or counted twice.

Stopping (Ctrl-C or SIGTERM to the parent; SIGTERM to a worker too): every running training stops
at its next env step without writing a curve, finished runs keep theirs, and ``execute`` raises
``StoppedError``; the next run of the same study redoes only the unfinished runs.
"""

from __future__ import annotations

import json
import multiprocessing
import os
import shutil
import signal
import time
from collections.abc import Callable, Iterable
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch

from agents.evaluation import EPISODE_SETS, evaluate_model, evaluation_seeds
from agents.ppo import N_ENVS
from agents.stiffness_choices import constant_entry, reference_entries
from train.callbacks import FixedEpisodeEvaluation
from train.cli import RunError, StoppedError, StopRequest, read_json, signal_name, write_json_atomic
from train.run import learn, start_training

# The best constant of each robot's stiffness map (N/m), as the map stored it: CMA-ES's best on its
# search episodes ("best constant #1" of `python train/stiffness_map.py --episodes 200 --workers 2
# [--robot arm]`, whose `best_constant.json` is copied to `train/best_constants/<robot>.json`;
# README). The start of "scratch from the best constant" (a well-tuned engineer's starting point)
# and the study's best-constant row.
BEST_CONSTANTS_DIR = Path(__file__).parent / "best_constants"


def read_best_constants(folder: Path = BEST_CONSTANTS_DIR) -> dict[str, tuple]:
    """Each stored robot's best constant (3x3, N/m) from ``folder/<robot>.json``."""
    constants = {}
    for path in sorted(folder.glob("*.json")):
        record = read_json(path, "stored best constant")
        if record.get("robot") != path.stem:
            raise RunError(f"{path}: robot {record.get('robot')!r} is not the file's {path.stem!r}")
        constants[path.stem] = tuple(tuple(float(v) for v in row) for row in record["stiffness"])
    return constants


BEST_CONSTANTS = read_best_constants()
BEST_CONSTANT = BEST_CONSTANTS["floating_peg"]

NON_LEARNED_ROWS = (
    "pure model K_hat",
    "expert replay K_star",
    "expert replay, another episode's K_star",
    "expert replay, population-mean K_star",
    "scripted force-triggered switch",
)


def non_learned_entries(robot: str = "floating_peg") -> list:
    """The study's non-learned rows as stiffness-map entries: the pure model, the expert replay,
    its two controls, the scripted switch and the robot's best constant ("best constant"; none
    for a robot without a stiffness map)."""
    entries = [e for e in reference_entries() if e.name in NON_LEARNED_ROWS]
    if robot in BEST_CONSTANTS:
        entries.append(constant_entry("best constant", np.array(BEST_CONSTANTS[robot])))
    return entries


@dataclass(frozen=True)
class Learner:
    """A PPO set-up of the study: an action mode, env options and PPO options, and the question
    it answers."""

    name: str
    mode: str
    env: tuple = ()  # (key, value) pairs for the env
    ppo: tuple = ()  # (key, value) pairs for agents.ppo.ppo_settings
    role: str = ""
    tuned_as: str = ""  # the learner whose tuned setting this one runs at (a control's partner)

    def env_kwargs(self) -> dict[str, Any]:
        kwargs = {"mode": self.mode} | dict(self.env)
        if "origin_stiffness" in kwargs:
            kwargs["origin_stiffness"] = [list(row) for row in kwargs["origin_stiffness"]]
        return kwargs


LEARNERS = {
    learner.name: learner
    for learner in (
        Learner(
            "residual",
            "residual",
            role="fine-tunes the human prior K_hat(t): the log-Euclidean correction in the "
            "prior's axes (the frame the tuning chose)",
            tuned_as="residual-prior-axes",
        ),
        Learner(
            "residual-prior-axes",
            "residual",
            env=(("residual_parameterization", "log_euclidean"), ("residual_frame", "prior")),
            role="log-Euclidean correction of K_hat written in the prior's own axes",
        ),
        Learner(
            "residual-task-frame",
            "residual",
            env=(("residual_parameterization", "log_euclidean"), ("residual_frame", "task")),
            role="log-Euclidean correction of K_hat written in the task frame (the wrist sensor's)",
        ),
        Learner(
            "residual-eigen",
            "residual",
            env=(("residual_parameterization", "eigen"),),
            role="v2's residual: eigenvalue factors e^(beta a) and a turn of the prior's axes",
        ),
        Learner("prior", "prior", role="full authority, observes and is pulled towards K_hat"),
        Learner("scratch", "scratch", role="full authority, no prior"),
        Learner("diagonal", "diagonal", role="task-frame diagonal gains (robosuite variable_kp)"),
        Learner(
            "scratch-best-constant",
            "scratch",
            env=(("origin_stiffness", BEST_CONSTANT),),
            role="control: scratch started at the best constant (an engineer's start)",
        ),
        Learner(
            "residual-shuffled",
            "residual",
            env=(("stiffness_source", "shuffled"),),
            role="control: residual on another episode's prior (same quality, no information)",
            tuned_as="residual",
        ),
        Learner(
            "residual-mean",
            "residual",
            env=(("stiffness_source", "mean"),),
            role="control: residual on the population-mean prior",
            tuned_as="residual",
        ),
        Learner(
            "residual-observes-mean",
            "residual",
            env=(("observed_prior", "mean"),),
            role="control: residual on its own prior, observing the population mean's",
            tuned_as="residual",
        ),
        Learner(
            "residual-observes-none",
            "residual",
            env=(("observed_prior", "none"),),
            role="control: residual on its own prior, its prior fields held at zero",
            tuned_as="residual",
        ),
        Learner(
            "scratch-action-noise",
            "scratch",
            ppo=(("noise_units", "action"),),
            role="exploration: scratch with the same noise per action unit as the residual "
            "(2.8x more in stiffness units)",
        ),
        Learner(
            "residual-beta2",
            "residual",
            env=(("residual_parameterization", "eigen"), ("beta", 2.0)),
            role="plateau (bounds): v2's residual with eigenvalue factors up to e^2",
            tuned_as="residual-eigen",
        ),
        Learner(
            "residual-noise2",
            "residual",
            ppo=(("noise_log_stiffness", 0.6), ("noise_rotation", 0.36)),
            role="plateau (exploration): the residual with twice the initial noise",
        ),
        Learner(
            "scratch-noise2",
            "scratch",
            ppo=(("noise_log_stiffness", 0.6), ("noise_rotation", 0.36)),
            role="exploration: scratch with twice the initial noise (the fair partner of "
            "residual-noise2)",
        ),
        Learner(
            "residual-no-rotation",
            "residual",
            env=(("residual_parameterization", "eigen"), ("residual_rotation", False)),
            role="plateau (time-varying axes): v2's eigenvalue factors only, on the prior's axes",
            tuned_as="residual-eigen",
        ),
    )
}
LEARNED_MODES = ("residual", "prior", "scratch", "diagonal")

# Each tuned learner's choice of `python train/tune.py --workers 2 --learners residual-prior-axes
# residual-task-frame residual-eigen scratch` (README "Tuning"; results/tuning/tuning.json): PPO
# settings over agents.ppo.ppo_settings, chosen on tuning seeds and calibration episodes. Score
# (IQM over 3 seeds of the success at 125k-150k steps, 50 calibration episodes) in the comments.
TUNED: dict[str, dict[str, float]] = {
    # 88.7% (noise 0.6: 77.3%; lr 1e-3: 79.7%)
    "residual-prior-axes": dict(noise_log_stiffness=1.2, noise_rotation=0.72, learning_rate=3e-4),
    # 88.3% (noise 0.6: 75.7%; lr 1e-3: 82.0%)
    "residual-task-frame": dict(noise_log_stiffness=1.2, noise_rotation=0.72, learning_rate=3e-4),
    # 75.3% (noise 0.6: 64.7%; lr 1e-3: 69.3%)
    "residual-eigen": dict(noise_log_stiffness=1.2, noise_rotation=0.72, learning_rate=3e-4),
    # 65.7% (lr 3e-4: 62.0%; noise 0.6: 39.7%)
    "scratch": dict(noise_log_stiffness=1.2, noise_rotation=0.72, learning_rate=1e-3),
}


def tuned_settings(learner: str) -> tuple:
    """The PPO settings ``learner`` runs at in a tuned study: its own tuning's choice, or that of
    the learner it is a control of (``Learner.tuned_as``)."""
    if learner not in LEARNERS:
        raise RunError(f"learner must be one of {sorted(LEARNERS)}, got {learner!r}")
    name = learner
    while name not in TUNED and LEARNERS[name].tuned_as:
        name = LEARNERS[name].tuned_as
    if name not in TUNED:
        raise RunError(
            f"learner {learner!r} has no tuned setting (tuned: {sorted(TUNED)}); tune it with "
            "train/tune.py or run the study at equal settings (without --tuned)"
        )
    return tuple(TUNED[name].items())


@dataclass(frozen=True)
class RunSpec:
    learner: str
    seed: int
    budget: int  # env steps
    eval_interval: int  # env steps between the learning curve's evaluations
    eval_episodes: int  # episodes of each learning-curve evaluation
    final_episodes: int = 200  # episodes of the final evaluation (0: none, as in tuning runs)
    n_envs: int = N_ENVS
    robot: str = "floating_peg"
    ppo: tuple = ()  # (key, value) PPO settings over the learner's own: a tuning setting
    tag: str = ""  # names ``ppo`` in the run's key
    eval_set: str = "evaluation"  # the curve's episodes (tuning runs: "calibration")

    def __post_init__(self) -> None:
        if self.learner not in LEARNERS:
            raise RunError(f"learner must be one of {sorted(LEARNERS)}, got {self.learner!r}")
        if self.eval_set not in EPISODE_SETS:
            raise RunError(f"eval_set must be one of {sorted(EPISODE_SETS)}, got {self.eval_set!r}")
        if self.final_episodes < 0:
            raise RunError(f"final_episodes must be >= 0, got {self.final_episodes}")
        if self.ppo and not self.tag:
            raise RunError(f"a run with PPO settings {self.ppo} needs a tag for its key")
        if self.robot != "floating_peg" and "origin_stiffness" in dict(LEARNERS[self.learner].env):
            raise RunError(
                f"learner {self.learner!r} starts at the floating peg's best constant; it is not "
                f"defined for robot {self.robot!r}"
            )

    def env_kwargs(self) -> dict[str, Any]:
        return LEARNERS[self.learner].env_kwargs() | {"robot": self.robot}

    def ppo_overrides(self) -> dict[str, Any]:
        """The run's PPO settings over :func:`agents.ppo.ppo_settings`: the learner's, then the
        spec's own."""
        return dict(LEARNERS[self.learner].ppo) | dict(self.ppo)

    @property
    def key(self) -> str:
        return "-".join(filter(None, (self.learner, self.tag, f"s{self.seed}")))

    def settings(self) -> dict[str, Any]:
        """The spec as its curve records it (JSON types: tuples become lists)."""
        return json.loads(json.dumps(asdict(self)))


def curve_path(out: Path, spec: RunSpec) -> Path:
    return out / "runs" / spec.key / "curve.json"


def is_complete(out: Path, spec: RunSpec) -> bool:
    """Whether the run has its curve, for these settings. Curves are written atomically, so a
    corrupt one was damaged from outside: an error, not silently redone (that would wipe it)."""
    path = curve_path(out, spec)
    if not path.is_file():
        return False
    record = read_json(path, "curve")
    if not isinstance(record, dict):
        raise RunError(f"corrupt curve {path}: not a JSON object; delete it to redo the run")
    recorded = record.get("spec")
    if isinstance(recorded, dict):  # curves written before these fields existed
        recorded = {
            "robot": "floating_peg",
            "ppo": [],
            "tag": "",
            "eval_set": "evaluation",
        } | recorded
    return recorded == spec.settings()


class WorkerStop:
    """A pool worker's stop request: the parent's event (set on the parent's Ctrl-C or SIGTERM)
    or a SIGTERM sent to the worker itself. Ctrl-C in a terminal reaches every process of the
    group; the workers leave it to the parent."""

    def __init__(self) -> None:
        self.event: Any = None
        self.signalled = False

    def install(self, event: Any) -> None:
        self.event = event
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        signal.signal(signal.SIGTERM, self._handle)

    def _handle(self, signum: int, frame: object) -> None:
        self.signalled = True

    def requested(self) -> bool:
        return self.signalled or (self.event is not None and self.event.is_set())


_WORKER_STOP = WorkerStop()


def _init_worker(event: Any) -> None:
    _WORKER_STOP.install(event)


def _train_in_pool(spec: RunSpec, out_text: str) -> dict[str, Any] | None:
    """A pool worker's run; ``None`` when a stop was requested before it finished."""
    if _WORKER_STOP.requested():
        return None
    return train_and_evaluate(spec, out_text, _WORKER_STOP.requested)


def train_and_evaluate(
    spec: RunSpec, out_text: str, stop_requested: Callable[[], bool] | None = None
) -> dict[str, Any] | None:
    """One run (executed in a worker process or a Ray task). Returns its record, or ``None``
    when ``stop_requested()`` ended the training early: then no curve is written (the folder's
    progress file marks the run as half finished, to be redone)."""
    torch.set_num_threads(1)  # one run per core
    out = Path(out_text)
    folder = curve_path(out, spec).parent
    if folder.exists():  # a run that died half way: start it again from nothing
        shutil.rmtree(folder)
    folder.mkdir(parents=True)
    started = time.time()
    env_kwargs = spec.env_kwargs()
    model, venv = start_training(env_kwargs, spec.n_envs, spec.seed, spec.ppo_overrides())
    evaluation = FixedEpisodeEvaluation(
        spec.eval_interval,
        env_kwargs,
        spec.eval_episodes,
        folder / "progress.json",
        episode_set=spec.eval_set,
    )
    evaluation.init_callback(model)
    evaluation.evaluate_now()  # the starting point (the pure model in residual mode)
    learn(model, [evaluation], spec.budget, stop_requested or (lambda: False))
    finished = model.num_timesteps >= spec.budget  # not stopped on request
    if finished and evaluation.history[-1]["timesteps"] < model.num_timesteps:
        evaluation.evaluate_now()
    venv.close()
    if not finished:
        return None
    final = (
        final_evaluation(model, env_kwargs, spec.final_episodes) if spec.final_episodes else None
    )
    record = {
        "spec": spec.settings(),
        "eval_seeds": [evaluation.seeds[0], evaluation.seeds[-1]],
        "timesteps": [entry["timesteps"] for entry in evaluation.history],
        "success_rate": [entry["success_rate"] for entry in evaluation.history],
        "stiffness_error": [entry["stiffness_error"] for entry in evaluation.history],
        "peak_force": [entry["peak_force"] for entry in evaluation.history],
        "final": final,
        "wall_time_s": time.time() - started,
        "pid": os.getpid(),
    }
    write_curve(out, spec, record)
    return record


def final_evaluation(model: Any, env_kwargs: dict[str, Any], episodes: int) -> dict[str, Any]:
    """The trained policy on ``episodes`` fixed evaluation episodes (the same for every run)."""
    return asdict(evaluate_model(model, env_kwargs, evaluation_seeds(episodes), "final"))


def write_curve(out: Path, spec: RunSpec, record: dict[str, Any]) -> None:
    write_json_atomic(curve_path(out, spec), record)  # a curve is either whole or absent


def execute(
    specs: Iterable[RunSpec],
    out: Path,
    workers: int = 1,
    ray_address: str | None = None,
    on_done: Callable[[RunSpec, dict], None] | None = None,
) -> dict[str, dict[str, Any]]:
    """Run every spec not already complete; return all records (old and new) by key.
    ``StoppedError`` after Ctrl-C or SIGTERM, once the finished runs' curves are saved."""
    specs = list(specs)
    keys = [spec.key for spec in specs]
    if len(set(keys)) != len(keys):
        raise ValueError(f"duplicate runs in the study: {keys}")
    todo = [spec for spec in specs if not is_complete(out, spec)]
    if ray_address is not None:
        new = _execute_ray(todo, out, ray_address, on_done)
    else:
        new = _execute_local(todo, out, workers, on_done)
    records = {}
    for spec in specs:
        if spec.key in new and not is_complete(out, spec):  # a Ray worker without shared disk
            write_curve(out, spec, new[spec.key])
        records[spec.key] = new.get(spec.key) or read_json(curve_path(out, spec), "curve")
    return records


def _stopped(signum: int, finished: int, todo: int) -> StoppedError:
    return StoppedError(
        signum,
        f"stopped by {signal_name(signum)}: {finished} of {todo} runs finished (their curves are "
        "saved); run the same command again to do the others",
    )


def _execute_local(todo, out, workers, on_done):
    results = {}
    if not todo:
        return results
    context = multiprocessing.get_context("spawn")  # no fork after torch/MuJoCo initialised
    stop_event = context.Event()
    with StopRequest((signal.SIGTERM, signal.SIGINT), also=stop_event.set) as request:
        with ProcessPoolExecutor(
            max_workers=max(1, workers),
            mp_context=context,
            initializer=_init_worker,
            initargs=(stop_event,),
        ) as pool:
            futures = {pool.submit(_train_in_pool, spec, str(out)): spec for spec in todo}
            try:
                for future in as_completed(futures):
                    spec, record = futures[future], future.result()
                    if record is not None:
                        results[spec.key] = record
                        if on_done:
                            on_done(spec, record)
            except BaseException:  # a run failed: the others stop instead of running on
                stop_event.set()
                raise
    if request.requested:
        raise _stopped(request.signum, len(results), len(todo))
    return results


def _execute_ray(todo, out, address, on_done):
    import ray

    if not ray.is_initialized():
        try:
            ray.init(address=address, include_dashboard=False, log_to_driver=False)
        except (ConnectionError, ValueError, RuntimeError) as error:
            raise RunError(
                f"--ray-address {address!r}: cannot start or reach Ray: {error}"
            ) from error
    task = ray.remote(num_cpus=1)(train_and_evaluate)
    pending = {task.remote(spec, str(out.resolve())): spec for spec in todo}
    results = {}
    with StopRequest((signal.SIGTERM, signal.SIGINT)) as request:
        while pending and not request.requested:
            done, _ = ray.wait(list(pending), num_returns=1, timeout=1.0)
            for ref in done:
                spec = pending.pop(ref)
                results[spec.key] = ray.get(ref)
                if on_done:
                    on_done(spec, results[spec.key])
        for ref in pending:  # a cancelled task dies before writing its curve
            ray.cancel(ref)
    if request.requested:
        raise _stopped(request.signum, len(results), len(todo))
    return results
