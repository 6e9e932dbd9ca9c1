"""Hybrid TD3 really learns the toy task (about 20 s on two CPU cores)."""

from __future__ import annotations

import gymnasium as gym

from hybrid_agents.algorithms import AlgorithmConfig
from hybrid_agents.envs import toy as toy_envs  # noqa: F401  (registers HybridToyReach-v0)
from hybrid_agents.training.off_policy import train

from .helpers import tiny_config


def random_success_rate(episodes: int = 200) -> float:
    env = gym.make("HybridToyReach-v0")
    env.action_space.seed(0)
    successes = 0
    for episode in range(episodes):
        env.reset(seed=episode)
        while True:
            _, _, terminated, truncated, info = env.step(env.action_space.sample())
            if terminated or truncated:
                successes += info["success"]
                break
    return successes / episodes


def test_hybrid_td3_learns_toy_reach(tmp_path) -> None:
    config = tiny_config(
        tmp_path / "run", seed=1, total_env_steps=4_000, learning_starts=500, batch_size=128,
        buffer_size=10_000, eval_episodes=50, checkpoint_interval=10_000, log_interval=1_000,
        algo=AlgorithmConfig(hidden_sizes=(64, 64)),
    )  # fmt: skip
    summary = train(config)
    baseline = random_success_rate()
    assert baseline < 0.1
    assert summary["eval/success_rate"] >= 0.3, summary  # deterministic policy, 50 episodes
    assert summary["eval/success_ci_low"] > baseline + 0.1
