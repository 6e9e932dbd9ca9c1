"""The main job (`make demo`): train Hybrid TD3 briefly, evaluate it on both object splits.

    python -m hybrid_agents.demo                       # HybridReach-v1, UF850, ~10 min on 2 CPU cores
    python -m hybrid_agents.demo --total-env-steps 100000 --env-id HybridPick-v1

Writes to one run folder: the training run (config, metrics CSV, TensorBoard, checkpoints,
learning-curve and estimation-bias plots), one evaluation JSON per split (100 trials, the
paper's protocol), a video of the trained policy, and `summary.md` / `summary.json`. Running
it again with the same `--run-dir` resumes the training and re-evaluates.
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass
from pathlib import Path

import tyro

from hybrid_agents.evaluate import EvaluateConfig, run_evaluation
from hybrid_agents.training.checkpoint import atomic_write_text
from hybrid_agents.training.off_policy import train
from hybrid_agents.training.presets import task_defaults

SPLITS = ("train", "unseen")


@dataclass
class DemoConfig:
    """A short Hybrid TD3 run on a robot task, then the paper's evaluation on both splits."""

    env_id: str = "HybridReach-v1"
    """Robot task to train on."""
    robot: str = "uf850"
    """Arm: uf850, kuka, panda, kinova or ur5e."""
    total_env_steps: int = 40_000
    """Training budget; 40k steps take about 7 minutes on 2 CPU cores."""
    seed: int = 1
    """Training seed."""
    eval_trials: int = 100
    """Evaluation episodes per object split."""
    video_episodes: bool = True
    """Record videos of the trained policy on the unseen split."""
    run_dir: str | None = None
    """Run folder (default runs/demo__{env}__{robot}__{time}); an existing one is resumed."""


def main(demo: DemoConfig) -> dict:
    run_dir = Path(
        demo.run_dir or f"runs/demo__{demo.env_id}__{demo.robot}__{time.strftime('%Y%m%d-%H%M%S')}"
    )
    started = time.time()
    config = task_defaults(  # the task's defaults (presets), this demo's budget on top
        demo.env_id, robot=demo.robot, object_split="train", total_env_steps=demo.total_env_steps,
        seed=demo.seed, run_dir=str(run_dir), learning_starts=min(5_000, demo.total_env_steps // 4),
        eval_interval=max(demo.total_env_steps // 8, 1), eval_episodes=20,
        checkpoint_interval=max(demo.total_env_steps // 4, 1),
    )  # fmt: skip
    train(config)
    train_minutes = (time.time() - started) / 60
    results = {}
    for split in SPLITS:
        results[split] = run_evaluation(EvaluateConfig(
            checkpoint=str(run_dir), num_trials=demo.eval_trials, object_split=split,
            video=demo.video_episodes and split == "unseen",
        ))  # fmt: skip
    rows = []
    for split, r in results.items():
        low, high = r["success_ci95"]
        bias = r["bias"]
        rows.append(
            f"| {split} | {r['num_episodes']} | {100 * r['success_rate']:.0f}% [{100 * low:.0f}, {100 * high:.0f}] | "
            f"{r['mean_return']:.2f} | {_fmt(bias.get('estimation_bias'))} | {_fmt(bias.get('estimation_bias_bootstrapped'))} |"
        )
    results = {
        split: {k: v for k, v in r.items() if k != "episodes"} for split, r in results.items()
    }
    summary = "\n".join([
        f"# Demo: Hybrid TD3 on {demo.env_id} ({demo.robot})",
        "",
        f"Trained {demo.total_env_steps} env steps (seed {demo.seed}) in {train_minutes:.1f} min; "
        f"total {(time.time() - started) / 60:.1f} min.",
        "",
        "| object split | trials | success (95% CI) | mean return | estimation bias | bias (bootstrapped) |",
        "|---|---|---|---|---|---|",
        *rows,
        "",
        "Plots: learning_curve.png, estimation_bias.png. Videos: eval/*_videos/. "
        "Machine-readable: metrics.csv, eval/*.json, summary.json.",
        "",
    ])  # fmt: skip
    atomic_write_text(run_dir / "summary.md", summary)
    payload = {"config": vars(demo), "train_minutes": train_minutes, "results": results}
    atomic_write_text(run_dir / "summary.json", json.dumps(payload, indent=2, default=str) + "\n")
    print(summary)
    print(f"results in {run_dir}")
    return payload


def _fmt(value) -> str:
    return "n/a" if value is None or value != value else f"{value:+.3f}"


if __name__ == "__main__":
    main(tyro.cli(DemoConfig))
