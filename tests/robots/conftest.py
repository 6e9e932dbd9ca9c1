"""Fixtures of the arm tests: one env per (task, arm), shared by every test of the session."""

from __future__ import annotations

import gymnasium as gym
import pytest

import maniskill_hybrid  # noqa: F401  (registers arms and tasks)

CPU = dict(obs_mode="state", sim_backend="physx_cpu", render_backend="cpu")
ARMS = ("uf850", "kuka", "panda", "kinova", "ur5e")
NEW_ARMS = ARMS[1:]


@pytest.fixture(scope="session")
def arm_env():
    """``arm_env(task, arm)``: a cached env (creating one costs ~1 s); tests must reset it."""
    cache: dict = {}

    def get(env_id: str, arm: str) -> gym.Env:
        if (env_id, arm) not in cache:
            cache[env_id, arm] = gym.make(env_id, robot_uids=arm, **CPU)
        return cache[env_id, arm]

    yield get
    for env in cache.values():
        env.close()


def reset_home(env, seed: int = 0):
    """Reset with the joints exactly at the home keyframe (no initial noise)."""
    base = env.unwrapped
    noise, base.robot_init_qpos_noise = base.robot_init_qpos_noise, 0.0
    try:
        return env.reset(seed=seed)
    finally:
        base.robot_init_qpos_noise = noise
