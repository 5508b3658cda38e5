"""The stiffness map: constant stiffnesses and the reference policies on the same evaluation
episodes, showing how the physics rewards and punishes stiffness choices."""

from __future__ import annotations

from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass

import numpy as np

from agents.evaluation import EvaluationSummary, evaluate, evaluation_seeds
from agents.policies import ConstantStiffnessPolicy, ExpertReplayPolicy, PureModelPolicy

STIFF_DEFAULT = 8000.0  # N/m isotropic: a position-controller-like default (the top of the range)


@dataclass(frozen=True)
class MapEntry:
    name: str
    kind: str  # "constant", "prior", "expert"
    diagonal: tuple[float, float, float] | None = None  # task-frame (x, y, z) gains, N/m
    mode: str = "scratch"


MAP_ENTRIES = (
    MapEntry("isotropic soft (100 N/m)", "constant", (100.0, 100.0, 100.0)),
    MapEntry("isotropic medium (500 N/m)", "constant", (500.0, 500.0, 500.0)),
    MapEntry("isotropic stiff (5000 N/m)", "constant", (5000.0, 5000.0, 5000.0)),
    MapEntry("stiff along insertion (300/300/3000)", "constant", (300.0, 300.0, 3000.0)),
    MapEntry("stiff across insertion (3000/3000/300)", "constant", (3000.0, 3000.0, 300.0)),
    MapEntry("pure model K_hat", "prior", mode="residual"),
    MapEntry("expert replay K_star", "expert"),
    MapEntry(f"stiff default ({STIFF_DEFAULT:.0f} N/m)", "constant", (STIFF_DEFAULT,) * 3),
)


def _policy_factory(entry: MapEntry):
    if entry.kind == "prior":
        return PureModelPolicy
    if entry.kind == "expert":
        return ExpertReplayPolicy
    stiffness = np.diag(entry.diagonal)
    return lambda env: ConstantStiffnessPolicy(env, stiffness)


def evaluate_entry(entry: MapEntry, n_episodes: int) -> EvaluationSummary:
    summary, _ = evaluate(
        _policy_factory(entry), {"mode": entry.mode}, evaluation_seeds(n_episodes), entry.name
    )
    return summary


def stiffness_map(
    n_episodes: int = 200, workers: int = 1, entries: tuple[MapEntry, ...] = MAP_ENTRIES
) -> list[EvaluationSummary]:
    """Evaluate every entry on the same ``n_episodes`` evaluation episodes."""
    if workers <= 1:
        return [evaluate_entry(entry, n_episodes) for entry in entries]
    with ProcessPoolExecutor(workers) as pool:
        return list(pool.map(evaluate_entry, entries, [n_episodes] * len(entries)))
