"""A checkpoint's policy beside one env of its task, for the step-by-step probes in benchmarks/
(episode_probe.py, release_probe.py): the same env settings the run trained with."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import torch

from hybrid_agents.envs.vector import build_env_kwargs, ensure_registered, make_vector_env
from hybrid_agents.training.agent import Agent, restore_agent
from hybrid_agents.training.checkpoint import load_checkpoint
from hybrid_agents.training.config import TrainConfig


@dataclass
class ProbeSetup:
    checkpoint: dict[str, Any]
    config: TrainConfig
    split: str | None
    env: Any
    """One env (`make_vector_env`'s wrapper); the caller closes it."""
    agent: Agent


def open_probe(checkpoint_path: str, object_split: str | None, seed: int) -> ProbeSetup:
    """Load a checkpoint (file or run folder) on the CPU with one torch thread and build one env
    of its task, on `object_split` or the split it trained on."""
    torch.set_num_threads(1)
    checkpoint = load_checkpoint(checkpoint_path, "cpu")
    config = TrainConfig.from_dict(checkpoint["config"])
    ensure_registered(config.env_id)
    split = object_split or config.object_split
    env_kwargs = build_env_kwargs(config.robot, split, config.env_kwargs)
    env = make_vector_env(config.env_id, 1, env_kwargs, sim_backend=config.sim_backend,
                          max_episode_steps=config.max_episode_steps)  # fmt: skip
    agent = restore_agent(checkpoint, env.obs_dim, env.spec, "cpu", seed)
    return ProbeSetup(checkpoint, config, split, env, agent)
