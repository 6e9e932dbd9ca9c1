"""Learning benchmark for the multi-stage tasks: Hybrid TD3 on Pick, Move or Put, several seeds.

    python benchmarks/multistage.py --env-id HybridPick-v1 --seeds 1 2 --total-env-steps 500000
    python benchmarks/multistage.py --env-id HybridPick-v1 --seeds 1 2 --total-env-steps 100000 \
        --eval-interval 10000 --demo-episodes 20 --demo-ratio 0.1 --out runs/bench_pick_demos

Each seed is one ordinary training run folder under ``--out`` (``seed{N}``), trained with the
task's defaults (hybrid_agents/training/presets.py; ``--help`` shows them) plus the flags below, evaluated every ``--eval-interval`` env steps over
``--eval-episodes`` deterministic episodes, and checkpointed at every evaluation, so rerunning
the same command resumes an interrupted run instead of starting over. When a run has finished,
its last checkpoint is evaluated over ``--final-trials`` (100, the paper's protocol) on the train
and the unseen split. Prints the success table and writes ``summary.json``,
``learning_curves.png`` and ``stage_funnel.png`` (the mean evaluation funnel) into ``--out``;
each run folder keeps its own metrics CSV, TensorBoard events and plots.
"""

from __future__ import annotations

import json
import multiprocessing as mp
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from hybrid_agents.algorithms import AlgorithmConfig
from hybrid_agents.training.config import Preset, TrainConfig
from hybrid_agents.training.logger import CSV_NAME, read_metrics
from hybrid_agents.training.presets import benchmark_cli, task_defaults
from hybrid_agents.training.validation import validate_train_config


@dataclass
class Args:
    env_id: str = "HybridPick-v1"
    robot: str = "uf850"
    preset: Preset = "task"
    """The trainer's --preset: task (the task's defaults) or none (the class defaults)."""
    seeds: tuple[int, ...] = (1, 2)
    total_env_steps: int = 500_000
    eval_interval: int = 25_000
    eval_episodes: int = 20
    final_trials: int = 100
    """Trials of the final evaluation on each split (the paper reports 100)."""
    demo_episodes: int = 0
    """Scripted-expert episodes in the replay buffer before training (trainer's --demo-episodes)."""
    demo_ratio: float = 0.0
    """Fraction of every batch drawn from the demonstrations (trainer's --demo-ratio)."""
    jobs: int = 2
    """Seeds trained in parallel (processes, one torch thread each)."""
    out: Path = Path("runs/bench_multistage")
    env_kwargs: str = "{}"
    """Further gym.make kwargs as JSON (the trainer's --env-kwargs), merged over the task's."""
    algo: AlgorithmConfig = field(default_factory=AlgorithmConfig)
    """The algorithm's hyperparameters (the trainer's --algo.* flags; default: the task's)."""


def train_config(args: Args, seed: int) -> TrainConfig:
    return task_defaults(
        args.env_id, args.preset, robot=args.robot, object_split="train", seed=seed,
        total_env_steps=args.total_env_steps, run_dir=str(args.out / f"seed{seed}"),
        eval_interval=args.eval_interval, eval_episodes=args.eval_episodes,
        checkpoint_interval=args.eval_interval, progress_bar=False, torch_threads=1,
        demo_episodes=args.demo_episodes, demo_ratio=args.demo_ratio,
        env_kwargs=args.env_kwargs, algo=args.algo,
    )  # fmt: skip


def run_seed(args: Args, seed: int) -> dict:
    import torch

    from hybrid_agents.evaluate import EvaluateConfig, run_evaluation
    from hybrid_agents.training.off_policy import train

    torch.set_num_threads(1)
    config = train_config(args, seed)
    started = time.time()
    summary = train(config)
    wall = time.time() - started
    result = {"seed": seed, "env_steps": summary["env_steps"], "train_wall_s": wall}
    for split in ("train", "unseen"):
        report = run_evaluation(EvaluateConfig(
            checkpoint=str(Path(config.run_dir) / "checkpoints" / "last.pt"),
            num_trials=args.final_trials, object_split=split,
        ))  # fmt: skip
        result[split] = {
            "success_rate": report["success_rate"], "funnel": report["funnel"],
            "success_by_category": report["success_by_category"], "json": report["output"],
        }  # fmt: skip
    print(
        f"seed {seed}: train {result['train']['success_rate']:.0%}, unseen "
        f"{result['unseen']['success_rate']:.0%} after {summary['env_steps']} env steps",
        flush=True,
    )
    return result


def plot(args: Args) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 4))
    funnels: dict[str, list[float]] = {}
    for seed in args.seeds:
        csv_path = args.out / f"seed{seed}" / CSV_NAME
        if not csv_path.exists():
            continue
        series = read_metrics(csv_path)
        if "eval/success_rate" in series:
            ax.plot(*series["eval/success_rate"], label=f"seed {seed}")
        for name, (_, values) in series.items():
            if name.startswith("eval/funnel/"):
                funnels.setdefault(name.rsplit("/", 1)[-1], []).append(values[-1])
    ax.set(xlabel="env steps", ylabel=f"eval success ({args.eval_episodes} episodes)",
           ylim=(-0.02, 1.02), title=f"Hybrid TD3, {args.env_id}, {args.robot}")  # fmt: skip
    ax.legend(loc="best")
    fig.tight_layout()
    fig.savefig(args.out / "learning_curves.png", dpi=100)
    plt.close(fig)
    if funnels:
        fig, ax = plt.subplots(figsize=(6, 4))
        names = list(funnels)
        ax.bar(names, [float(np.mean(funnels[n])) for n in names])
        ax.set(ylabel="fraction of episodes (last evaluation, mean over seeds)", ylim=(0, 1))
        ax.set_title("Stage funnel")
        fig.tight_layout()
        fig.savefig(args.out / "stage_funnel.png", dpi=100)
        plt.close(fig)


def main() -> None:
    args = benchmark_cli(Args)
    for seed in args.seeds:  # bad numbers fail here, before any process starts
        validate_train_config(train_config(args, seed))
    args.out.mkdir(parents=True, exist_ok=True)
    with mp.get_context("spawn").Pool(args.jobs) as pool:
        results = pool.starmap(run_seed, [(args, s) for s in args.seeds])
    plot(args)
    rows = [(r["seed"], r["train"]["success_rate"], r["unseen"]["success_rate"]) for r in results]
    mean_train = float(np.mean([r[1] for r in rows]))
    mean_unseen = float(np.mean([r[2] for r in rows]))
    print(f"\n| {args.env_id} | seed | train | unseen |\n|---|---|---|---|")
    for seed, train_rate, unseen_rate in rows:
        print(f"| | {seed} | {train_rate:.0%} | {unseen_rate:.0%} |")
    print(f"| | mean | {mean_train:.1%} | {mean_unseen:.1%} |")
    summary = {"args": {k: str(v) for k, v in vars(args).items()}, "runs": results,
               "mean_train": mean_train, "mean_unseen": mean_unseen}  # fmt: skip
    (args.out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")


if __name__ == "__main__":
    main()
