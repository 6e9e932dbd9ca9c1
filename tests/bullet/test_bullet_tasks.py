"""The PyBullet twins: same arguments, same first state as SAPIEN, reproducible, suction works."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import maniskill_hybrid  # noqa: F401  (registers the tasks)
from maniskill_hybrid import ROBOTS, TASK_IDS
from maniskill_hybrid.expert import ScriptedExpert, run_episode

pytest.importorskip("pybullet")

BULLET = {task: f"pybullet/{task}" for task in TASK_IDS}


@pytest.fixture(scope="module")
def bullet_envs():
    cache: dict = {}

    def get(task: str, robot: str = "uf850", **kwargs) -> gym.Env:
        key = (task, robot, tuple(sorted(kwargs.items())))
        if key not in cache:
            cache[key] = gym.make(BULLET[task], robot_uids=robot, **kwargs)
        return cache[key]

    yield get
    for env in cache.values():
        env.close()


@pytest.mark.parametrize("robot", sorted(ROBOTS))
@pytest.mark.parametrize("task", TASK_IDS)
def test_every_task_and_arm_steps_and_resets_reproducibly(bullet_envs, task, robot):
    env = bullet_envs(task, robot)
    actions = [env.action_space.sample() for _ in range(4)]
    runs = []
    for _ in range(2):
        obs, _ = env.reset(seed=7)
        trace = [obs]
        for action in actions:
            obs, reward, terminated, truncated, info = env.step(action)
            trace.append(obs)
            assert np.isfinite(reward) and obs.shape == env.observation_space.shape
            if terminated or truncated:
                break
        runs.append(np.stack(trace))
    # Not bit for bit: a full-suite run once saw the 4th step of Put/UF850 differ by 1.1e-6
    # (float32 obs) between the two replays, which does not reproduce alone; its cause is
    # open. Another object, pose or goal differs by orders of magnitude more.
    assert runs[0].shape == runs[1].shape
    np.testing.assert_allclose(runs[0], runs[1], rtol=0, atol=1e-5)
    assert info["target_category"] < len(env.unwrapped.category_names)


@pytest.mark.parametrize(
    "task, robot",
    [(task, "uf850") for task in TASK_IDS] + [("HybridPick-v1", r) for r in sorted(ROBOTS)],
)
def test_first_state_matches_sapien(bullet_envs, task, robot):
    """One seed gives the same objects, poses, goal and arm start on both simulators, so the
    first observations agree (forward kinematics of the same URDF) and the infos share keys."""
    bullet = bullet_envs(task, robot)
    sapien = gym.make(task, robot_uids=robot, num_envs=1)
    try:
        for seed in (0, 11):
            obs_b, info_b = bullet.reset(seed=seed)
            obs_s, info_s = sapien.reset(seed=seed)
            np.testing.assert_allclose(obs_b, obs_s[0].numpy(), atol=1e-4)
            assert set(info_b) == set(info_s) - {"reconfigure"}  # ManiSkill's own flag
            assert bullet.unwrapped.target_categories() == sapien.unwrapped.target_categories()
        action = {"joint_vel": np.full(bullet.unwrapped.agent.dof, 0.2, np.float32), "suction": 0}
        _, _, _, _, info_b = bullet.step(action)
        _, _, _, _, info_s = sapien.step(action)
        assert set(info_b) == set(info_s)
    finally:
        sapien.close()


def test_a_small_pool_holds_the_same_objects_as_sapiens(bullet_envs):
    """pool_size deals from ManiSkill's build seed on both: one seed, the same objects, in every
    instance; numpy and one-element-list seeds are taken as SAPIEN's one env takes them."""
    bullet = bullet_envs("HybridPick-v1", pool_size=8)
    other = gym.make(BULLET["HybridPick-v1"], robot_uids="uf850", pool_size=8)
    sapien = gym.make("HybridPick-v1", robot_uids="uf850", num_envs=1, pool_size=8)
    try:
        expected = sapien.unwrapped.pool.spec_index
        np.testing.assert_array_equal(bullet.unwrapped.pool.spec_index, expected)
        np.testing.assert_array_equal(other.unwrapped.pool.spec_index, expected)
        obs_s, _ = sapien.reset(seed=5)
        for seed in (5, np.int64(5), [5]):
            obs_b, _ = bullet.reset(seed=seed)
            np.testing.assert_allclose(obs_b, obs_s[0].numpy(), atol=1e-4)
        with pytest.raises(ValueError, match="one env takes one seed"):
            bullet.reset(seed=[5, 6])
    finally:
        other.close()
        sapien.close()


