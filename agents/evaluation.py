"""Evaluation on fixed episodes: success with a confidence interval, time to insert, peak contact
force, and E_K (equation 13) of the stiffness used against the expert's ``K_star``.

Evaluation episodes are ``reset(seed=s)`` for the seeds of :func:`evaluation_seeds`, which start at
:data:`EVAL_SEED_OFFSET`, far from the training seeds, and every policy sees the very same episodes
(the episode draws do not depend on the action mode).
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Protocol

import gymnasium as gym
import numpy as np

import envs
from human_prior.metrics import model_error

EVAL_SEED_OFFSET = 1_000_000
"""Evaluation episode ``i`` is ``reset(seed=EVAL_SEED_OFFSET + i)``; training uses seeds below."""
CALIBRATION_SEED_OFFSET = 2_000_000
"""The task's and the operator model's constants are tuned on these episodes only."""
FRESH_SEED_OFFSET = 3_000_000
"""A check set no tuning and no earlier evaluation saw, run once when a calibration is done."""
EPISODE_SETS = {
    "evaluation": EVAL_SEED_OFFSET,
    "calibration": CALIBRATION_SEED_OFFSET,
    "fresh": FRESH_SEED_OFFSET,
}
SET_SIZE = 1_000_000
"""Each set holds this many episodes: the next set's seeds start after it."""


def evaluation_seeds(n_episodes: int, episode_set: str = "evaluation") -> list[int]:
    """The first ``n_episodes`` seeds of an episode set (``EPISODE_SETS``)."""
    if not 1 <= n_episodes <= SET_SIZE:
        raise ValueError(
            f"n_episodes must be in [1, {SET_SIZE}] (one set's size), got {n_episodes}"
        )
    if episode_set not in EPISODE_SETS:
        raise ValueError(f"episode_set must be one of {sorted(EPISODE_SETS)}, got {episode_set!r}")
    return [EPISODE_SETS[episode_set] + i for i in range(n_episodes)]


class Predictor(Protocol):
    def predict(self, observation, state=None, episode_start=None, deterministic=True): ...


@dataclass
class EpisodeRecord:
    seed: int
    success: bool
    outcome: str  # "success", "timeout", "unstable" or a failure ("force", "side_load"; v4:
    # "normal_force", "stall")
    time_to_insert: float | None  # s, successful episodes only
    peak_force: float  # N
    final_depth: float  # m
    final_offset: float  # m, the tip's distance from the hole's axis at the end, max(|x|, |y|)
    largest_offset: float  # m, that distance's largest over the episode's control steps
    episode_return: float
    stiffness_error: float  # E_K of the stiffness used vs K_star over the episode's steps
    stiffness: list = field(default_factory=list, repr=False)  # per step, N/m (for plots)
    expert: list = field(default_factory=list, repr=False)
    prior: list = field(default_factory=list, repr=False)
    force: list = field(default_factory=list, repr=False)
    depth: list = field(default_factory=list, repr=False)


def wilson_interval(successes: int, n: int, z: float = 1.96) -> tuple[float, float]:
    """95% Wilson score interval of a binomial proportion."""
    if n == 0:
        return (0.0, 1.0)
    p = successes / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return (max(0.0, centre - half), min(1.0, centre + half))


@dataclass
class EvaluationSummary:
    policy: str
    episodes: int
    success_rate: float
    success_ci_low: float
    success_ci_high: float
    time_to_insert: float | None  # mean over successes, s
    peak_force: float  # mean over episodes, N
    stiffness_error: float  # mean E_K vs K_star
    mean_return: float
    outcomes: dict

    @classmethod
    def from_records(cls, policy: str, records: list[EpisodeRecord]) -> EvaluationSummary:
        n = len(records)
        successes = sum(r.success for r in records)
        low, high = wilson_interval(successes, n)
        times = [r.time_to_insert for r in records if r.time_to_insert is not None]
        outcomes: dict[str, int] = {}
        for record in records:
            outcomes[record.outcome] = outcomes.get(record.outcome, 0) + 1
        return cls(
            policy=policy,
            episodes=n,
            success_rate=successes / n,
            success_ci_low=low,
            success_ci_high=high,
            time_to_insert=float(np.mean(times)) if times else None,
            peak_force=float(np.mean([r.peak_force for r in records])),
            stiffness_error=float(np.mean([r.stiffness_error for r in records])),
            mean_return=float(np.mean([r.episode_return for r in records])),
            outcomes=outcomes,
        )


def tip_offset(unwrapped) -> float:
    """The tip's distance from the hole's axis, max(|x|, |y|) in the hole's frame (m)."""
    return float(np.abs(unwrapped.task.hole_frame_offset(unwrapped.robot.tip)[:2]).max())


