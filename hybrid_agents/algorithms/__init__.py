"""The algorithms, one file each, and the registry the commands look names up in."""

from __future__ import annotations

from hybrid_agents.algorithms.common import Algorithm, AlgorithmConfig
from hybrid_agents.algorithms.ddpg import DDPG
from hybrid_agents.algorithms.hybrid_td3 import HybridTD3
from hybrid_agents.algorithms.td3_greedy import TD3Greedy

ALGORITHMS: dict[str, type[Algorithm]] = {
    HybridTD3.name: HybridTD3,
    TD3Greedy.name: TD3Greedy,
    DDPG.name: DDPG,
}
"""Algorithm name -> class; the off-policy loop builds any of them the same way."""


def get_algorithm(name: str) -> type[Algorithm]:
    """The class registered under `name`, or a ValueError listing the known names."""
    try:
        return ALGORITHMS[name]
    except KeyError:
        raise ValueError(
            f"unknown algorithm {name!r}; known algorithms: {', '.join(sorted(ALGORITHMS))}"
        ) from None


__all__ = [
    "ALGORITHMS",
    "Algorithm",
    "AlgorithmConfig",
    "DDPG",
    "HybridTD3",
    "TD3Greedy",
    "get_algorithm",
]