def test_the_srdf_exempt_link_pairs_do_not_collide(bullet_envs):
    """KUKA's SRDF exempts links 5 and 7, which SAPIEN's loader reads: near joint 6's limit they
    overlap by millimetres, which must not be a self-collision on PyBullet either."""
    from maniskill_hybrid.bullet.client import pb

    env = bullet_envs("HybridReach-v1", "kuka")
    base = env.unwrapped
    env.reset(seed=0)
    q = np.array(base.arm_class.home_qpos, np.float64)
    q[5] = 2.0
    base.agent.reset(q)
    pb.performCollisionDetection(physicsClientId=base.client)
    flags = base.contacts.read(base.suction.held, base.pool.chosen[:, 0])
    assert not bool(flags.self_collision[0])


@pytest.mark.parametrize("task", TASK_IDS)
def test_the_scripted_expert_solves_every_task(bullet_envs, task):
    env = bullet_envs(task)
    result = run_episode(env, ScriptedExpert(env), seed=3)
    assert result["success"], result


def test_suction_attaches_and_releases(bullet_envs):
    env = bullet_envs("HybridPick-v1")
    env.reset(seed=1)
    expert = ScriptedExpert(env)
    for _ in range(100):
        _, _, terminated, _, info = env.step(expert.act())
        if info["is_grasped"]:
            break
    assert info["is_grasped"] and not terminated
    base = env.unwrapped
    lifted = None
    for _ in range(6):  # held: the target rises with the tip
        _, _, _, _, info = env.step(expert.act())
        lifted = float(base.pool.raw_pose_of(base.pool.chosen[:, 0])[0, 2])
    assert info["is_grasped"] and lifted > float(base.initial_obj_pos[0, 2]) + 0.01
    dof = base.agent.dof
    _, _, _, _, info = env.step({"joint_vel": np.zeros(dof, np.float32), "suction": 0})
    assert not info["is_grasped"]
    # The let-go's step reports the opt-in drop and throw terms, as on SAPIEN; then nothing.
    assert float(info["reward_drop"]) > 0.05  # let go over a centimetre up
    assert 0.0 <= float(info["reward_throw"]) <= 1.0
    for _ in range(10):
        _, _, _, _, info = env.step({"joint_vel": np.zeros(dof, np.float32), "suction": 0})
        assert float(info["reward_drop"]) == 0.0 and float(info["reward_throw"]) == 0.0
    dropped = float(base.pool.raw_pose_of(base.pool.chosen[:, 0])[0, 2])
    assert dropped < lifted - 0.01  # let go, it falls
    assert bool(base.suction.released[0])


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"robot_uids": "ur10"}, "Unknown robot 'ur10'"),
        ({"object_split": "test"}, "Unknown object_split 'test'"),
        ({"reward_form": "steps"}, "Unknown reward_form 'steps'"),
        ({"num_distractors": 9}, "num_distractors must be an int in"),
        ({"obs_mode": "rgb"}, "Unknown obs_mode 'rgb'; allowed: \\('state',\\)"),
        ({"suction_mode": "drive"}, "Unknown suction_mode 'drive'; allowed: \\('constraint',\\)"),
    ],
)
def test_bad_arguments_are_refused_as_on_sapien(kwargs, message):
    with pytest.raises(ValueError, match=message):
        gym.make(BULLET["HybridPick-v1"], **kwargs)