def run_episode(
    env: gym.Env, policy: Predictor, seed: int, keep_traces: bool = False
) -> EpisodeRecord:
    obs, info = env.reset(seed=seed)
    unwrapped = env.unwrapped
    used, expert, prior, forces, depths = [], [], [], [], []
    total, peak, offset, largest_offset = 0.0, 0.0, 0.0, 0.0
    while True:
        expert.append(unwrapped.own_expert_stiffness)
        if keep_traces:  # the prior only feeds the figures
            prior.append(unwrapped.prior_stiffness)
        action, _ = policy.predict(obs, deterministic=True)
        obs, reward, terminated, truncated, info = env.step(action)
        used.append(info["stiffness"])
        total += reward
        peak = max(peak, info["contact_force"])
        forces.append(info["contact_force"])
        depths.append(info["depth"])
        offset = tip_offset(unwrapped)
        largest_offset = max(largest_offset, offset)
        if terminated or truncated:
            break
    if info["is_success"]:
        outcome = "success"
    elif info["physics_unstable"]:
        outcome = "unstable"
    else:
        outcome = info["failure"] or "timeout"
    record = EpisodeRecord(
        seed=seed,
        success=bool(info["is_success"]),
        outcome=outcome,
        time_to_insert=len(used) * unwrapped.dt if info["is_success"] else None,
        peak_force=peak,
        final_depth=info["depth"],
        final_offset=offset,
        largest_offset=largest_offset,
        episode_return=total,
        stiffness_error=model_error(np.array(used), np.array(expert)),
    )
    if keep_traces:
        record.stiffness, record.expert, record.prior = used, expert, prior
        record.force, record.depth = forces, depths
    return record


def evaluate(
    policy_factory,
    env_kwargs: dict[str, Any],
    seeds: list[int],
    name: str,
    keep_traces: bool = False,
) -> tuple[EvaluationSummary, list[EpisodeRecord]]:
    """Run ``policy_factory(env)`` on the env of ``env_kwargs`` (``envs.make``) for each seed."""
    env = envs.make(**env_kwargs)
    try:
        policy = policy_factory(env)
        records = [run_episode(env, policy, seed, keep_traces) for seed in seeds]
    finally:
        env.close()
    return EvaluationSummary.from_records(name, records), records


def evaluate_model(
    model: Any, env_kwargs: dict[str, Any], seeds: list[int], name: str
) -> EvaluationSummary:
    """A trained SB3 model, deterministic, with the observation normalisation it trains with
    (``model.get_vec_normalize_env()``): the curve's points and a run's final evaluation."""
    from agents.policies import LearnedPolicy

    normalizer = model.get_vec_normalize_env()
    summary, _ = evaluate(lambda env: LearnedPolicy(model, normalizer), env_kwargs, seeds, name)
    return summary


def outcomes_text(outcomes: Mapping[str, int], leave_out: tuple[str, ...] = ()) -> str:
    """An outcome count as the tables print it, by name: ``"force 2, side_load 5, success 93"``."""
    return ", ".join(f"{k} {v}" for k, v in sorted(outcomes.items()) if k not in leave_out)


def results_table(summaries: list[EvaluationSummary]) -> str:
    """Markdown table of evaluation summaries."""
    lines = [
        "| policy | success (95% CI) | time to insert [s] | peak force [N] | E_K vs K_star "
        "| outcomes |",
        "|---|---|---|---|---|---|",
    ]
    for s in summaries:
        time = f"{s.time_to_insert:.2f}" if s.time_to_insert is not None else "-"
        outcomes = outcomes_text(s.outcomes)
        lines.append(
            f"| {s.policy} | {100 * s.success_rate:.0f}% ({100 * s.success_ci_low:.0f}-"
            f"{100 * s.success_ci_high:.0f}) | {time} | {s.peak_force:.1f} | "
            f"{100 * s.stiffness_error:.1f}% | {outcomes} |"
        )
    return "\n".join(lines)


def fresh_set_table(summaries: list[EvaluationSummary], fresh: list[EvaluationSummary]) -> str:
    """The same policies on two episode sets side by side (success with 95% CIs, outcomes)."""

    def cell(s: EvaluationSummary) -> str:
        low, high = 100 * s.success_ci_low, 100 * s.success_ci_high
        return f"{100 * s.success_rate:.0f}% ({low:.0f}-{high:.0f})"

    lines = ["| policy | success | fresh set | fresh-set outcomes |", "|---|---|---|---|"]
    for s, f in zip(summaries, fresh, strict=True):
        outcomes = outcomes_text(f.outcomes)
        lines.append(f"| {s.policy} | {cell(s)} | {cell(f)} | {outcomes} |")
    return "\n".join(lines)


def write_results(
    summaries: list[EvaluationSummary], out: Path, stem: str = "results", extra: dict | None = None
) -> None:
    """``<stem>.json``, ``<stem>.md`` and ``<stem>.csv`` under ``out``."""
    out.mkdir(parents=True, exist_ok=True)
    payload = {"summaries": [asdict(s) for s in summaries]} | (extra or {})
    (out / f"{stem}.json").write_text(json.dumps(payload, indent=2))
    (out / f"{stem}.md").write_text(results_table(summaries) + "\n")
    header = [k for k in asdict(summaries[0]) if k != "outcomes"]
    rows = [",".join(header)] + [
        ",".join("" if (v := asdict(s)[k]) is None else str(v) for k in header) for s in summaries
    ]
    (out / f"{stem}.csv").write_text("\n".join(rows) + "\n")
