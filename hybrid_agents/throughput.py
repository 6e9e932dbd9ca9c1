"""Gradient updates per second of an algorithm on random data: `python -m hybrid_agents.throughput`.

Isolates the learner from the simulator, so the number says what the update costs on
this machine (the defaults mimic HybridReach-v1: 75 observation dims, 6 joints + suction).
"""

from __future__ import annotations

import contextlib
import time
from dataclasses import dataclass, field

import torch
import tyro
from gymnasium import spaces

from hybrid_agents.algorithms import AlgorithmConfig, get_algorithm
from hybrid_agents.envs.spaces import HybridActionSpec
from hybrid_agents.training.buffer import ReplayBuffer
from hybrid_agents.training.config import (
    MatmulPrecision,
    TrainConfig,
    matmul_precision,
    resolve_device,
)


@dataclass
class ThroughputConfig:
    """Time gradient updates on random transitions."""

    algorithm: str = "hybrid_td3"
    """Algorithm name."""
    batch_size: int = 256
    """Transitions per update."""
    obs_dim: int = 75
    """Observation dimension."""
    joints: int = 6
    """Continuous dimension (one block shared by 2 modes)."""
    updates: int = 300
    """Timed updates (after 30 warm-up updates)."""
    device: str = "auto"
    """Torch device."""
    threads: int | None = None
    """torch CPU threads (default: torch's choice)."""
    compile: bool = False
    """torch.compile the networks (the warm-up then includes the compilation)."""
    matmul_precision: MatmulPrecision = TrainConfig.matmul_precision
    """float32 matmul precision (the trainer's default; "highest": full float32)."""
    algo: AlgorithmConfig = field(default_factory=AlgorithmConfig)
    """Hyperparameters (hidden sizes matter most)."""
    task: str | None = None
    """Start from this env's preset algorithm settings (e.g. HybridPick-v1: LayerNorm critics,
    mode heads, the saturation penalty); --algo flags that change a class default go over them."""
    profile: bool = False
    """Also print torch.profiler's table of the timed updates, most self CPU time first."""


def measure(config: ThroughputConfig) -> float:
    """Updates per second."""
    with matmul_precision(config.matmul_precision):
        return _measure(config)


def algorithm_config(config: ThroughputConfig) -> AlgorithmConfig:
    """--algo, over the preset of --task where one is named."""
    if config.task is None:
        return config.algo
    from hybrid_agents.training.presets import TASK_PRESETS, task_defaults

    if config.task not in TASK_PRESETS:
        raise ValueError(
            f"--task {config.task!r} has no preset of its own; tasks with one: "
            f"{', '.join(TASK_PRESETS)} (the others use the class defaults: leave --task out)"
        )
    changed = {
        name: value
        for name, value in vars(config.algo).items()
        if value != getattr(AlgorithmConfig(), name)
    }
    return task_defaults(config.task, algo=changed).algo


def _measure(config: ThroughputConfig) -> float:
    if config.threads is not None:
        torch.set_num_threads(config.threads)
    device = resolve_device(config.device)
    space = spaces.Dict(
        {"joint_vel": spaces.Box(-1, 1, (config.joints,)), "suction": spaces.Discrete(2)}
    )
    spec = HybridActionSpec.from_space(space)
    algo = algorithm_config(config)
    algorithm = get_algorithm(config.algorithm)(config.obs_dim, spec, algo, device, 0)
    if config.compile:
        algorithm.compile()
    n = 10_000
    buffer = ReplayBuffer(n, config.obs_dim, spec.continuous_dim, spec.num_modes, device)
    g = torch.Generator().manual_seed(0)
    buffer.add(
        torch.randn(n, config.obs_dim, generator=g),
        torch.rand(n, spec.continuous_dim, generator=g) * 2 - 1,
        torch.randint(2, (n,), generator=g),
        torch.randn(n, generator=g),
        torch.randn(n, config.obs_dim, generator=g),
        (torch.rand(n, generator=g) < 0.05).float(),
    )
    sampler = torch.Generator(device).manual_seed(1)
    for _ in range(30):
        algorithm.update(buffer.sample(config.batch_size, sampler))
    if device.type == "cuda":
        torch.cuda.synchronize()
    with torch.profiler.profile() if config.profile else contextlib.nullcontext() as profiler:
        start = time.perf_counter()
        for _ in range(config.updates):
            algorithm.update(buffer.sample(config.batch_size, sampler))
        if device.type == "cuda":
            torch.cuda.synchronize()
        elapsed = time.perf_counter() - start
    if config.profile:  # the profiler's own cost is in `elapsed`; the shares are what count
        print(profiler.key_averages().table(sort_by="self_cpu_time_total", row_limit=15))
    return config.updates / elapsed


def main() -> None:
    config = tyro.cli(ThroughputConfig)
    algorithm_config(config)  # a bad --task fails here, before any work
    rate = measure(config)
    print(
        f"{config.algorithm}: {rate:.1f} updates/s (batch {config.batch_size}, hidden {algorithm_config(config).hidden_sizes}, "
        f"threads {torch.get_num_threads()}, compile {config.compile}, precision {config.matmul_precision}, device {resolve_device(config.device)}"
        f"{'' if config.task is None else f', preset of {config.task}'})"
    )


if __name__ == "__main__":
    main()
