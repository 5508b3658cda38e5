"""Statistics of the study with rliable: IQM with stratified bootstrap confidence intervals,
probability of improvement, sample-efficiency curves, steps to reach a success rate.

Scores are success rates on the fixed evaluation episodes, one "task" (this env), one score per
run. The non-learned references (pure model, expert replay) are deterministic on those episodes;
for the probability of improvement over the pure model its score is repeated once per run, so
``P(residual > pure)`` is the fraction of residual runs above it (ties count one half).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from train.plotting import (
    plot_final_scores,
    plot_probability_of_improvement,
    plot_sample_efficiency,
)

TARGET_SUCCESS = 0.8


def _rliable():
    from rliable import library as rly
    from rliable import metrics

    return rly, metrics


def iqm(scores: np.ndarray) -> np.ndarray:
    _, metrics = _rliable()
    return np.array([metrics.aggregate_iqm(scores)])


def final_scores(records: dict[str, dict], mode: str) -> np.ndarray:
    """(n_runs, 1) final success rates of one mode."""
    values = [r["success_rate"][-1] for r in records.values() if r["spec"]["mode"] == mode]
    return np.array(values)[:, None]


def curves(records: dict[str, dict], mode: str) -> tuple[np.ndarray, np.ndarray]:
    """Evaluation steps and the (n_runs, 1, n_steps) success-rate curves of one mode."""
    runs = [r for r in records.values() if r["spec"]["mode"] == mode]
    steps = np.array(runs[0]["timesteps"])
    length = min(len(r["success_rate"]) for r in runs)
    scores = np.array([r["success_rate"][:length] for r in runs])[:, None, :]
    return steps[:length], scores


def steps_to_target(steps: np.ndarray, curve: np.ndarray, target: float = TARGET_SUCCESS):
    """First evaluation step at which ``curve`` reaches ``target`` (None if never)."""
    reached = np.nonzero(curve >= target)[0]
    return int(steps[reached[0]]) if reached.size else None


def analyse(
    records: dict[str, dict],
    references: dict[str, float],
    modes: tuple[str, ...],
    reps: int,
    seed: int = 0,
) -> dict[str, Any]:
    rly, metrics = _rliable()
    state = np.random.RandomState(seed)
    scores = {mode: final_scores(records, mode) for mode in modes}
    point, interval = rly.get_interval_estimates(scores, iqm, reps=reps, random_state=state)
    n_runs = {mode: len(scores[mode]) for mode in modes}
    report: dict[str, Any] = {
        "final_iqm": {},
        "probability_of_improvement": {},
        "steps_to_target": {},
        "curves": {},
        "references": references,
        "n_runs": n_runs,
        "target_success": TARGET_SUCCESS,
    }
    for mode in modes:
        report["final_iqm"][mode] = {
            "iqm": float(point[mode][0]),
            "ci": interval[mode][:, 0].tolist(),
            "mean": float(scores[mode].mean()),
        }
    pairs = {}
    if "residual" in modes and "scratch" in modes:
        pairs["residual > scratch"] = (scores["residual"], scores["scratch"])
    if "residual" in modes and "prior" in modes:
        pairs["residual > prior"] = (scores["residual"], scores["prior"])
    if "residual" in modes and "pure model" in references:
        pure = np.full_like(scores["residual"], references["pure model"])
        pairs["residual > pure model"] = (scores["residual"], pure)
    if pairs:
        poi, poi_ci = rly.get_interval_estimates(
            pairs, metrics.probability_of_improvement, reps=reps, random_state=state
        )
        for name in pairs:
            report["probability_of_improvement"][name] = {
                "p": float(np.squeeze(poi[name])),
                "ci": np.squeeze(poi_ci[name]).tolist(),
            }

    def iqm_per_step(x: np.ndarray) -> np.ndarray:
        return np.array([metrics.aggregate_iqm(x[..., j]) for j in range(x.shape[-1])])

    for mode in modes:
        steps, curve = curves(records, mode)
        p, ci = rly.get_interval_estimates(
            {mode: curve}, iqm_per_step, reps=max(reps // 10, 200), random_state=state
        )
        per_run = [steps_to_target(steps, run[0]) for run in curve]
        report["curves"][mode] = {
            "steps": steps.tolist(),
            "iqm": p[mode].tolist(),
            "ci_low": ci[mode][0].tolist(),
            "ci_high": ci[mode][1].tolist(),
        }
        reached = [s for s in per_run if s is not None]
        report["steps_to_target"][mode] = {
            "iqm_curve": steps_to_target(steps, p[mode]),
            "runs_reaching": len(reached),
            "median_over_runs_reaching": float(np.median(reached)) if reached else None,
            "per_run": per_run,
        }
    return report


def markdown_report(report: dict[str, Any], settings: dict[str, Any]) -> str:
    lines = [
        "# Benchmark: human prior vs from-scratch impedance learning",
        "",
        f"Budget {settings['budget']:,} env steps per run, evaluation every "
        f"{settings['eval_interval']:,} steps on {settings['eval_episodes']} fixed evaluation "
        f"episodes; runs per mode: "
        + ", ".join(f"{m} {n}" for m, n in report["n_runs"].items())
        + f"; bootstrap repetitions {settings['reps']:,}.",
        "",
        "| mode | IQM final success (95% CI) | mean | env steps to 80% (IQM curve) | "
        "runs reaching 80% | median steps to 80% (those runs) |",
        "|---|---|---|---|---|---|",
    ]
    for mode, value in report["final_iqm"].items():
        target = report["steps_to_target"][mode]
        iqm_steps = target["iqm_curve"]
        median = target["median_over_runs_reaching"]
        lines.append(
            f"| {mode} | {100 * value['iqm']:.1f}% ({100 * value['ci'][0]:.1f}-"
            f"{100 * value['ci'][1]:.1f}) | {100 * value['mean']:.1f}% | "
            f"{'not reached' if iqm_steps is None else f'{iqm_steps:,}'} | "
            f"{target['runs_reaching']}/{report['n_runs'][mode]} | "
            f"{'-' if median is None else f'{median:,.0f}'} |"
        )
    for name, value in report["references"].items():
        lines.append(
            f"| {name} (not learned) | {100 * value:.1f}% | {100 * value:.1f}% | - | - | - |"
        )
    lines += ["", "| probability of improvement | P (95% CI) |", "|---|---|"]
    for name, value in report["probability_of_improvement"].items():
        lines.append(f"| {name} | {value['p']:.2f} ({value['ci'][0]:.2f}-{value['ci'][1]:.2f}) |")
    lines += [
        "",
        "Figures: `final_iqm.png`, `sample_efficiency.png`, `probability_of_improvement.png`.",
        "",
    ]
    return "\n".join(lines)


def write_figures(report: dict[str, Any], out) -> None:
    plot_final_scores(report["final_iqm"], report["references"], out / "final_iqm.png")
    plot_sample_efficiency(report["curves"], report["references"], out / "sample_efficiency.png")
    if report["probability_of_improvement"]:
        plot_probability_of_improvement(
            report["probability_of_improvement"], out / "probability_of_improvement.png"
        )
