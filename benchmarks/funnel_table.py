"""The stage funnel of one or more runs side by side, per window of env steps, from their
``metrics.csv``:

    python benchmarks/funnel_table.py --runs runs/put_s150/seed1 runs/put_arrive/seed1 \\
        --source train --window 25000 --last 250000

``--source train`` reads the training windows (``train/funnel/*``, ``train/success_rate``:
every episode the trainer finished, with exploration), ``eval`` the evaluations
(``eval/funnel/*``, ``eval/success_rate``: 20 deterministic episodes each by default). Each
cell is the mean of the run's logged values whose step falls in the window (``(end - window,
end]``). The evaluations are few episodes each; the training windows hold hundreds, so two
runs' funnels differ there for real sooner, though exploration lowers every stage.
``--terms`` adds rows of reward terms (their per-episode sums, ``*/reward_terms/*``, in info
units before the weights), e.g. ``--terms approach collision`` to see a policy that hovers
near its target without touching anything. Prints one markdown table: a row per run and stage
(then term), a column per window.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import tyro

from hybrid_agents.training.logger import CSV_NAME, read_metrics
from maniskill_hybrid.rewards import PENALTY_TERMS, STAGE_TERMS

SOURCES = ("train", "eval")
STAGES = (
    "approached",
    "attached",
    "carried",
    "near_goal",
    "released_in_region",
    "still_in_region",
    "success",
)
TERMS = STAGE_TERMS + PENALTY_TERMS


@dataclass
class Args:
    runs: tuple[Path, ...]
    """Run folders (each with a metrics.csv)."""
    source: str = "train"
    """train (training windows) or eval (evaluations)."""
    window: int = 25_000
    """Env steps per column."""
    last: int | None = None
    """Read up to this step (default: the longest run's last); the last window ends at the
    first multiple of --window at or past it."""
    stages: tuple[str, ...] = ("attached", "carried", "near_goal", "released_in_region", "success")
    """Which stages (of STAGES) make the rows, in order."""
    terms: tuple[str, ...] = ()
    """Reward terms (of TERMS) whose per-episode sums make more rows, after the stages."""


def metric_name(source: str, stage: str) -> str:
    return f"{source}/success_rate" if stage == "success" else f"{source}/funnel/{stage}"


def term_name(source: str, term: str) -> str:
    return f"{source}/reward_terms/{term}"


def windowed(steps: list[int], values: list[float], window: int, ends: list[int]) -> list[float]:
    """Mean of the values with a step in (end - window, end], per end (nan where none)."""
    s, v = np.asarray(steps), np.asarray(values, dtype=float)
    out = []
    for end in ends:
        chosen = v[(s > end - window) & (s <= end)]
        out.append(float(chosen.mean()) if chosen.size else float("nan"))
    return out


def _step(step: int) -> str:
    return f"{step // 1000}k" if step % 1000 == 0 else str(step)


def check(args: Args) -> None:
    if args.source not in SOURCES:
        raise SystemExit(f"error: --source {args.source!r} is not one of {', '.join(SOURCES)}")
    bad = [s for s in args.stages if s not in STAGES]
    if bad:
        raise SystemExit(f"error: unknown stage(s) {bad}; allowed: {', '.join(STAGES)}")
    bad = [t for t in args.terms if t not in TERMS]
    if bad:
        raise SystemExit(f"error: unknown reward term(s) {bad}; allowed: {', '.join(TERMS)}")
    if args.window < 1:
        raise SystemExit(f"error: --window must be >= 1, got {args.window}")
    missing = [str(r) for r in args.runs if not (r / CSV_NAME).is_file()]
    if missing:
        raise SystemExit(f"error: no {CSV_NAME} in {', '.join(missing)}")


def table(args: Args) -> list[str]:
    """The markdown lines: header, separator, a row per run and stage."""
    series = {run: read_metrics(run / CSV_NAME) for run in args.runs}
    last = args.last or max((max(s, default=0) for m in series.values() for s, _ in m.values()))
    ends = list(range(args.window, -(-last // args.window) * args.window + 1, args.window))
    lines = ["| run | stage | " + " | ".join(_step(e) for e in ends) + " |"]
    lines.append("|---|---|" + "---|" * len(ends))
    rows = [(stage, metric_name(args.source, stage)) for stage in args.stages]
    rows += [(f"{term} (sum)", term_name(args.source, term)) for term in args.terms]
    for run, metrics in series.items():
        for label, name in rows:
            steps, values = metrics.get(name, ([], []))
            cells = windowed(steps, values, args.window, ends)
            text = " | ".join("" if np.isnan(c) else f"{c:.2f}" for c in cells)
            lines.append(f"| {run} | {label} | {text} |")
    return lines


def main(args: Args) -> None:
    check(args)
    print("\n".join(table(args)))


if __name__ == "__main__":
    main(tyro.cli(Args))
