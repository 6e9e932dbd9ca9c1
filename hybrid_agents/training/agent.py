"""An agent is an algorithm plus the observation normaliser it acts through; one place builds
it from a config and restores it from a checkpoint (training resume, evaluation, benchmarks)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import torch

from hybrid_agents.algorithms import get_algorithm
from hybrid_agents.algorithms.common import Algorithm
from hybrid_agents.envs.spaces import HybridActionSpec
from hybrid_agents.training.checkpoint import CheckpointError, check_compatible
from hybrid_agents.training.config import TrainConfig
from hybrid_agents.training.normalizer import RunningNormalizer


@dataclass
class Agent:
    algorithm: Algorithm
    normalizer: RunningNormalizer


def build_agent(
    config: TrainConfig, obs_dim: int, spec: HybridActionSpec, device: torch.device | str, seed: int
) -> Agent:
    """A fresh agent for ``config.algorithm`` with ``config.algo`` hyperparameters."""
    algorithm = get_algorithm(config.algorithm)(
        obs_dim, spec, config.algo, torch.device(device), seed
    )
    normalizer = RunningNormalizer(
        obs_dim, clip=config.obs_clip, std_floor=config.obs_std_floor, device=device
    )
    return Agent(algorithm, normalizer)


def load_agent_state(agent: Agent, checkpoint: dict[str, Any]) -> None:
    """Load a checkpoint's networks, optimisers and normaliser into ``agent``."""
    try:
        agent.algorithm.load_state_dict(checkpoint["algorithm_state"])
        agent.normalizer.load_state_dict(checkpoint["normalizer"])
    except (RuntimeError, KeyError, ValueError) as err:  # e.g. other --algo.hidden-sizes
        raise CheckpointError(
            f"{checkpoint['path']} does not fit the requested networks: {err}"
        ) from None


def restore_agent(
    checkpoint: dict[str, Any],
    obs_dim: int,
    spec: HybridActionSpec,
    device: torch.device | str,
    seed: int,
) -> Agent:
    """The agent a checkpoint holds, for an env with these spaces (checked first)."""
    check_compatible(
        checkpoint, checkpoint["algorithm"], {"obs_dim": obs_dim, "action": spec.describe()}
    )
    config = TrainConfig.from_dict(checkpoint["config"])
    agent = build_agent(config, obs_dim, spec, device, seed)
    load_agent_state(agent, checkpoint)
    return agent
