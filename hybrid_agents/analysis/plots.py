"""PNG plots of a run, drawn from its metrics CSV (matplotlib's headless Agg backend).

`learning_curve.png`: evaluation return and success rate (with the Wilson 95% band) over
env steps, and the training episode return. `estimation_bias.png`: the critics'
estimation bias over env steps (min of the critics, their mean, and the bootstrapped
variant; see `hybrid_agents.training.rollouts`). `stage_funnel.png`: the fraction of evaluation and
training episodes that reached each stage of the task (`hybrid_agents.analysis.episode_metrics`).
"""

from __future__ import annotations

import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402  (the backend must be chosen first)

from hybrid_agents.training.logger import CSV_NAME, read_metrics  # noqa: E402


def _finite(steps: list[int], values: list[float]) -> tuple[list[int], list[float]]:
    kept = [(s, v) for s, v in zip(steps, values, strict=True) if not math.isnan(v)]
    return [s for s, _ in kept], [v for _, v in kept]


def plot_run(run_dir: str | Path) -> list[Path]:
    """Write the plots next to the CSV; returns the files written (none without data)."""
    run_dir = Path(run_dir)
    csv_path = run_dir / CSV_NAME
    if not csv_path.exists():
        return []
    series = read_metrics(csv_path)
    written: list[Path] = []

    fig, (ax_return, ax_success) = plt.subplots(1, 2, figsize=(11, 4))
    for name, label in (
        ("eval/return", "eval return"),
        ("train/episode_return", "train episode return"),
    ):
        if name in series:
            ax_return.plot(*_finite(*series[name]), label=label)
    ax_return.set(xlabel="env steps", ylabel="return", title="Return")
    ax_return.legend(loc="best")
    if "eval/success_rate" in series:
        steps, rate = series["eval/success_rate"]
        ax_success.plot(steps, rate, label="eval success rate")
        if "eval/success_ci_low" in series and "eval/success_ci_high" in series:
            ax_success.fill_between(
                steps,
                series["eval/success_ci_low"][1],
                series["eval/success_ci_high"][1],
                alpha=0.25,
                label="Wilson 95%",
            )
    if "train/success_rate" in series:
        ax_success.plot(
            *_finite(*series["train/success_rate"]), label="train success rate", alpha=0.6
        )
    ax_success.set(xlabel="env steps", ylabel="success rate", ylim=(-0.02, 1.02), title="Success")
    ax_success.legend(loc="best")
    fig.tight_layout()
    written.append(run_dir / "learning_curve.png")
    fig.savefig(written[-1], dpi=100)
    plt.close(fig)

    bias_names = [
        ("eval/estimation_bias", "min of critics (exact pairs)"),
        ("eval/estimation_bias_mean_critic", "mean of critics (exact pairs)"),
        ("eval/estimation_bias_bootstrapped", "min of critics (truncations bootstrapped)"),
    ]
    if any(name in series for name, _ in bias_names):
        fig, ax = plt.subplots(figsize=(6, 4))
        for name, label in bias_names:
            if name in series:
                ax.plot(*_finite(*series[name]), label=label)
        ax.axhline(0.0, color="grey", lw=0.8)
        ax.set(
            xlabel="env steps",
            ylabel="Q - Monte-Carlo return",
            title="Estimation bias (positive = over)",
        )
        ax.legend(loc="best")
        fig.tight_layout()
        written.append(run_dir / "estimation_bias.png")
        fig.savefig(written[-1], dpi=100)
        plt.close(fig)

    funnel_path = _plot_funnel(series, run_dir / "stage_funnel.png")
    if funnel_path is not None:
        written.append(funnel_path)
    return written


def _plot_funnel(series: dict, path: Path) -> Path | None:
    """Stage funnel over env steps: evaluation (left) and training episodes (right)."""
    panels = [
        (prefix, [n for n in series if n.startswith(f"{prefix}/funnel/")])
        for prefix in ("eval", "train")
    ]
    if not any(names for _, names in panels):
        return None
    fig, axes = plt.subplots(1, 2, figsize=(11, 4))
    for ax, (prefix, names) in zip(axes, panels, strict=True):
        for name in names:
            ax.plot(*_finite(*series[name]), label=name.rsplit("/", 1)[-1])
        ax.set(xlabel="env steps", ylabel="fraction of episodes", ylim=(-0.02, 1.02))
        ax.set_title(f"Stage funnel ({prefix})")
        if names:
            ax.legend(loc="best")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path
