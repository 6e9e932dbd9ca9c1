"""Every task is registered and makes a working env with the hybrid action space."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from gymnasium import spaces

from maniskill_hybrid.tasks import TASK_IDS

from .conftest import make


@pytest.mark.parametrize("env_id", TASK_IDS)
def test_make_reset_step(env_cache, env_id):
    env = env_cache(env_id)
    obs, info = env.reset(seed=0)
    assert isinstance(env.action_space, spaces.Dict)
    assert set(env.action_space.spaces) == {"joint_vel", "suction"}
    assert env.action_space["joint_vel"].shape == (6,)
    assert env.action_space["suction"].n == 2
    assert obs.shape == (1, env.unwrapped.single_observation_space.shape[0])
    for _ in range(3):
        obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
    assert torch.isfinite(obs).all() and torch.isfinite(reward).all()
    for key in ("success", "fail", "fail_reason", "reward_approach", "reward_collision"):
        assert key in info


def test_max_episode_steps_is_100(env_cache):
    env = env_cache("HybridReach-v1")
    assert env._max_episode_steps == 100 == env.unwrapped.time_limit


def test_flat_box_form(env_cache):
    env = env_cache("HybridPick-v1", action_space_format="box")
    assert env.action_space == spaces.Box(-1, 1, (7,), np.float32)
    env.reset(seed=0)
    env.step(np.zeros(7, np.float32))
    env.step({"joint_vel": np.zeros(6, np.float32), "suction": 1})  # both forms are accepted


def test_state_dict_obs_names_the_parts():
    env = make("HybridPut-v1", obs_mode="state_dict")
    obs, _ = env.reset(seed=0)
    agent, extra = obs["agent"], obs["extra"]
    assert agent["qpos_history"].shape == (1, 18)  # j_{t-2:t}
    for key in (
        "tip_to_object",
        "object_to_goal",
        "tip_to_goal",
        "suction",
        "previous_actions",
        "goal_pos",
    ):
        assert key in extra
    assert extra["suction"].shape == (1, 3)  # active, released, command
    assert extra["previous_actions"].shape == (1, 21)  # a_{t-2:t}, 7 each
    env.close()


def test_observation_history_shifts(env_cache):
    env = env_cache("HybridReach-v1", obs_mode="state_dict")
    obs, _ = env.reset(seed=1)
    a1 = {"joint_vel": np.full(6, 0.5, np.float32), "suction": 1}
    a2 = {"joint_vel": np.full(6, -0.25, np.float32), "suction": 0}
    env.step(a1)
    obs, *_ = env.step(a2)
    prev = obs["extra"]["previous_actions"][0].reshape(3, 7)
    assert torch.allclose(prev[1], torch.tensor([0.5] * 6 + [1.0]))
    assert torch.allclose(prev[2], torch.tensor([-0.25] * 6 + [0.0]))
    hist = obs["agent"]["qpos_history"][0].reshape(3, 6)
    q_now = env.unwrapped.agent.robot.get_qpos()[0]
    assert torch.allclose(hist[2], q_now)
    assert not torch.allclose(hist[0], hist[2])  # the arm moved


@pytest.mark.parametrize("env_id", TASK_IDS)
def test_seeded_reset_is_reproducible(env_cache, env_id):
    env = env_cache(env_id)
    rng = np.random.default_rng(0)
    actions = [
        {"joint_vel": rng.uniform(-1, 1, 6).astype(np.float32), "suction": int(rng.integers(2))}
        for _ in range(5)
    ]

    def rollout(seed):
        obs, _ = env.reset(seed=seed)
        out = [obs.clone()]
        for a in actions:
            out.append(env.step(a)[0].clone())
        return torch.stack(out)

    first, again, other = rollout(7), rollout(7), rollout(8)
    assert torch.allclose(first, again, atol=1e-5)
    assert not torch.allclose(first[0], other[0])


def test_resets_randomize_objects_mass_friction_goal(env_cache):
    env = env_cache("HybridMove-v1")
    base = env.unwrapped
    seen_goal, seen_target, seen_mass, seen_friction = set(), set(), set(), set()
    for seed in range(6):
        env.reset(seed=seed)
        k = int(base.pool.chosen[0, 0])
        seen_goal.add(tuple(np.round(base.goal_pos[0].numpy(), 4)))
        seen_target.add(k)
        seen_mass.add(round(float(base.pool.mass[0, k]), 5))
        seen_friction.add(round(float(base.pool.friction[0, k]), 5))
        body = base.pool.actors[k]._bodies[0]
        assert abs(body.mass - float(base.pool.mass[0, k])) < 1e-5
        shape_friction = body.get_collision_shapes()[0].physical_material.static_friction
        assert abs(shape_friction - float(base.pool.friction[0, k])) < 1e-5
    assert len(seen_goal) == 6 and len(seen_mass) == 6 and len(seen_friction) == 6
    assert len(seen_target) > 1


def test_objects_do_not_overlap_and_rest_on_table(env_cache):
    env = env_cache("HybridPick-v1", num_distractors=4)
    base = env.unwrapped
    for seed in range(5):
        env.reset(seed=seed)
        chosen = base.pool.chosen[0]
        pos = torch.stack([base.pool.raw_pose_of(k[None])[0, :3] for k in chosen])
        radius = base.pool.footprint_radius[0, chosen]
        for i in range(len(chosen)):
            for j in range(i + 1, len(chosen)):
                assert torch.linalg.norm(pos[i, :2] - pos[j, :2]) > radius[i] + radius[j]
        for _ in range(10):
            env.step({"joint_vel": np.zeros(6, np.float32), "suction": 0})
        settled = torch.stack([base.pool.raw_pose_of(k[None])[0, :3] for k in chosen])
        assert torch.allclose(settled, pos, atol=3e-3)  # stable: nothing falls or slides


def test_gym_make_default_robot_is_uf850():
    env = make("HybridReach-v1")
    assert env.unwrapped.agent.uid == "uf850_suction"
    env.close()
    with pytest.raises(ValueError, match="r2d2"):
        make("HybridReach-v1", robot_uids="r2d2")
