"""Gradient updates per second: Hybrid TD3 (eager and torch.compile) beside SB3's TD3.

    python benchmarks/update_throughput.py --threads 1 --rounds 3

Same sizes for both (batch 256, 256x256 networks, 75 observation dims, 6 joints + suction; SB3
sees the suction as one more Box element), one process, interleaved rounds so that a busy
machine slows both alike; prints the best round of each. SB3 is timed with its own
``TD3.train`` on a replay buffer filled with random transitions.

Hybrid TD3 runs at the trainer's default float32 matmul precision ("medium": bfloat16
products where the CPU has AMX / AVX512-BF16) and at "highest"; SB3 at torch's default
("highest", what a stock SB3 run gets) and, to show what the setting alone is worth, at
"medium" too.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import gymnasium as gym
import numpy as np
import torch
import tyro

from hybrid_agents.throughput import ThroughputConfig, measure
from hybrid_agents.training.config import matmul_precision


@dataclass
class Args:
    threads: int = 1
    """torch CPU threads."""
    rounds: int = 3
    """Interleaved rounds; the best of each is printed."""
    updates: int = 300
    """Timed updates per round."""
    compile: bool = False
    """Also time Hybrid TD3 under torch.compile (slow to warm up on the CPU)."""


class _RandomBoxEnv(gym.Env):
    """Only there to give SB3 its spaces and fill its buffer."""

    observation_space = gym.spaces.Box(-1, 1, (75,), np.float32)
    action_space = gym.spaces.Box(-1, 1, (7,), np.float32)

    def reset(self, seed=None, options=None):
        return self.observation_space.sample(), {}

    def step(self, action):
        return self.observation_space.sample(), 0.0, False, False, {}


def sb3_td3_rate(updates: int) -> float:
    from stable_baselines3 import TD3

    model = TD3("MlpPolicy", _RandomBoxEnv(), batch_size=256, learning_starts=10_000,
                policy_kwargs=dict(net_arch=[256, 256]), device="cpu", verbose=0)  # fmt: skip
    model.learn(10_000)  # random warm-up actions only: fills the buffer, no update
    model.train(gradient_steps=30, batch_size=256)
    start = time.perf_counter()
    model.train(gradient_steps=updates, batch_size=256)
    return updates / (time.perf_counter() - start)


def main(args: Args) -> None:
    torch.set_num_threads(args.threads)

    def ours(precision: str):
        return lambda: measure(
            ThroughputConfig(updates=args.updates, threads=args.threads, matmul_precision=precision)
        )

    def sb3(precision: str):
        def timer() -> float:
            with matmul_precision(precision):
                return sb3_td3_rate(args.updates)

        return timer

    timers = {
        "hybrid_td3 (medium)": ours("medium"),
        "hybrid_td3 (highest)": ours("highest"),
        "sb3_td3 (highest)": sb3("highest"),
        "sb3_td3 (medium)": sb3("medium"),
    }
    if args.compile:
        timers["hybrid_td3 (compile)"] = lambda: measure(
            ThroughputConfig(updates=args.updates, threads=args.threads, compile=True)
        )
    best = {name: 0.0 for name in timers}
    for _ in range(args.rounds):
        for name, timer in timers.items():
            best[name] = max(best[name], timer())
    for name, rate in best.items():
        print(f"{name:>28}: {rate:7.1f} updates/s (batch 256, 256x256, {args.threads} thread(s))")


if __name__ == "__main__":
    main(tyro.cli(Args))
