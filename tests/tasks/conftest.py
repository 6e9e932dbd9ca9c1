"""Fixtures of the task-pack tests: physx_cpu, state observations, one env."""

from __future__ import annotations

import gymnasium as gym
import pytest

import maniskill_hybrid  # noqa: F401  (registers tasks)

CPU = dict(obs_mode="state", sim_backend="physx_cpu", render_backend="cpu")


def make(env_id: str, **kwargs) -> gym.Env:
    return gym.make(env_id, **{**CPU, **kwargs})


@pytest.fixture(scope="session")
def env_cache():
    """Envs shared across tests (creating one costs ~1 s); tests must reset before use."""
    cache: dict = {}

    def get(env_id: str, **kwargs) -> gym.Env:
        key = (env_id, tuple(sorted(kwargs.items())))
        if key not in cache:
            cache[key] = make(env_id, **kwargs)
        return cache[key]

    yield get
    for env in cache.values():
        env.close()
