"""Gradient updates per second of ours beside Stable-Baselines3's counterpart.

    python benchmarks/update_throughput.py --threads 1 --rounds 3
    python benchmarks/update_throughput.py --algorithms hysac hytqc --threads 1 --rounds 3

Pairs: ``hybrid_td3`` with SB3's TD3, ``hysac`` with SB3's SAC, ``hytqc`` with sb3-contrib's
TQC (5 critics of 25 quantiles, 2 dropped per critic, as ours). Same sizes for both (batch 256,
256x256 networks, 75 observation dims, 6 joints + suction; SB3 sees the suction as one more
Box element), one process, interleaved rounds so that a busy machine slows both alike; prints
the best round of each and the ratio. SB3 is timed with its own ``train`` on a replay buffer
filled with random transitions.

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
    """Also time ours under torch.compile (slow to warm up on the CPU)."""
    algorithms: tuple[str, ...] = ("hybrid_td3",)
    """Ours to time, each beside its SB3 counterpart (SB3_COUNTERPARTS)."""


class _RandomBoxEnv(gym.Env):
    """Only there to give SB3 its spaces and fill its buffer."""

    observation_space = gym.spaces.Box(-1, 1, (75,), np.float32)
    action_space = gym.spaces.Box(-1, 1, (7,), np.float32)

    def reset(self, seed=None, options=None):
        return self.observation_space.sample(), {}

    def step(self, action):
        return self.observation_space.sample(), 0.0, False, False, {}


def _sb3_model(name: str):
    """The SB3 counterpart of one of ours, at the same sizes."""
    if name == "hytqc":
        from sb3_contrib import TQC

        return TQC("MlpPolicy", _RandomBoxEnv(), batch_size=256, learning_starts=10_000,
                   top_quantiles_to_drop_per_net=2, device="cpu", verbose=0,
                   policy_kwargs=dict(net_arch=[256, 256], n_critics=5, n_quantiles=25))  # fmt: skip
    import stable_baselines3

    cls = {"hybrid_td3": stable_baselines3.TD3, "hysac": stable_baselines3.SAC}[name]
    return cls("MlpPolicy", _RandomBoxEnv(), batch_size=256, learning_starts=10_000,
               policy_kwargs=dict(net_arch=[256, 256]), device="cpu", verbose=0)  # fmt: skip


SB3_COUNTERPARTS = {"hybrid_td3": "sb3 TD3", "hysac": "sb3 SAC", "hytqc": "sb3-contrib TQC"}


def sb3_rate(name: str, updates: int) -> float:
    model = _sb3_model(name)
    model.learn(10_000)  # random warm-up actions only: fills the buffer, no update
    model.train(gradient_steps=30, batch_size=256)
    start = time.perf_counter()
    model.train(gradient_steps=updates, batch_size=256)
    return updates / (time.perf_counter() - start)


def main(args: Args) -> dict[str, float]:
    unknown = sorted(set(args.algorithms) - set(SB3_COUNTERPARTS))
    if unknown:
        raise SystemExit(f"No SB3 counterpart for {unknown}; allowed: {list(SB3_COUNTERPARTS)}")
    torch.set_num_threads(args.threads)

    def ours(name: str, precision: str, compile: bool = False):
        return lambda: measure(
            ThroughputConfig(
                algorithm=name,
                updates=args.updates,
                threads=args.threads,
                matmul_precision=precision,
                compile=compile,
            )
        )

    def sb3(name: str, precision: str):
        def timer() -> float:
            with matmul_precision(precision):
                return sb3_rate(name, args.updates)

        return timer

    timers = {}
    for name in args.algorithms:
        other = SB3_COUNTERPARTS[name]
        timers[f"{name} (medium)"] = ours(name, "medium")
        timers[f"{name} (highest)"] = ours(name, "highest")
        timers[f"{other} (highest)"] = sb3(name, "highest")
        timers[f"{other} (medium)"] = sb3(name, "medium")
        if args.compile:
            timers[f"{name} (compile)"] = ours(name, "medium", compile=True)
    best = {name: 0.0 for name in timers}
    for _ in range(args.rounds):
        for name, timer in timers.items():
            best[name] = max(best[name], timer())
    for name, rate in best.items():
        print(f"{name:>28}: {rate:7.1f} updates/s (batch 256, 256x256, {args.threads} thread(s))")
    for name in args.algorithms:
        other = SB3_COUNTERPARTS[name]
        for precision in ("highest", "medium"):
            ratio = best[f"{name} ({precision})"] / best[f"{other} ({precision})"]
            print(f"{name} / {other} at {precision}: {ratio:.2f}x")
    return best


if __name__ == "__main__":
    main(tyro.cli(Args))
