"""The study's report: ``report.md``'s tables (final IQMs, steps to the targets, the gap
recovered, the curve's late rise, the probabilities of improvement, the clipped share) and its
figures, from what ``train.analysis.analyse`` returns.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from train.analysis import EARLY_STEPS
from train.benchmark_figures import (
    plot_final_scores,
    plot_probability_of_improvement,
    plot_sample_efficiency,
)


def late_gain(curve: dict[str, list], window: int) -> float:
    """How much the IQM curve still rose over its last ``window`` steps: near 0 when it has
    flattened (the issue's "show it")."""
    steps, values = np.array(curve["steps"]), np.array(curve["iqm"])
    earlier = np.nonzero(steps <= steps[-1] - window)[0]
    return float(values[-1] - values[earlier[-1]]) if earlier.size else float("nan")


def markdown_report(report: dict[str, Any], settings: dict[str, Any]) -> str:
    window = settings["budget"] // 3
    lines = [
        "# Benchmark: human prior vs from-scratch impedance learning",
        "",
        f"Task {settings['version']} on the {settings['robot']}; "
        f"budget {settings['budget']:,} env steps per run; learning curve every "
        f"{settings['eval_interval']:,} steps on {settings['eval_episodes']} fixed evaluation "
        f"episodes, final evaluation on {settings['final_episodes']}; runs: "
        + ", ".join(f"{m} {n}" for m, n in report["n_runs"].items())
        + f"; bootstrap repetitions {settings['reps']:,}.",
        "",
        "Steps to 50% / 80% are of the expert replay's success "
        + ("" if "expert replay" in report["references"] else "(absent here: of 100%) ")
        + "on the IQM curve; AUC is the IQM "
        "curve's mean success; gap recovered is (learner - pure model) / (expert - pure model) of "
        f"the final IQM (95% CI) and of the curve at {EARLY_STEPS:,} steps.",
        "",
        "| learner | IQM final success (95% CI) | mean | steps to 50% | steps to 80% | "
        f"runs reaching 80% | AUC | gap recovered | at {EARLY_STEPS // 1000}k | "
        f"IQM curve's rise over the last {window:,} steps |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]

    def share(value) -> str:
        return "-" if value is None else f"{value:.2f}"

    def steps(value) -> str:
        return "not reached" if value is None else f"{value:,}"

    for name, value in report["final_iqm"].items():
        half, high = (report["steps_to_target"][name][str(t)] for t in (0.5, 0.8))
        lines.append(
            f"| {name} | {100 * value['iqm']:.1f}% ({100 * value['ci'][0]:.1f}-"
            f"{100 * value['ci'][1]:.1f}) | {100 * value['mean']:.1f}% | "
            f"{steps(half['iqm_curve'])} | {steps(high['iqm_curve'])} | "
            f"{high['runs_reaching']}/{report['n_runs'][name]} | "
            f"{100 * report['auc'][name]:.1f}% | {gap_text(report, name, share)} | "
            f"{100 * late_gain(report['curves'][name], window):+.1f} points |"
        )
    for name, value in report["references"].items():
        lines.append(
            f"| {name} (not learned) | {100 * value:.1f}% | - | - | - | - | - | - | - | - |"
        )
    lines += [
        "",
        "| probability of improvement | P (95% CI) | question |",
        "|---|---|---|",
    ]
    for name, value in report["probability_of_improvement"].items():
        lines.append(
            f"| {name} | {value['p']:.2f} ({value['ci'][0]:.2f}-{value['ci'][1]:.2f}) | "
            f"{value['question']} |"
        )
    if report.get("clipped_fraction"):
        lines += [
            "",
            "| learner | clipped sample components: first rollout | last rollout |",
            "|---|---|---|",
        ]
        for name, value in report["clipped_fraction"].items():
            lines.append(f"| {name} | {100 * value['first']:.1f}% | {100 * value['last']:.1f}% |")
    lines += [
        "",
        "Figures: `final_iqm.png`, `sample_efficiency.png`, `probability_of_improvement.png`.",
        "",
    ]
    return "\n".join(lines)


def gap_text(report: dict[str, Any], name: str, share) -> str:
    """The gap-recovered cells of a learner's row: final (CI) | early."""
    gap = report["gap_recovered"].get(name)
    if gap is None:
        return "- | -"
    low, high = gap["final_ci"]
    return f"{share(gap['final'])} ({share(low)}-{share(high)}) | {share(gap['early'])}"


def write_figures(report: dict[str, Any], out) -> None:
    plot_final_scores(report["final_iqm"], report["references"], out / "final_iqm.png")
    plot_sample_efficiency(report["curves"], report["references"], out / "sample_efficiency.png")
    if report["probability_of_improvement"]:
        plot_probability_of_improvement(
            report["probability_of_improvement"], out / "probability_of_improvement.png"
        )
