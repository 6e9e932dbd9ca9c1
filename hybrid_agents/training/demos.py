"""Scripted-expert demonstrations for the replay buffer (`--demo-episodes N`).

Beyond the paper, for users who have demonstrations: before training, the task's scripted
expert (`maniskill_hybrid.expert`) plays N episodes in an env like the training env, and
its transitions (rewards included, computed by the env as for any other step) are stored
for the off-policy update. With `--demo-ratio r` they are kept in a buffer of their own and
every batch draws a fraction r of its rows from them, so they stay visible however large the
replay buffer grows (as in DDPG from demonstrations, Vecerik et al. 2017); with r = 0 they
are simply the first rows of the replay buffer.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import torch

from hybrid_agents.envs.vector import make_vector_env
from hybrid_agents.training.buffer import ReplayBuffer, ReplayBufferSamples

DEMO_SEED_OFFSET = 20_000  # demonstration episodes use their own seeds


@dataclass
class DemoStats:
    episodes: int
    transitions: int
    success_rate: float
    mean_return: float


def collect_demonstrations(
    env_id: str,
    env_kwargs: dict[str, Any],
    episodes: int,
    seed: int,
    max_episode_steps: int | None = None,
    observe=None,
) -> tuple[DemoStats, ReplayBufferSamples]:
    """Play ``episodes`` expert episodes on physx_cpu; returns their statistics and every
    transition. ``observe(obs)`` sees every observation (the normaliser's update)."""
    try:
        from maniskill_hybrid.expert import ScriptedExpert
        from maniskill_hybrid.tasks.base import HybridTaskEnv
    except ImportError as err:  # pragma: no cover - maniskill_hybrid is a dependency here
        raise ValueError(
            f"--demo-episodes needs maniskill_hybrid's scripted expert: {err}"
        ) from None
    env = make_vector_env(
        env_id,
        1,
        env_kwargs,
        device="cpu",
        sim_backend="physx_cpu",
        max_episode_steps=max_episode_steps,
    )
    try:
        base = env.env.base_env if env.backend == "maniskill" else None
        if not isinstance(base, HybridTaskEnv):
            raise ValueError(f"--demo-episodes needs a maniskill_hybrid task, not {env_id!r}")
        expert = ScriptedExpert(base)
        obs = env.reset(seed=seed + DEMO_SEED_OFFSET)
        if observe is not None:
            observe(obs)
        finished, rows, successes, returns = 0, [], [], []
        while finished < episodes:
            action = expert.act()
            batched = {k: np.asarray(v)[None] for k, v in action.items()}
            a_d, a_c = env.spec.from_env(batched)
            step = env.step(a_d, a_c)
            rows.append((obs, a_c, a_d, step.reward, step.next_obs, step.terminated.float()))
            if observe is not None:
                observe(step.next_obs)
            obs = step.obs
            for episode in step.episodes:
                finished += 1
                successes.append(bool(episode.success))
                returns.append(episode.episode_return)
                expert.reset()
                if observe is not None:
                    observe(obs)
    finally:
        env.close()
    stats = DemoStats(finished, len(rows), float(np.mean(successes)), float(np.mean(returns)))
    return stats, ReplayBufferSamples(*(torch.cat(column) for column in zip(*rows, strict=True)))


def mixed_batch(
    buffer: ReplayBuffer, demos: ReplayBuffer | None, batch_size: int, demo_ratio: float, generator
) -> ReplayBufferSamples:
    """A batch with ``round(demo_ratio * batch_size)`` rows from the demonstrations."""
    n_demo = round(demo_ratio * batch_size) if demos is not None and len(demos) else 0
    if n_demo == 0:
        return buffer.sample(batch_size, generator)
    own = buffer.sample(batch_size - n_demo, generator)
    demo = demos.sample(n_demo, generator)
    return ReplayBufferSamples(*(torch.cat([a, b]) for a, b in zip(own, demo, strict=True)))
