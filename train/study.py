"""The benchmark's runs: one PPO training per (mode, seed), evaluated at regular intervals on the
fixed evaluation episodes, executed in a local process pool or as Ray tasks.

Results folder semantics (the same for both executors): a run's curve is written atomically to
``runs/<mode>-s<seed>/curve.json`` when, and only when, the run finished. A re-run skips runs whose
curve matches the requested budget and evaluation settings, and redoes runs that died half way
(their folder has no curve; it is wiped first), so no result is lost or counted twice.
"""

from __future__ import annotations

import json
import multiprocessing
import os
import shutil
import time
from collections.abc import Callable, Iterable
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

LEARNED_MODES = ("residual", "prior", "scratch")


@dataclass(frozen=True)
class RunSpec:
    mode: str
    seed: int
    budget: int  # env steps
    eval_interval: int  # env steps between evaluations
    eval_episodes: int
    n_envs: int = 4

    @property
    def key(self) -> str:
        return f"{self.mode}-s{self.seed}"

    def settings(self) -> dict[str, Any]:
        return asdict(self)


def curve_path(out: Path, spec: RunSpec) -> Path:
    return out / "runs" / spec.key / "curve.json"


def is_complete(out: Path, spec: RunSpec) -> bool:
    path = curve_path(out, spec)
    if not path.is_file():
        return False
    try:
        record = json.loads(path.read_text())
    except json.JSONDecodeError:
        return False
    return record.get("spec") == spec.settings()


def train_and_evaluate(spec: RunSpec, out_text: str) -> dict[str, Any]:
    """One run (executed in a worker process or a Ray task). Returns its record."""
    import torch

    torch.set_num_threads(1)  # one run per core
    from agents.ppo import make_ppo, make_training_env
    from train.common import FixedEpisodeEvaluation

    out = Path(out_text)
    folder = curve_path(out, spec).parent
    if folder.exists():  # a run that died half way: start it again from nothing
        shutil.rmtree(folder)
    folder.mkdir(parents=True)
    started = time.time()
    env_kwargs = {"mode": spec.mode}
    venv = make_training_env(env_kwargs, spec.n_envs, spec.seed)
    model = make_ppo(venv, spec.seed)
    evaluation = FixedEpisodeEvaluation(
        spec.eval_interval, env_kwargs, spec.eval_episodes, folder / "progress.json"
    )
    evaluation.init_callback(model)
    evaluation.evaluate_now()  # the starting point (the pure model in residual mode)
    model.learn(spec.budget, callback=evaluation)
    if evaluation.history[-1]["timesteps"] < model.num_timesteps:
        evaluation.evaluate_now()
    venv.close()
    record = {
        "spec": spec.settings(),
        "eval_seeds": [evaluation.seeds[0], evaluation.seeds[-1]],
        "timesteps": [entry["timesteps"] for entry in evaluation.history],
        "success_rate": [entry["success_rate"] for entry in evaluation.history],
        "stiffness_error": [entry["stiffness_error"] for entry in evaluation.history],
        "peak_force": [entry["peak_force"] for entry in evaluation.history],
        "wall_time_s": time.time() - started,
        "pid": os.getpid(),
    }
    write_curve(out, spec, record)
    return record


def write_curve(out: Path, spec: RunSpec, record: dict[str, Any]) -> None:
    path = curve_path(out, spec)
    path.parent.mkdir(parents=True, exist_ok=True)
    temporary = path.with_suffix(".json.tmp")
    temporary.write_text(json.dumps(record, indent=2))
    temporary.replace(path)  # atomic: a curve is either whole or absent


def execute(
    specs: Iterable[RunSpec],
    out: Path,
    workers: int = 1,
    ray_address: str | None = None,
    on_done: Callable[[RunSpec, dict], None] | None = None,
) -> dict[str, dict[str, Any]]:
    """Run every spec not already complete; return all records (old and new) by key."""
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
        records[spec.key] = new.get(spec.key) or json.loads(curve_path(out, spec).read_text())
    return records


def _execute_local(todo, out, workers, on_done):
    results = {}
    if not todo:
        return results
    context = multiprocessing.get_context("spawn")  # no fork after torch/MuJoCo initialised
    with ProcessPoolExecutor(max_workers=max(1, workers), mp_context=context) as pool:
        futures = {pool.submit(train_and_evaluate, spec, str(out)): spec for spec in todo}
        for future in as_completed(futures):
            spec = futures[future]
            results[spec.key] = future.result()
            if on_done:
                on_done(spec, results[spec.key])
    return results


def _execute_ray(todo, out, address, on_done):
    import ray

    if not ray.is_initialized():
        ray.init(address=address, include_dashboard=False, log_to_driver=False)
    task = ray.remote(num_cpus=1)(train_and_evaluate)
    pending = {task.remote(spec, str(out.resolve())): spec for spec in todo}
    results = {}
    while pending:
        done, _ = ray.wait(list(pending), num_returns=1)
        spec = pending.pop(done[0])
        results[spec.key] = ray.get(done[0])
        if on_done:
            on_done(spec, results[spec.key])
    return results
