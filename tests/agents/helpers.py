"""Helpers shared by the hybrid_agents tests."""

from __future__ import annotations

from pathlib import Path

from hybrid_agents.algorithms import AlgorithmConfig
from hybrid_agents.training.config import TrainConfig


def tiny_config(run_dir: Path | str, **overrides) -> TrainConfig:
    """A run of a few hundred toy steps with tiny networks (a few seconds)."""
    algo = overrides.pop("algo", AlgorithmConfig(hidden_sizes=(32, 32)))
    values = dict(
        env_id="HybridToyReach-v0",
        algorithm="hybrid_td3",
        total_env_steps=300,
        num_envs=1,
        seed=3,
        device="cpu",
        run_dir=str(run_dir),
        buffer_size=5_000,
        batch_size=32,
        learning_starts=100,
        eval_interval=0,
        eval_episodes=2,
        checkpoint_interval=100,
        log_interval=100,
        tensorboard=False,
        progress_bar=False,
        algo=algo,
    )
    values.update(overrides)
    return TrainConfig(**values)
