"""Figures of the benchmark report."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

MODE_COLOURS = {"residual": "tab:orange", "prior": "tab:purple", "scratch": "tab:gray"}


def _reference_lines(ax, references: dict[str, float], horizontal: bool = True) -> None:
    for (name, value), style in zip(references.items(), ("--", ":"), strict=False):
        line = ax.axhline if horizontal else ax.axvline
        line(value, ls=style, color="k", lw=1, label=f"{name} ({100 * value:.0f}%)")


def plot_final_scores(final: dict, references: dict[str, float], path: Path) -> None:
    fig, ax = plt.subplots(figsize=(6, 2.2 + 0.4 * len(final)))
    for row, (mode, value) in enumerate(final.items()):
        low, high = value["ci"]
        ax.errorbar(
            value["iqm"],
            row,
            xerr=[[value["iqm"] - low], [high - value["iqm"]]],
            fmt="o",
            color=MODE_COLOURS.get(mode),
            capsize=4,
        )
    ax.set_yticks(range(len(final)), list(final))
    _reference_lines(ax, references, horizontal=False)
    ax.set_xlabel("IQM of final success rate (95% stratified bootstrap CI)")
    ax.set_xlim(0, 1.02)
    ax.legend(fontsize=7, loc="lower left")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_sample_efficiency(curves: dict, references: dict[str, float], path: Path) -> None:
    fig, ax = plt.subplots(figsize=(7, 4))
    for mode, curve in curves.items():
        colour = MODE_COLOURS.get(mode)
        ax.plot(curve["steps"], curve["iqm"], marker="o", ms=3, color=colour, label=mode)
        ax.fill_between(curve["steps"], curve["ci_low"], curve["ci_high"], color=colour, alpha=0.2)
    _reference_lines(ax, references)
    ax.axhline(0.8, color="tab:red", lw=0.8, alpha=0.5)
    ax.set_xlabel("env steps")
    ax.set_ylabel("IQM success rate (95% CI)")
    ax.set_ylim(0, 1.02)
    ax.legend(fontsize=8, loc="lower right")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_probability_of_improvement(poi: dict, path: Path) -> None:
    fig, ax = plt.subplots(figsize=(6, 1.8 + 0.4 * len(poi)))
    for row, value in enumerate(poi.values()):
        low, high = value["ci"]
        ax.errorbar(
            value["p"],
            row,
            xerr=[[value["p"] - low], [high - value["p"]]],
            fmt="o",
            capsize=4,
            color="tab:orange",
        )
    ax.axvline(0.5, color="k", lw=0.8, ls=":")
    ax.set_yticks(range(len(poi)), list(poi))
    ax.set_xlim(0, 1)
    ax.set_xlabel("probability of improvement (95% CI)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
