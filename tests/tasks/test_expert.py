"""The scripted expert solves every task on a few seeds (the full 50-seed table is a benchmark)."""

from __future__ import annotations

import pytest

from maniskill_hybrid.expert import ScriptedExpert, run_episode
from maniskill_hybrid.tasks import TASK_IDS


@pytest.mark.parametrize("env_id", TASK_IDS)
def test_expert_succeeds(env_cache, env_id):
    env = env_cache(env_id)
    expert = ScriptedExpert(env)
    results = [run_episode(env, expert, seed=seed) for seed in (11, 12, 13)]
    assert all(r["success"] for r in results), results


def test_expert_rejects_other_envs():
    import gymnasium as gym

    with pytest.raises(ValueError, match="maniskill_hybrid task"):
        ScriptedExpert(gym.make("CartPole-v1"))
