"""A reset starts a clean episode: nothing of the episode before leaks into it.

After a contact failure PhysX's contact list still describes the crashed scene until the next
physics step; reading it at reset used to report ``fail=True``, zero the approach potential and
pay a spurious first reward. Seeded resets must not depend on what came before.
"""

from __future__ import annotations

import numpy as np
import pytest
import torch

from .conftest import make
from .test_termination import set_qpos

TASKS = ("HybridReach-v1", "HybridPick-v1", "HybridMove-v1", "HybridPut-v1")


def crash(env) -> dict:
    """Fold the UF850's wrist back onto its forearm until the episode ends in self-collision."""
    set_qpos(env, [0.0, -0.387, -0.78, 0.0, 1.7, 0.0])
    joint_vel = np.array([0, 0, 0, 0, 0.3, 0], np.float32)
    for _ in range(100):
        _, _, terminated, _, info = env.step({"joint_vel": joint_vel, "suction": 0})
        if bool(terminated[0]):
            return info
    raise AssertionError("the arm never reached the table")


@pytest.mark.parametrize("env_id", TASKS)
def test_reset_after_contact_failure_matches_fresh_env(env_id, env_cache):
    fresh = env_cache(env_id, num_distractors=1)
    fresh.reset(seed=5)
    zero = {"joint_vel": np.zeros(fresh.unwrapped.agent.dof, np.float32), "suction": 0}
    obs_ref, reward_ref, *_, info_ref = fresh.step(zero)

    env = make(env_id, num_distractors=1)
    env.reset(seed=3)
    info = crash(env)
    assert bool(info["arm_table_contact"][0] | info["self_collision"][0]), "not a contact failure"
    _, reset_info = env.reset(seed=5)
    assert not bool(reset_info["fail"][0]), "the failure of the last episode leaked into the reset"
    obs, reward, *_, info = env.step(zero)
    env.close()
    assert not bool(info["fail"][0])
    np.testing.assert_allclose(float(reward[0]), float(reward_ref[0]), atol=1e-4)
    np.testing.assert_allclose(obs.numpy(), obs_ref.numpy(), atol=1e-4)


@pytest.mark.parametrize("env_id", ("HybridReach-v1", "HybridPut-v1"))
def test_get_obs_after_step_is_the_step_observation(env_id, env_cache):
    env = env_cache(env_id)
    obs, _ = env.reset(seed=2)
    base = env.unwrapped
    torch.testing.assert_close(base.get_obs(), obs)
    rng = np.random.default_rng(0)
    for _ in range(3):
        action = {
            "joint_vel": rng.uniform(-0.3, 0.3, base.agent.dof).astype(np.float32),
            "suction": 1,
        }
        obs, *_ = env.step(action)
        torch.testing.assert_close(base.get_obs(), obs)
