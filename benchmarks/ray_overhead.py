"""What Ray costs the experiment runner: cluster start-up, Tune's cost per trial, and the same toy
trials run through Ray and in-process, one at a time.

    python benchmarks/ray_overhead.py --trials 6 --empty-trials 20

Prints the figures and writes them to `--out`/ray_overhead.json.
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass
from pathlib import Path

import tyro

from hybrid_agents.experiments.__main__ import ExperimentArgs, build
from hybrid_agents.experiments.ray_runner import run_on_ray
from hybrid_agents.experiments.trials import run_trial

TINY = '{"learning_starts": 100, "batch_size": 32, "algo": {"hidden_sizes": [32, 32]}}'


@dataclass
class Args:
    trials: int = 6
    """Toy trials (seeds) run both ways."""
    empty_trials: int = 20
    """Trials that do nothing but report, for Tune's own cost per trial."""
    env_steps: int = 1000
    out: Path = Path("runs/ray_overhead")


def _empty(_params: dict) -> None:
    from ray import tune

    tune.report({"done": 1})


def main() -> None:
    args = tyro.cli(Args)
    import ray
    from ray import tune

    started = time.perf_counter()
    ray.init(num_cpus=1, include_dashboard=False, log_to_driver=False)
    init_s = time.perf_counter() - started

    started = time.perf_counter()
    tune.Tuner(
        tune.with_resources(_empty, {"cpu": 1}),
        param_space={"i": tune.grid_search(list(range(args.empty_trials)))},
        tune_config=tune.TuneConfig(max_concurrent_trials=1),
        run_config=tune.RunConfig(storage_path=str((args.out / "ray").resolve()), verbose=0),
    ).fit()
    empty_s = (time.perf_counter() - started) / args.empty_trials

    def grid(out: Path):
        return build(
            ExperimentArgs(
                name="bias", profile="smoke", algorithms=("hybrid_td3",),
                tasks=("HybridToyReach-v0",), arms=("none",), splits=("none",),
                seeds=tuple(range(1, args.trials + 1)), total_env_steps=args.env_steps,
                train_overrides=TINY, out=out,
            )
        )[1]  # fmt: skip

    stamp = int(time.time())
    started = time.perf_counter()
    run_on_ray(grid(args.out / f"ray_{stamp}"), "overhead", args.out, max_concurrent=1)
    ray_s = (time.perf_counter() - started) / args.trials
    ray.shutdown()

    started = time.perf_counter()
    for trial in grid(args.out / f"direct_{stamp}"):
        run_trial(trial)
    direct_s = (time.perf_counter() - started) / args.trials

    figures = {
        "ray_init_s": init_s,
        "tune_s_per_empty_trial": empty_s,
        "toy_trial_s_through_ray": ray_s,
        "toy_trial_s_in_process": direct_s,
        "ray_overhead_s_per_trial": ray_s - direct_s,
        "trials": args.trials,
        "env_steps_per_trial": args.env_steps,
    }
    for name, value in figures.items():
        print(f"{name:28s} {value:.2f}" if isinstance(value, float) else f"{name:28s} {value}")
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "ray_overhead.json").write_text(json.dumps(figures, indent=2) + "\n")


if __name__ == "__main__":
    main()
