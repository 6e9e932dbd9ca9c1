"""Each termination condition of the paper can be triggered, and is reported in info."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from maniskill_hybrid.expert import ScriptedExpert
from maniskill_hybrid.robots.controller import TARGET_LIMIT_MARGIN
from maniskill_hybrid.tasks import FAIL_REASONS

ZERO = {"joint_vel": np.zeros(6, np.float32), "suction": 0}


def step_until(env, action, key, max_steps=60):
    for _ in range(max_steps):
        _, _, terminated, _, info = env.step(action)
        if bool(info[key][0]):
            return terminated, info
    raise AssertionError(f"{key} never triggered")


def set_qpos(env, qpos):
    base = env.unwrapped
    q = torch.as_tensor(qpos, dtype=torch.float32)[None]
    base.agent.robot.set_qpos(q)
    base.agent.controller._target_qpos = q.clone()
    base.agent.controller.set_drive_targets(q)


def test_arm_on_table_fails(env_cache):
    env = env_cache("HybridReach-v1", num_distractors=0)
    env.reset(seed=0)
    # Joint 2 negative tips the arm forward, down onto the table.
    terminated, info = step_until(
        env,
        {"joint_vel": np.array([0, -1, 0, 0, 0, 0], np.float32), "suction": 0},
        "arm_table_contact",
    )
    assert bool(terminated[0]) and bool(info["fail"][0])
    assert FAIL_REASONS[int(info["fail_reason"][0])] == "arm_table_contact"
    assert float(info["reward_collision"][0]) == 1.0


def test_self_collision_fails(env_cache):
    env = env_cache("HybridReach-v1", num_distractors=0)
    env.reset(seed=0)
    # Fold the wrist back onto the forearm: the flange meets link 4 near q5 = 2.0 rad, before
    # the joint's limit (2.16 rad).
    set_qpos(env, [0.0, -0.387, -0.78, 0.0, 1.7, 0.0])
    terminated, info = step_until(
        env,
        {"joint_vel": np.array([0, 0, 0, 0, 0.3, 0], np.float32), "suction": 0},
        "self_collision",
    )
    assert bool(terminated[0])
    assert FAIL_REASONS[int(info["fail_reason"][0])] == "self_collision"
    assert float(info["reward_collision"][0]) == 1.0


def test_contacts_left_out_of_terminate_on_are_only_penalised(env_cache):
    env = env_cache(
        "HybridReach-v1", num_distractors=0, terminate_on=("joint_limit", "object_out_of_workspace")
    )
    env.reset(seed=0)
    set_qpos(env, [0.0, -0.387, -0.78, 0.0, 1.7, 0.0])  # as in the self-collision test
    fold = {"joint_vel": np.array([0, 0, 0, 0, 0.3, 0], np.float32), "suction": 0}
    terminated, info = step_until(env, fold, "self_collision")
    assert not bool(terminated[0]) and not bool(info["fail"][0])
    assert int(info["fail_reason"][0]) == 0
    assert float(info["reward_collision"][0]) == 1.0
    # The episode goes on, paying the collision penalty while the contact lasts.
    _, _, terminated, _, info = env.step(ZERO)
    assert not bool(terminated[0])


def test_contacts_left_out_of_collision_contacts_cost_nothing(env_cache):
    env = env_cache(
        "HybridReach-v1",
        num_distractors=0,
        terminate_on=("joint_limit", "object_out_of_workspace"),
        collision_contacts=("arm_table", "cup_table", "arm_object"),
    )
    env.reset(seed=0)
    set_qpos(env, [0.0, -0.387, -0.78, 0.0, 1.7, 0.0])  # as in the self-collision test
    fold = {"joint_vel": np.array([0, 0, 0, 0, 0.3, 0], np.float32), "suction": 0}
    _, info = step_until(env, fold, "self_collision")
    assert float(info["reward_collision"][0]) == 0.0  # reported in info, not charged


def test_bad_collision_contacts_are_refused_with_the_allowed_names():
    from .conftest import make

    with pytest.raises(ValueError, match="collision_contacts") as err:
        make("HybridReach-v1", collision_contacts=["cup"])
    assert "cup_table" in str(err.value) and "arm_object" in str(err.value)


@pytest.mark.parametrize(
    "value",
    [["self"], "self_collision", [1], 5],
    ids=["unknown", "bare-string", "not-a-name", "not-a-list"],
)
def test_bad_terminate_on_is_refused_with_the_allowed_names(value):
    from .conftest import make

    with pytest.raises(ValueError, match="terminate_on") as err:
        make("HybridReach-v1", terminate_on=value)
    if value == ["self"]:
        assert "self_collision" in str(err.value) and "arm_table_contact" in str(err.value)


def test_saturated_command_stops_inside_the_joint_range(env_cache):
    env = env_cache("HybridReach-v1", num_distractors=0)
    env.reset(seed=0)
    # Joint 1 turns +-2 pi: start near its upper limit and keep turning.
    home = env.unwrapped.agent.home_qpos.copy()
    home[0] = 6.0
    set_qpos(env, home)
    action = {"joint_vel": np.array([1, 0, 0, 0, 0, 0], np.float32), "suction": 0}
    for _ in range(20):
        _, _, terminated, _, info = env.step(action)
        assert not bool(info["joint_limit"][0]) and not bool(terminated[0])
    target = float(env.unwrapped.agent.controller._target_qpos[0, 0])
    qpos = float(env.unwrapped.agent.robot.get_qpos()[0, 0])
    assert target == pytest.approx(2 * np.pi - TARGET_LIMIT_MARGIN, abs=1e-5)
    assert (
        2 * np.pi - TARGET_LIMIT_MARGIN - 0.01 < qpos < 2 * np.pi - env.unwrapped.joint_limit_margin
    )


def test_joint_beyond_its_range_fails(env_cache):
    env = env_cache("HybridReach-v1", num_distractors=0)
    env.reset(seed=0)
    # Pushed past the allowable range (as a contact could): the paper's termination remains.
    home = env.unwrapped.agent.home_qpos.copy()
    home[0] = 2 * np.pi - env.unwrapped.joint_limit_margin / 4
    set_qpos(env, home)
    info = env.unwrapped.evaluate()  # (a step's PD drive would pull it back in at once)
    assert bool(info["fail"][0]) and bool(info["joint_limit"][0])
    assert FAIL_REASONS[int(info["fail_reason"][0])] == "joint_limit"


def test_object_leaving_workspace_fails(env_cache):
    env = env_cache("HybridPick-v1")
    base = env.unwrapped
    env.reset(seed=0)
    target = base.pool.actors[int(base.pool.chosen[0, 0])]
    target.set_pose(_moved(target.pose, [0.0, 0.9, 0.0]))
    _, _, terminated, _, info = env.step(ZERO)
    assert bool(info["object_out_of_workspace"][0]) and bool(terminated[0])
    assert FAIL_REASONS[int(info["fail_reason"][0])] == "object_out_of_workspace"


def _moved(pose, offset):
    from mani_skill.utils.structs.pose import Pose

    return Pose.create_from_pq(pose.p + torch.tensor(offset), pose.q)


def test_success_terminates(env_cache):
    env = env_cache("HybridReach-v1")
    env.reset(seed=5)
    expert = ScriptedExpert(env)
    for _ in range(100):
        _, reward, terminated, truncated, info = env.step(expert.act())
        if bool(terminated[0]) or bool(truncated[0]):
            break
    assert bool(info["success"][0]) and bool(terminated[0]) and not bool(info["fail"][0])


def test_time_limit_truncates_with_timeout_penalty(env_cache):
    env = env_cache("HybridReach-v1", num_distractors=0)
    env.reset(seed=0)
    for step in range(100):
        _, _, terminated, truncated, info = env.step(ZERO)
        assert not bool(terminated[0])
        if step < 99:
            assert float(info["reward_timeout"][0]) == 0.0 and not bool(truncated[0])
    assert bool(truncated[0]) and float(info["reward_timeout"][0]) == 1.0


def test_explicit_time_limit_moves_the_timeout_penalty():
    from .conftest import make

    env = make("HybridReach-v1", num_distractors=0, max_episode_steps=5, time_limit=5)
    env.reset(seed=0)
    for step in range(5):
        _, _, _, truncated, info = env.step(ZERO)
        assert float(info["reward_timeout"][0]) == (1.0 if step == 4 else 0.0)
    assert bool(truncated[0])
    env.close()