def test_renders_headless():
    env = gym.make(BULLET["HybridPut-v1"], render_mode="rgb_array")
    try:
        env.reset(seed=0)
        frame = env.render()
        assert frame.shape == (512, 512, 3) and frame.dtype == np.uint8
        assert frame.std() > 5  # a scene, not a blank image
    finally:
        env.close()


def test_heaviest_object_does_not_slip_when_swung(bullet_envs):
    """The constraint holds a 0.6 kg object within a few millimetres under full-speed joint
    motion (SAPIEN's drive: a fraction of a millimetre; benchmarks/parity.py --sections slip)."""
    from maniskill_hybrid.geometry import quat_conj, quat_rotate
    from maniskill_hybrid.objects.catalog import MAX_OBJECT_MASS

    env = bullet_envs("HybridPick-v1")
    base = env.unwrapped
    env.reset(seed=0)
    k = int(base.pool.chosen[0, 0])
    base.pool._apply_physics(0, k, float(base.pool.friction[0, k]), MAX_OBJECT_MASS)

    def in_tip_frame():
        tip, obj = base._tip_pose()[0], base.pool.raw_pose_of(base.pool.chosen[:, 0])[0]
        return quat_rotate(quat_conj(tip[None, 3:]), (obj[:3] - tip[:3])[None])[0].numpy()

    expert = ScriptedExpert(env)
    for _ in range(100):
        _, _, _, _, info = env.step(expert.act())
        if info["is_grasped"]:
            break
    start = in_tip_frame()
    for action in ([0.8, 0, 0, 0, 0, 0], [-0.8, 0, 0, 0, 0.5, 1.0], [0.5, 0, 0, 1.0, -0.5, -1.0]):
        for _ in range(4):
            _, _, _, _, info = env.step({"joint_vel": np.asarray(action, np.float32), "suction": 1})
            assert info["is_grasped"]
            assert np.linalg.norm(in_tip_frame() - start) < 5e-3


def test_flat_box_actions(bullet_envs):
    """action_space_format="box" advertises Box(-1, 1, (dof + 1,)); both forms step alike."""
    env = bullet_envs("HybridPick-v1", action_space_format="box")
    assert env.action_space.shape == (env.unwrapped.agent.dof + 1,)
    env.reset(seed=4)
    flat = np.full(env.action_space.shape, 0.3, np.float32)
    flat[-1] = 1.0  # suction on (a flat value > 0.5; the observation keeps the raw value)
    obs_box = env.step(flat)[0]
    dict_env = bullet_envs("HybridPick-v1")
    dict_env.reset(seed=4)
    action = {"joint_vel": flat[:-1], "suction": 1}
    np.testing.assert_allclose(dict_env.step(action)[0], obs_box, atol=1e-6)


def test_both_backends_take_the_task_arguments_of_core_with_its_defaults():
    """The task arguments are spelled out in three signatures (SAPIEN's and PyBullet's
    constructors, for discoverability, and `TaskCore._configure`, which checks them): they must
    not drift apart, or one backend would silently train another task."""
    import inspect

    from maniskill_hybrid.bullet.env import BulletTaskEnv
    from maniskill_hybrid.tasks.base import HybridTaskEnv
    from maniskill_hybrid.tasks.core import TaskCore

    def task_parameters(function, skip) -> dict:
        return {
            name: p.default
            for name, p in inspect.signature(function).parameters.items()
            if name not in skip and p.kind in (p.POSITIONAL_OR_KEYWORD, p.KEYWORD_ONLY)
        }

    core = task_parameters(TaskCore._configure, {"self", "suction_modes"})
    sapien = task_parameters(HybridTaskEnv.__init__, {"self"})
    bullet_only = {"self", "obs_mode", "reward_mode", "render_mode"}
    bullet = task_parameters(BulletTaskEnv.__init__, bullet_only)
    assert sapien == core
    assert bullet == core
