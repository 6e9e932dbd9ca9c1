"""Aggregate a grid's finished trials: CSV, a markdown report, and the experiment's figures.

Written into `{out}/report/{experiment}/`: `results.csv` (a row per trial and split),
`summary.csv` (mean and std over seeds per algorithm, task, arm and split), `report.md`
(for `table1` the paper's Table I layout with the paper's numbers beside ours) and the PNG
figures the experiment names. Unfinished trials are counted and left out, so a report of a
sweep in progress is already correct for what has finished.
"""

from __future__ import annotations

import csv
import io
import json
import math
from collections import defaultdict
from pathlib import Path
from typing import Any

import numpy as np

from hybrid_agents.experiments.grids import PAPER_TABLE1, Experiment
from hybrid_agents.experiments.trials import Trial

RESULT_COLUMNS = (
    "trial_id", "algorithm", "env_id", "robot", "seed", "split", "env_steps", "success_rate",
    "mean_return", "estimation_bias", "train_wall_s",
)  # fmt: skip


def result_rows(trials: list[Trial]) -> list[dict[str, Any]]:
    """A row per finished trial and evaluated split."""
    rows = []
    for trial in trials:
        if not trial.done():
            continue
        result = json.loads(trial.result_path.read_text())
        for split, ev in result["evaluations"].items():
            rows.append(
                {
                    "trial_id": trial.trial_id,
                    "algorithm": trial.algorithm,
                    "env_id": trial.env_id,
                    "robot": trial.robot or "",
                    "seed": trial.seed,
                    "split": split,
                    "env_steps": result["env_steps"],
                    "success_rate": ev["success_rate"],
                    "mean_return": ev["mean_return"],
                    "estimation_bias": ev["bias"].get("estimation_bias"),
                    "train_wall_s": result["train_wall_s"],
                    "returns": ev["returns"],
                }  # fmt: skip
            )
    return rows


def _mean_std(values: list[float]) -> tuple[float, float]:
    array = np.asarray([v for v in values if v is not None and math.isfinite(v)], float)
    if array.size == 0:
        return math.nan, math.nan
    return float(array.mean()), float(array.std())  # population std, as the paper's table


def summarize(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Mean and std over seeds per (algorithm, env, robot, split)."""
    groups: dict[tuple, list[dict]] = defaultdict(list)
    for row in rows:
        groups[(row["algorithm"], row["env_id"], row["robot"], row["split"])].append(row)
    summary = []
    for (algorithm, env_id, robot, split), members in groups.items():
        success = _mean_std([m["success_rate"] for m in members])
        ret = _mean_std([m["mean_return"] for m in members])
        summary.append(
            {
                "algorithm": algorithm,
                "env_id": env_id,
                "robot": robot,
                "split": split,
                "seeds": len(members),
                "success_mean": success[0],
                "success_std": success[1],
                "return_mean": ret[0],
                "return_std": ret[1],
            }  # fmt: skip
        )
    return summary


def _csv_text(rows: list[dict[str, Any]], columns: tuple[str, ...] | list[str]) -> str:
    buffer = io.StringIO()
    writer = csv.DictWriter(buffer, fieldnames=list(columns), extrasaction="ignore")
    writer.writeheader()
    writer.writerows(rows)
    return buffer.getvalue()


def _percent(mean: float, std: float) -> str:
    return "-" if math.isnan(mean) else f"{100 * mean:.2f} ± {100 * std:.2f}"


def success_table(experiment: Experiment, summary: list[dict[str, Any]]) -> str:
    """Markdown in Table I's layout: a block per split, a row per arm, a column per task."""
    cells = {(s["split"], s["robot"], s["env_id"]): s for s in summary}
    tasks = experiment.tasks
    lines = []
    for split in experiment.splits:
        key = split or "default"
        lines += [
            f"**{key} objects** (ours, success % mean ± std over seeds; paper in brackets)",
            "",
        ]
        names = [t.split(":")[-1].removeprefix("Hybrid").split("-v")[0] for t in tasks]
        lines.append("| arm | " + " | ".join(names) + " |")
        lines.append("|---" * (len(tasks) + 1) + "|")
        for arm in experiment.arms:
            row = [str(arm)]
            for task in tasks:
                cell = cells.get((key, arm or "", task))
                ours = _percent(cell["success_mean"], cell["success_std"]) if cell else "-"
                seeds = f" (n={cell['seeds']})" if cell else ""
                paper = PAPER_TABLE1.get((key, arm, task))
                row.append(ours + seeds + (f" [{paper[0]:.2f} ± {paper[1]:.2f}]" if paper else ""))
            lines.append("| " + " | ".join(row) + " |")
        lines.append("")
    return "\n".join(lines)


def results_table(summary: list[dict[str, Any]]) -> str:
    lines = [
        "| algorithm | task | arm | split | seeds | success % | final return |",
        "|---|---|---|---|---|---|---|",
    ]
    for s in sorted(summary, key=lambda s: (s["env_id"], s["robot"], s["split"], s["algorithm"])):
        ret = (
            "-"
            if math.isnan(s["return_mean"])
            else f"{s['return_mean']:.2f} ± {s['return_std']:.2f}"
        )
        lines.append(
            f"| {s['algorithm']} | {s['env_id']} | {s['robot'] or '-'} | {s['split']} | "
            f"{s['seeds']} | {_percent(s['success_mean'], s['success_std'])} | {ret} |"
        )
    return "\n".join(lines) + "\n"


def write_report(experiment: Experiment, trials: list[Trial], out: Path) -> Path:
    """Write the CSVs, report.md and the figures; returns the report folder."""
    from hybrid_agents.experiments import figures
    from hybrid_agents.training.checkpoint import atomic_write_text

    folder = out / "report" / experiment.name
    folder.mkdir(parents=True, exist_ok=True)
    rows = result_rows(trials)
    summary = summarize(rows)
    atomic_write_text(folder / "results.csv", _csv_text(rows, RESULT_COLUMNS))
    atomic_write_text(
        folder / "summary.csv", _csv_text(summary, list(summary[0]) if summary else ["algorithm"])
    )
    finished = sum(t.done() for t in trials)
    text = [
        f"# {experiment.name}: {experiment.what}",
        "",
        f"{finished} of {len(trials)} trials finished; budget profile "
        f"`{trials[0].profile}` ({trials[0].budget.total_env_steps} env steps per trial, "
        f"{trials[0].budget.final_trials} final trials per split).",
        "",
    ]
    if "success_table" in experiment.figures:
        text += [success_table(experiment, summary), ""]
    text += [results_table(summary), ""]
    for path in figures.draw(experiment, trials, rows, folder):
        text.append(f"![{path.stem}]({path.name})")
    atomic_write_text(folder / "report.md", "\n".join(text) + "\n")
    return folder
