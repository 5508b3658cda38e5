"""The study's runs: their spec (``RunSpec``), their training and their executors. One PPO
training per (learner, seed), evaluated at regular intervals on the fixed evaluation episodes (the
learning curve) and once at the end on more of them, executed in a local process pool or as Ray
tasks (``execute``). ``train/benchmark.py`` (the command line) says which runs a study has;
``train/tune.py`` runs its settings through here too. A run is a learner
(``train.learners.LEARNERS``: an action mode with env and PPO options), a seed
and a budget (``RunSpec``), trained by the one training run of ``train.run``.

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

import torch

from agents.evaluation import evaluate_model, evaluation_seeds
from envs.tasks.peg_in_hole.config import VERSIONS
from train.callbacks import ClippedSamples, FixedEpisodeEvaluation
from train.cli import RunError, StoppedError, StopRequest, read_json, signal_name, write_json_atomic
from train.learners import LEARNERS, env_kwargs_on
from train.run import learn, start_training
from train.run_config import (
    DEFAULTS,
    STUDY_VERSION,
    RunConfig,
    env_kwargs_of,
    env_of,
    override,
)

SPEC_PATHS = {
    "evaluation.curve_interval": "eval_interval",
    "evaluation.curve_episodes": "eval_episodes",
    "evaluation.final_episodes": "final_episodes",
    "evaluation.episode_set": "eval_set",
    "budget.total_timesteps": "budget",
    "budget.n_envs": "n_envs",
    "seed": "seed",
}
"""The run config tree's paths that a ``RunSpec`` field sets, and the field."""


@dataclass(frozen=True)
class RunSpec:
    """One run of the study or the tuning, in the form its curve records (``settings``; the
    form ``is_complete`` compares): a view of the run config tree it trains with
    (``run_config``), whose defaults it takes."""

    learner: str
    seed: int
    budget: int  # env steps
    eval_interval: int  # env steps between the learning curve's evaluations
    eval_episodes: int  # episodes of each learning-curve evaluation
    final_episodes: int = DEFAULTS.evaluation.final_episodes  # 0: none, as in tuning runs
    n_envs: int = DEFAULTS.budget.n_envs
    robot: str = DEFAULTS.env.robot
    ppo: tuple = ()  # (key, value) PPO settings over the learner's own: a tuning setting
    tag: str = ""  # names ``ppo`` in the run's key
    eval_set: str = DEFAULTS.evaluation.episode_set  # the curve's (tuning runs: "calibration")
    version: str = STUDY_VERSION  # the task's

    def __post_init__(self) -> None:
        if self.learner not in LEARNERS:
            raise RunError(f"learner must be one of {sorted(LEARNERS)}, got {self.learner!r}")
        if self.ppo and not self.tag:
            raise RunError(f"a run with PPO settings {self.ppo} needs a tag for its key")
        if self.version not in VERSIONS:  # before the version's best constant is looked up
            raise RunError(f"version must be one of {sorted(VERSIONS)}, got {self.version!r}")
        # the tree's checks (the curve's episode set, the counts ...), naming the field; a
        # learner on a best constant its robot's map lacks is refused there too (RunError)
        try:
            self.run_config()
        except ValueError as error:
            raise RunError(f"run {self.key}: {error}") from None

    def env_kwargs(self) -> dict[str, Any]:
        """The learner's env on the spec's robot, a learner that builds on the best constant on
        that of the robot's map on the spec's version."""
        return env_kwargs_on(self.learner, self.robot, self.version)

    def ppo_overrides(self) -> dict[str, Any]:
        """The run's PPO settings over :func:`agents.ppo.ppo_settings`: the learner's, then the
        spec's own."""
        return dict(LEARNERS[self.learner].ppo) | dict(self.ppo)

    def run_config(self) -> RunConfig:
        """The run config tree the run trains with (``train_and_evaluate``): its learner's env
        on the spec's task version and robot, its PPO settings, budget, curve, final evaluation
        and seed; its tuning source as its tag names it (``tuned``, ``tuned-<robot>``)."""
        tuned_on = self.tag.removeprefix("tuned-") if self.tag.startswith("tuned-") else ""
        changes = {
            "env": env_of(self.env_kwargs(), self.version),
            "ppo": self.ppo_overrides(),
            **{path: getattr(self, name) for path, name in SPEC_PATHS.items()},
            "tuning.tuned": self.tag == "tuned" or bool(tuned_on),
            "tuning.tuned_on": tuned_on,
        }
        return override(DEFAULTS, changes, names=SPEC_PATHS)  # errors name the spec's field

    @property
    def key(self) -> str:
        """The run's name (its folder): the learner, its tuning tag, the task version where it
        is not the study's first, the seed."""
        version = "" if self.version == STUDY_VERSION else self.version
        return "-".join(filter(None, (self.learner, self.tag, version, f"s{self.seed}")))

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
            "robot": "floating_peg",  # what those curves ran on (a fact, not a default)
            "ppo": [],
            "tag": "",
            "eval_set": "evaluation",
            "version": "v3",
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
    config = spec.run_config()
    env_kwargs, curve, budget = env_kwargs_of(config.env), config.evaluation, config.budget
    model, venv = start_training(env_kwargs, budget.n_envs, config.seed, config.ppo.settings())
    evaluation = FixedEpisodeEvaluation(
        curve.curve_interval,
        env_kwargs,
        curve.curve_episodes,
        folder / "progress.json",
        episode_set=curve.episode_set,
    )
    evaluation.init_callback(model)
    evaluation.evaluate_now()  # the starting point (the pure model in residual mode)
    clipped = ClippedSamples()
    learn(model, [evaluation, clipped], budget.total_timesteps, stop_requested or (lambda: False))
    finished = model.num_timesteps >= budget.total_timesteps  # not stopped on request
    if finished and evaluation.curve.timesteps[-1] < model.num_timesteps:
        evaluation.evaluate_now()
    venv.close()
    if not finished:
        return None
    episodes = curve.final_episodes
    final = final_evaluation(model, env_kwargs, episodes) if episodes else None
    record = {
        "spec": spec.settings(),
        **evaluation.curve.to_json(),  # the curve's one shape, as evaluations.json holds it
        "clipped_fraction": clipped.history,  # (timesteps, fraction) per rollout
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
