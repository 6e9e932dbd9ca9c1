"""The optional PyBullet backend: the four tasks on the paper's simulator.

``import maniskill_hybrid`` registers ``pybullet/HybridReach-v1``, ``pybullet/HybridPick-v1``,
``pybullet/HybridMove-v1`` and ``pybullet/HybridPut-v1`` with gymnasium; making one needs the
``bullet`` extra (``pip install 'maniskill-hybrid[bullet]'``). They are plain gymnasium envs
with the SAPIEN tasks' arguments, observation, action spaces, rewards and ``info`` keys.
"""

from __future__ import annotations

import gymnasium as gym

BULLET_TASK_IDS = (
    "pybullet/HybridReach-v1",
    "pybullet/HybridPick-v1",
    "pybullet/HybridMove-v1",
    "pybullet/HybridPut-v1",
)


def register() -> None:
    """Register the PyBullet tasks (entry points are strings: pybullet loads on first make)."""
    for env_id in BULLET_TASK_IDS:
        if env_id in gym.registry:
            continue
        task = env_id.split("/")[1].removeprefix("Hybrid").split("-")[0]
        gym.register(
            id=env_id,
            entry_point=f"maniskill_hybrid.bullet.env:Bullet{task}Env",
            max_episode_steps=100,
        )
