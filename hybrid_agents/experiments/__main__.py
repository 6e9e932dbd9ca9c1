"""python -m hybrid_agents.experiments NAME: one of the paper's results, trained and reported.

    python -m hybrid_agents.experiments list
    python -m hybrid_agents.experiments table1 --profile cpu --arms uf850 --seeds 1 2
    python -m hybrid_agents.experiments table1 --profile paper --address auto --gpus-per-trial 0.25
    python -m hybrid_agents.experiments table1 --report       # aggregate what has finished

Trials run on Ray Tune (a local cluster unless --address joins one); a finished trial is never
rerun, so the same command resumes an interrupted sweep. The report (CSV, report.md, PNG) is
written to {out}/report/{NAME}/ after the sweep, or alone with --report.
"""

from __future__ import annotations

import dataclasses
import json
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated

import tyro

from hybrid_agents.experiments.grids import EXPERIMENTS, PROFILES, Experiment
from hybrid_agents.experiments.trials import ExperimentError, Trial, expand, validate


@dataclass
class ExperimentArgs:
    name: Annotated[str, tyro.conf.Positional, tyro.conf.arg(metavar="NAME")]
    """An experiment (`list` shows them)."""
    profile: str = "cpu"
    """Budget: paper (45,000 episodes), cpu (about an hour here for table1's UF850 row), smoke."""
    algorithms: tuple[str, ...] | None = None
    """Replace the grid's algorithms."""
    tasks: tuple[str, ...] | None = None
    """Replace the grid's tasks (env ids, `module:Name-vN` included)."""
    arms: tuple[str, ...] | None = None
    """Replace the grid's arms (`none` for envs without a robot)."""
    splits: tuple[str, ...] | None = None
    """Replace the evaluated object splits (`none` for envs without splits)."""
    seeds: tuple[int, ...] | None = None
    """Replace the grid's seeds."""
    total_env_steps: int | None = None
    """Replace the profile's env steps per trial."""
    train_overrides: str = "{}"
    """JSON object of trainer fields for every trial, e.g. '{"batch_size": 512, "algo": {...}}'."""
    out: Path = Path("runs/experiments")
    """Root of the trials' run folders and the reports (shared storage on a cluster)."""
    address: str | None = None
    """Ray cluster to join (`auto`, or host:port); default: start a local one."""
    num_cpus: int | None = None
    """CPUs of the local cluster (default: all of this machine's)."""
    cpus_per_trial: float = 1.0
    gpus_per_trial: float | None = None
    """GPUs per trial (fractions share one); default: 1 where the cluster has GPUs, else 0."""
    max_concurrent: int | None = None
    """Trials running at once (default: as many as the resources allow)."""
    report: bool = False
    """Only aggregate the finished trials; train nothing."""
    dry_run: bool = False
    """List the trials and whether each is finished; train nothing."""


def _none(values: tuple[str, ...]) -> tuple[str | None, ...]:
    return tuple(None if v.lower() == "none" else v for v in values)


def build(args: ExperimentArgs) -> tuple[Experiment, list[Trial]]:
    """The experiment with the overrides applied and its trials; every refusal happens here."""
    if args.name not in EXPERIMENTS:
        raise ExperimentError(
            f"unknown experiment {args.name!r}; known: list, {', '.join(EXPERIMENTS)}"
        )
    if args.profile not in PROFILES:
        raise ExperimentError(
            f"unknown budget profile {args.profile!r}; known: {', '.join(PROFILES)}"
        )
    try:
        overrides = json.loads(args.train_overrides)
    except json.JSONDecodeError as err:
        raise ExperimentError(f"--train-overrides is not valid JSON: {err}") from None
    if not isinstance(overrides, dict):
        raise ExperimentError(f"--train-overrides must be a JSON object, got {overrides!r}")
    for name, value in (
        ("cpus-per-trial", args.cpus_per_trial),
        ("gpus-per-trial", 0.0 if args.gpus_per_trial is None else args.gpus_per_trial),
    ):
        if not value >= 0:
            raise ExperimentError(f"--{name} {value} must be >= 0")
    if args.max_concurrent is not None and args.max_concurrent < 1:
        raise ExperimentError(f"--max-concurrent {args.max_concurrent} must be >= 1")
    experiment = EXPERIMENTS[args.name]
    changes = {
        "algorithms": args.algorithms, "tasks": args.tasks, "seeds": args.seeds,
        "arms": _none(args.arms) if args.arms is not None else None,
        "splits": _none(args.splits) if args.splits is not None else None,
    }  # fmt: skip
    experiment = dataclasses.replace(
        experiment,
        **{k: v for k, v in changes.items() if v is not None},
        train_overrides={**experiment.train_overrides, **overrides},
    )
    for axis in ("algorithms", "tasks", "arms", "splits", "seeds"):
        if not getattr(experiment, axis):
            raise ExperimentError(f"--{axis} is empty: the grid has no trials")
    budget = PROFILES[args.profile]
    if args.total_env_steps is not None:
        budget = dataclasses.replace(budget, total_env_steps=args.total_env_steps)
    threads = max(1, int(args.cpus_per_trial))
    trials = expand(experiment, args.profile, budget, args.out, threads)
    validate(trials)
    return experiment, trials


def _list() -> None:
    for e in EXPERIMENTS.values():
        size = len(e.algorithms) * len(e.tasks) * len(e.arms) * len(e.seeds)
        print(f"{e.name:17s} {size:4d} trials  {e.what}")
    print("\nbudget profiles: " + ", ".join(
        f"{name} ({b.total_env_steps} env steps)" for name, b in PROFILES.items()
    ))  # fmt: skip


def main(argv: list[str] | None = None) -> int:
    args = tyro.cli(ExperimentArgs, args=argv, description=__doc__)
    if args.name == "list":
        _list()
        return 0
    try:
        experiment, trials = build(args)
        if args.dry_run:
            for trial in trials:
                print(f"{'done   ' if trial.done() else 'pending'} {trial.trial_id}")
            return 0
        if not args.report:
            from hybrid_agents.experiments.ray_runner import run_on_ray

            started = time.time()
            counts = run_on_ray(
                trials, experiment.name, args.out, address=args.address,
                cpus_per_trial=args.cpus_per_trial, gpus_per_trial=args.gpus_per_trial,
                max_concurrent=args.max_concurrent, num_cpus=args.num_cpus,
            )  # fmt: skip
            print(
                f"[experiments] {experiment.name}: {counts['done']}/{counts['total']} trials "
                f"finished ({counts['finished_before']} before this run), {counts['failed']} "
                f"failed, {(time.time() - started) / 60:.1f} min"
            )
        from hybrid_agents.experiments.report import write_report

        folder = write_report(experiment, trials, args.out)
        print(f"[experiments] report: {folder / 'report.md'}")
        return 0 if all(t.done() for t in trials) or args.report else 1
    except ExperimentError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
