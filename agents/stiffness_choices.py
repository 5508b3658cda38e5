"""The stiffness choices (the rows of the stiffness map): what each achieves on the same evaluation
episodes.

Rows: a dense grid of isotropic and axis-aligned constants through the band that matters, the best
constant SPD stiffness found by CMA-ES (``search_constant``), the pure model ``K_hat``, the expert
replay ``K_star``, the controls that keep a demonstration's quality but not its information (another
episode's schedule, the population's mean schedule), and a scripted force-triggered switch.
"""

from __future__ import annotations

import math
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass

import numpy as np

from agents.evaluation import EpisodeRecord, EvaluationSummary, evaluate
from agents.policies import (
    ConstantStiffnessPolicy,
    ExpertReplayPolicy,
    ForceTriggeredSwitchPolicy,
    PureModelPolicy,
)
from envs import kernels
from envs.modes import MODE_DEFAULTS

TRAIN_SEED_OFFSET = 500_000  # the constant search's episodes: neither training nor evaluation
LOG_RANGE = tuple(math.log(k) for k in MODE_DEFAULTS["stiffness_range"])  # the modes' range


@dataclass(frozen=True)
class MapEntry:
    name: str
    kind: str  # "constant", "prior", "expert" or "switch"
    stiffness: tuple | None = None  # (3, 3) N/m as nested tuples, for "constant"
    mode: str = "scratch"
    source: str = "own"  # the env's stiffness_source: own, shuffled or mean


def constant_entry(name: str, K: np.ndarray) -> MapEntry:
    return MapEntry(name, "constant", tuple(map(tuple, np.asarray(K, dtype=float))))


def grid_entries() -> list[MapEntry]:
    """Isotropic constants and axis-aligned ones (lateral x = y, axial z) through the band where
    the best constants lie."""
    entries = [
        constant_entry(f"isotropic {k:.0f}", np.diag([k, k, k]))
        for k in (300, 700, 1000, 1500, 2000, 2500, 3000, 4000, 5500, 8000)
    ]
    entries += [
        constant_entry(
            f"lateral {lateral:.0f} / axial {axial:.0f}", np.diag([lateral, lateral, axial])
        )
        for lateral in (1000, 1500, 2000, 2500, 3000, 4000, 6000)
        for axial in (700, 1500, 3000, 6000)
    ]
    return entries


def reference_entries() -> list[MapEntry]:
    return [
        MapEntry("pure model K_hat", "prior", mode="residual"),
        MapEntry(
            "pure model, another episode's K_hat", "prior", mode="residual", source="shuffled"
        ),
        MapEntry("pure model, population-mean K_hat", "prior", mode="residual", source="mean"),
        MapEntry("expert replay K_star", "expert"),
        MapEntry("expert replay, another episode's K_star", "expert", source="shuffled"),
        MapEntry("expert replay, population-mean K_star", "expert", source="mean"),
        MapEntry("scripted force-triggered switch", "switch"),
    ]


def policy_factory(entry: MapEntry):
    if entry.kind == "prior":
        return PureModelPolicy
    if entry.kind == "expert":
        return ExpertReplayPolicy
    if entry.kind == "switch":
        return ForceTriggeredSwitchPolicy
    stiffness = np.array(entry.stiffness)
    return lambda env: ConstantStiffnessPolicy(env, stiffness)


def evaluate_entry_records(
    entry: MapEntry, seeds: list[int], env_overrides: dict | None = None
) -> tuple[EvaluationSummary, list[EpisodeRecord]]:
    """One entry on ``seeds``: its summary and its episodes' records (for paired comparisons)."""
    env_kwargs = {"mode": entry.mode, "stiffness_source": entry.source} | (env_overrides or {})
    return evaluate(policy_factory(entry), env_kwargs, seeds, entry.name)


def evaluate_entry(
    entry: MapEntry, seeds: list[int], env_overrides: dict | None = None
) -> EvaluationSummary:
    return evaluate_entry_records(entry, seeds, env_overrides)[0]


