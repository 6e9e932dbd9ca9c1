"""Run the scripted expert on every task: a success table and one video per task.

    python -m maniskill_hybrid.demo_expert --episodes 50 --robot uf850

Writes ``<run-dir>/expert_success.csv``, ``.json`` and ``.md`` and ``videos/<task>.mp4``.
"""

from __future__ import annotations

import json
import sys
import time
from dataclasses import asdict, dataclass
from pathlib import Path

import gymnasium as gym
import numpy as np
import tyro
from tqdm import tqdm

from .expert import ScriptedExpert, run_episode
from .io import atomic_write_text
from .tasks import FAIL_REASONS, TASK_IDS
from .wrappers import RecordEpisode


@dataclass
class Args:
    episodes: int = 10
    """Seeded episodes per task (seeds 0 .. episodes-1)."""
    robot: str = "uf850"
    """Arm: uf850 (default) or any name ``maniskill_hybrid.ROBOTS`` lists."""
    tasks: tuple[str, ...] = TASK_IDS
    """Tasks to run."""
    object_split: str = "train"
    """Object split: train or unseen."""
    run_dir: Path | None = None
    """Output folder (default runs/expert__<robot>__<time>)."""
    video: bool = True
    """Record the first episode of each task as an mp4."""


def evaluate_expert(task: str, args: Args, run_dir: Path) -> dict:
    kwargs = dict(
        obs_mode="state",
        sim_backend="physx_cpu",
        render_backend="cpu",
        robot_uids=args.robot,
        object_split=args.object_split,
    )
    env = gym.make(task, **kwargs)
    expert = ScriptedExpert(env)
    results = []
    interactive = sys.stderr.isatty()  # off a terminal, a line every 30 s, not every episode
    bar = tqdm(range(args.episodes), desc=f"{task} expert", leave=False, ascii=not interactive,
               mininterval=0.1 if interactive else 30.0)  # fmt: skip
    for seed in bar:
        results.append(run_episode(env, expert, seed=seed))
    env.close()
    if args.video:
        video_env = RecordEpisode(
            gym.make(task, render_mode="rgb_array", **kwargs),
            str(run_dir / "videos"),
            save_trajectory=False,
            video_fps=20,
            save_on_reset=False,
        )
        run_episode(video_env, ScriptedExpert(video_env), seed=0)
        video_env.flush_video(name=task)
        video_env.close()
    # An episode that neither succeeded nor failed ran out of time: count it too.
    fails = [
        FAIL_REASONS[r["fail_reason"]] if r["fail_reason"] else "time_limit"
        for r in results
        if not r["success"]
    ]
    return {
        "task": task,
        "robot": args.robot,
        "object_split": args.object_split,
        "episodes": len(results),
        "success_rate": float(np.mean([r["success"] for r in results])),
        "mean_steps": float(np.mean([r["steps"] for r in results])),
        "mean_return": float(np.mean([r["return"] for r in results])),
        "failures": {reason: fails.count(reason) for reason in sorted(set(fails))},
    }


def main(args: Args) -> list[dict]:
    run_dir = (
        args.run_dir or Path("runs") / f"expert__{args.robot}__{time.strftime('%Y%m%d-%H%M%S')}"
    )
    run_dir.mkdir(parents=True, exist_ok=True)
    rows = [evaluate_expert(task, args, run_dir) for task in args.tasks]
    header = "| task | robot | split | episodes | success | mean steps | mean return |\n|---|---|---|---|---|---|---|\n"
    table = header + "".join(
        f"| {r['task']} | {r['robot']} | {r['object_split']} | {r['episodes']} | {100 * r['success_rate']:.0f}% "
        f"| {r['mean_steps']:.1f} | {r['mean_return']:.2f} |\n"
        for r in rows
    )
    csv = "task,robot,object_split,episodes,success_rate,mean_steps,mean_return\n" + "".join(
        f"{r['task']},{r['robot']},{r['object_split']},{r['episodes']},{r['success_rate']:.4f},"
        f"{r['mean_steps']:.2f},{r['mean_return']:.4f}\n"
        for r in rows
    )
    atomic_write_text(run_dir / "expert_success.md", table)
    atomic_write_text(run_dir / "expert_success.csv", csv)
    atomic_write_text(
        run_dir / "expert_success.json",
        json.dumps({"args": _jsonable(asdict(args)), "results": rows}, indent=2),
    )
    print(table)
    print(f"results in {run_dir}")
    return rows


def _jsonable(d: dict) -> dict:
    return {
        k: (str(v) if isinstance(v, Path) else list(v) if isinstance(v, tuple) else v)
        for k, v in d.items()
    }


if __name__ == "__main__":
    main(tyro.cli(Args))
