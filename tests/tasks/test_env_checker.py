"""gymnasium's own checker passes on every task in its CPUGymWrapper form (what users run
before training). Render and close checks re-create the env from ``env.spec``, which ManiSkill's
TimeLimitWrapper cannot do for any ManiSkill env; rendering is covered by test_recording.py."""

from __future__ import annotations

import gymnasium as gym
import pytest
from gymnasium.utils.env_checker import check_env
from mani_skill.utils.wrappers.gymnasium import CPUGymWrapper

from .conftest import CPU

TASKS = ("HybridReach-v1", "HybridPick-v1", "HybridMove-v1", "HybridPut-v1")


@pytest.mark.parametrize("action_space_format", ["dict", "box"])
@pytest.mark.parametrize("env_id", TASKS)
def test_gymnasium_env_checker_passes(env_id: str, action_space_format: str) -> None:
    env = CPUGymWrapper(
        gym.make(env_id, num_envs=1, action_space_format=action_space_format, **CPU)
    )
    try:
        check_env(env, skip_render_check=True, skip_close_check=True)
    finally:
        env.close()