def evaluate_entries_records(
    entries: list[MapEntry],
    seeds: list[int],
    workers: int = 1,
    env_overrides: dict | None = None,
) -> list[tuple[EvaluationSummary, list[EpisodeRecord]]]:
    """Every entry on the same episodes (``env_overrides``: env options for all, such as another
    ``task`` or ``physics_timestep``), in a process pool when ``workers > 1``: each entry's
    summary and records."""
    n = len(entries)
    if workers <= 1:
        return [evaluate_entry_records(entry, seeds, env_overrides) for entry in entries]
    with ProcessPoolExecutor(workers) as pool:
        return list(pool.map(evaluate_entry_records, entries, [seeds] * n, [env_overrides] * n))


def evaluate_entries(
    entries: list[MapEntry],
    seeds: list[int],
    workers: int = 1,
    env_overrides: dict | None = None,
) -> list[EvaluationSummary]:
    """``evaluate_entries_records``' summaries alone."""
    return [
        summary for summary, _ in evaluate_entries_records(entries, seeds, workers, env_overrides)
    ]


def stiffness_from_parameters(x: np.ndarray) -> np.ndarray:
    """The search's parameterisation: 3 log-eigenvalues (N/m) and a rotation vector (rad)."""
    axes = kernels.rotation_matrix(*(float(v) for v in x[3:6]))
    return (axes * np.exp(np.clip(x[:3], *LOG_RANGE))) @ axes.T


def _success_of_parameters(args: tuple[np.ndarray, list[int], dict | None]) -> float:
    x, seeds, env_overrides = args
    candidate = constant_entry("candidate", stiffness_from_parameters(x))
    return evaluate_entry(candidate, seeds, env_overrides).success_rate


@dataclass
class SearchResult:
    candidates: list[tuple[float, np.ndarray]]  # (training success rate, parameters), best first
    evaluated: int

    def best(self, n: int, min_distance: float = 0.1) -> list[np.ndarray]:
        """The ``n`` best distinct candidates (parameters at least ``min_distance`` apart)."""
        chosen: list[np.ndarray] = []
        for _, x in self.candidates:
            if all(np.linalg.norm(x - y) >= min_distance for y in chosen):
                chosen.append(x)
            if len(chosen) == n:
                break
        return chosen


def search_constant(
    candidates: int = 360,
    train_episodes: int = 40,
    workers: int = 1,
    seed: int = 0,
    popsize: int = 12,
    env_overrides: dict | None = None,
) -> SearchResult:
    """CMA-ES (``cma``) over constant SPD stiffnesses: maximise the success rate on
    ``train_episodes`` training episodes (``TRAIN_SEED_OFFSET + i``), ``candidates`` evaluations
    (``env_overrides``: env options, such as another robot).
    Starts at isotropic 2000 N/m with a step of 0.7 log-units and 0.5 rad."""
    import cma

    seeds = [TRAIN_SEED_OFFSET + i for i in range(train_episodes)]
    x0 = np.array([math.log(2000.0)] * 3 + [0.0] * 3)
    options = {
        "popsize": popsize,
        "seed": seed + 1,
        "bounds": [[LOG_RANGE[0]] * 3 + [-math.pi / 2] * 3, [LOG_RANGE[1]] * 3 + [math.pi / 2] * 3],
        "CMA_stds": [1.0] * 3 + [0.7] * 3,
        "verbose": -9,
        "maxfevals": candidates,
    }
    strategy = cma.CMAEvolutionStrategy(x0, 0.7, options)
    history: list[tuple[float, np.ndarray]] = []
    pool = ProcessPoolExecutor(workers) if workers > 1 else None
    try:
        while len(history) < candidates:
            xs = strategy.ask()
            jobs = [(np.asarray(x), seeds, env_overrides) for x in xs]
            scores = list(
                pool.map(_success_of_parameters, jobs)
                if pool
                else map(_success_of_parameters, jobs)
            )
            strategy.tell(xs, [-s for s in scores])
            history.extend(zip(scores, map(np.asarray, xs), strict=True))
    finally:
        if pool:
            pool.shutdown()
    history.sort(key=lambda item: -item[0])
    return SearchResult(history, len(history))
