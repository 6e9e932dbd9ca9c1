"""Environments as the learners see them: the vector-env factory and adapter, the hybrid
action-space helpers, and the toy envs the fast tests train on."""

from hybrid_agents.envs.spaces import HybridActionSpec, UnsupportedSpaceError, observation_dim
from hybrid_agents.envs.vector import (
    HybridVectorEnv,
    UnknownEnvError,
    build_env_kwargs,
    ensure_registered,
    make_vector_env,
)

__all__ = [
    "HybridActionSpec",
    "HybridVectorEnv",
    "UnknownEnvError",
    "UnsupportedSpaceError",
    "build_env_kwargs",
    "ensure_registered",
    "make_vector_env",
    "observation_dim",
]
