"""Control steps per second of every hybrid task next to ManiSkill's PickCube-v1, in one run.

Random actions, state observations, physx_cpu, one env; episodes reset when they end (reset
time is included, as a trainer sees it). torch runs on ``--torch-threads`` threads (1, as the
trainer does on the CPU): the tasks' per-step tensor work is small, and with torch's default of
one thread per core it slows down several times on a machine whose other cores are busy
(``benchmarks/step_profile.py`` shows where). Prints a table with the mean reset time, the
memory an env adds to the process (resident set, at construction) and the ratio to
PickCube-v1.

    python benchmarks/env_throughput.py --steps 2000
    python benchmarks/env_throughput.py --steps 2000 --pool-size 8   # the small-pool option
"""

from __future__ import annotations

import os
import time
from dataclasses import dataclass

import gymnasium as gym
import mani_skill.envs  # noqa: F401
import numpy as np
import torch
import tyro

import maniskill_hybrid  # noqa: F401  (registers the tasks)
from maniskill_hybrid.tasks import TASK_IDS


@dataclass
class Args:
    steps: int = 2000
    """Control steps per environment."""
    robot: str = "uf850"
    """Robot of the hybrid tasks."""
    seed: int = 0
    pool_size: int | None = None
    """Object pool of the hybrid tasks (default: the whole split)."""
    torch_threads: int = 1
    """CPU threads of torch (the trainer's default on the CPU); 0: torch's own default."""


def resident_mb() -> float:
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 2**20


def measure(env_id: str, steps: int, seed: int, **kwargs) -> tuple[float, float, float]:
    """(control steps/s including resets, mean reset time in ms, MB added by the env)."""
    before = resident_mb()
    env = gym.make(
        env_id, obs_mode="state", sim_backend="physx_cpu", render_backend="cpu", **kwargs
    )
    added = resident_mb() - before
    env.action_space.seed(seed)
    env.reset(seed=seed)
    for _ in range(20):  # warm-up
        env.step(env.action_space.sample())
    env.reset(seed=seed + 1)
    reset_times = []
    start = time.perf_counter()
    for _ in range(steps):
        _, _, terminated, truncated, _ = env.step(env.action_space.sample())
        if bool(terminated.any() or truncated.any()):
            t0 = time.perf_counter()
            env.reset()
            reset_times.append(time.perf_counter() - t0)
    elapsed = time.perf_counter() - start
    env.close()
    reset_ms = 1e3 * float(np.mean(reset_times)) if reset_times else float("nan")
    return steps / elapsed, reset_ms, added


def main(args: Args) -> None:
    if args.torch_threads < 0:
        raise ValueError(
            f"--torch-threads must be >= 0 (0: torch's default), got {args.torch_threads}"
        )
    if args.torch_threads:
        torch.set_num_threads(args.torch_threads)
    print(f"torch threads: {torch.get_num_threads()}")
    rows = [("PickCube-v1", *measure("PickCube-v1", args.steps, args.seed))]
    pool = {} if args.pool_size is None else {"pool_size": args.pool_size}
    for env_id in TASK_IDS:
        rows.append(
            (env_id, *measure(env_id, args.steps, args.seed, robot_uids=args.robot, **pool))
        )
    base = rows[0][1]
    print(f"{'env':<16} {'steps/s':>9} {'reset ms':>9} {'env MB':>7} {'vs PickCube':>12}")
    for env_id, rate, reset_ms, added in rows:
        print(f"{env_id:<16} {rate:9.1f} {reset_ms:9.2f} {added:7.0f} {rate / base:11.2f}x")


if __name__ == "__main__":
    main(tyro.cli(Args))
