"""The figures of an experiment report: learning and bias curves, boxplots, trajectory strips.

Curves are read from each trial's metrics CSV (evaluations during training; mean over seeds,
a band of one std, as in the paper's figures), boxplots from the returns of the final
evaluation episodes of every seed. A curve is drawn per algorithm, or per arm when the grid
has one algorithm and several arms.
"""

from __future__ import annotations

import math
from collections import defaultdict
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402  (the backend must be chosen first)
import numpy as np  # noqa: E402

from hybrid_agents.experiments.grids import Experiment  # noqa: E402
from hybrid_agents.experiments.trials import Trial  # noqa: E402
from hybrid_agents.training.logger import CSV_NAME, read_metrics  # noqa: E402


def _label(experiment: Experiment, algorithm: str, robot: str | None) -> str:
    if len(experiment.algorithms) > 1 and len(experiment.arms) > 1:
        return f"{algorithm} / {robot}"
    return algorithm if len(experiment.algorithms) > 1 else str(robot)


def _task_axes(tasks: tuple[str, ...], title: str):
    fig, axes = plt.subplots(1, len(tasks), figsize=(4.2 * len(tasks), 3.6), squeeze=False)
    for ax, task in zip(axes[0], tasks, strict=True):
        ax.set_title(task.split(":")[-1])
        ax.set_xlabel("env steps")
    fig.suptitle(title)
    return fig, axes[0]


def _curves(experiment: Experiment, trials: list[Trial], metric: str, ylabel: str, path: Path):
    series: dict[tuple[str, str], list[tuple[list[int], list[float]]]] = defaultdict(list)
    for trial in trials:
        csv_path = trial.run_dir / CSV_NAME
        if not csv_path.exists():
            continue
        data = read_metrics(csv_path).get(metric)
        if data:
            series[(trial.env_id, _label(experiment, trial.algorithm, trial.robot))].append(data)
    if not series:
        return None
    fig, axes = _task_axes(experiment.tasks, ylabel)
    for ax, task in zip(axes, experiment.tasks, strict=True):
        for (env_id, label), runs in sorted(series.items()):
            if env_id != task:
                continue
            common = sorted(set.intersection(*(set(steps) for steps, _ in runs)))
            if not common:
                continue
            values = np.array(
                [[dict(zip(s, v, strict=True))[c] for c in common] for s, v in runs], float
            )
            measured = ~np.isnan(values).all(axis=0)  # e.g. no complete episode for the bias
            if not measured.any():
                continue
            common, values = np.asarray(common)[measured], values[:, measured]
            mean, std = np.nanmean(values, axis=0), np.nanstd(values, axis=0)
            ax.plot(common, mean, label=f"{label} (n={len(runs)})")
            ax.fill_between(common, mean - std, mean + std, alpha=0.2)
        ax.set_ylabel(ylabel)
        if ax.lines:
            ax.legend(fontsize=7, loc="best")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def _boxplots(experiment: Experiment, rows: list[dict[str, Any]], path: Path):
    returns: dict[tuple[str, str], list[float]] = defaultdict(list)
    for row in rows:
        if row["split"] in ("train", "default"):
            label = _label(experiment, row["algorithm"], row["robot"] or None)
            returns[(row["env_id"], label)] += [r for r in row["returns"] if math.isfinite(r)]
    if not returns:
        return None
    fig, axes = _task_axes(experiment.tasks, "final episode returns (all seeds and episodes)")
    for ax, task in zip(axes, experiment.tasks, strict=True):
        groups = sorted(
            (label, values) for (env_id, label), values in returns.items() if env_id == task
        )
        if groups:
            ax.boxplot([v for _, v in groups], showfliers=True)
            ax.set_xticks(
                range(1, len(groups) + 1), [g for g, _ in groups], rotation=45, fontsize=7
            )
        ax.set_xlabel("")
        ax.set_ylabel("return")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def draw(
    experiment: Experiment, trials: list[Trial], rows: list[dict[str, Any]], folder: Path
) -> list[Path]:
    """Every figure the experiment names; returns the files written."""
    written = []
    if "curves" in experiment.figures:
        written.append(
            _curves(experiment, trials, "eval/return", "eval return", folder / "return_curves.png")
        )
        written.append(
            _curves(
                experiment,
                trials,
                "eval/success_rate",
                "eval success rate",
                folder / "success_curves.png",
            )
        )
    if "bias" in experiment.figures:
        written.append(
            _curves(
                experiment,
                trials,
                "eval/estimation_bias",
                "estimation bias",
                folder / "estimation_bias.png",
            )
        )
    if "boxplots" in experiment.figures:
        written.append(_boxplots(experiment, rows, folder / "final_returns.png"))
    if "trajectories" in experiment.figures:
        from hybrid_agents.experiments.trajectories import draw_strips

        written += draw_strips(experiment, trials, folder)
    return [p for p in written if p is not None]
