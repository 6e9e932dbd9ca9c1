"""The UF850 description, its joint-velocity controller, and the GPU suction path."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from maniskill_hybrid.robots import ROBOTS, resolve_robot
from maniskill_hybrid.tools.build_uf850_urdf import URDF_PATH, build_urdf

ZERO = {"joint_vel": np.zeros(6, np.float32), "suction": 0}


def test_committed_urdf_matches_generator():
    assert URDF_PATH.read_text() == build_urdf(), (
        "run python -m maniskill_hybrid.tools.build_uf850_urdf"
    )


def test_resolve_robot():
    assert resolve_robot("uf850") == "uf850_suction" == resolve_robot("uf850_suction")
    assert set(ROBOTS) >= {"uf850"}


def test_home_pose_tip_over_table_pointing_down(env_cache):
    env = env_cache("HybridReach-v1", robot_init_qpos_noise=0.0)
    env.reset(seed=0)
    base = env.unwrapped
    for _ in range(20):
        env.step(ZERO)
    q = base.agent.robot.get_qpos()[0].numpy()
    assert np.abs(q - base.agent.home_qpos).max() < 1e-3  # holds its pose
    tip = base.agent.tip_raw_pose()[0, :3].numpy()
    assert np.allclose(
        tip, [-0.615 + 0.45, 0.0, 0.24], atol=5e-3
    )  # home: flange (0.45, 0, 0.30) from the base
    assert float(base.agent.tip_axis()[0, 2]) < -0.999


def test_no_self_contact_along_expert_paths(env_cache):
    from maniskill_hybrid.expert import ScriptedExpert

    env = env_cache("HybridPut-v1")
    expert = ScriptedExpert(env)
    for seed in range(3):
        env.reset(seed=seed)
        expert.reset()
        for _ in range(100):
            _, _, terminated, truncated, info = env.step(expert.act())
            assert not bool(info["self_collision"][0])
            if bool(terminated[0] or truncated[0]):
                break


def test_velocity_command_integrates_into_target(env_cache):
    env = env_cache("HybridReach-v1", robot_init_qpos_noise=0.0)
    env.reset(seed=0)
    base = env.unwrapped
    start = base.agent.controller._target_qpos.clone()
    command = np.array([0.5, -0.25, 0.2, 1.0, -1.0, 0.3], np.float32)
    for _ in range(4):
        env.step({"joint_vel": command, "suction": 0})
    dt = 1.0 / base.control_freq
    expected = start + 4 * torch.as_tensor(command) * torch.as_tensor(base.agent.speed_limits) * dt
    assert torch.allclose(base.agent.controller._target_qpos, expected, atol=1e-5)


@pytest.mark.gpu
@pytest.mark.skipif(not torch.cuda.is_available(), reason="needs CUDA")
def test_gpu_kinematic_suction_many_envs():
    import gymnasium as gym

    env = gym.make("HybridPick-v1", num_envs=16, obs_mode="state", sim_backend="physx_cuda")
    obs, _ = env.reset(seed=0)
    base = env.unwrapped
    assert base.suction.mode == "kinematic" and obs.shape[0] == 16
    for _ in range(10):
        action = {
            "joint_vel": torch.zeros(16, 6, device=base.device),
            "suction": torch.ones(16, dtype=torch.long, device=base.device),
        }
        obs, reward, terminated, truncated, info = env.step(action)
    assert torch.isfinite(obs).all() and reward.shape == (16,)
    state = base.get_state_dict()
    base.set_state_dict(state)
    env.close()
