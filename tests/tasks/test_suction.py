"""Suction lifts the heaviest allowed object rigidly, releases it, and survives state save/restore."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from maniskill_hybrid.expert import ScriptedExpert
from maniskill_hybrid.geometry import quat_conj, quat_rotate
from maniskill_hybrid.objects.catalog import MAX_OBJECT_MASS
from maniskill_hybrid.objects.pool import _set_mass
from maniskill_hybrid.robots.suction import face_distance

from .conftest import make

STILL = {"joint_vel": np.zeros(6, np.float32), "suction": 1}


def grasp_target(env, expert, max_steps=60):
    """Drive the expert until the suction holds the target."""
    base = env.unwrapped
    for _ in range(max_steps):
        env.step(expert.act())
        if bool(base.suction.held[0] == base.pool.chosen[0, 0]):
            return
    raise AssertionError("expert did not attach the target")


def object_in_tip_frame(base) -> torch.Tensor:
    tip = base.agent.tip_raw_pose()[0]
    obj = base.pool.raw_pose_of(base.pool.chosen[:, 0])[0]
    return quat_rotate(quat_conj(tip[None, 3:]), (obj[:3] - tip[:3])[None])[0]


@pytest.mark.parametrize("mode", ["drive", "kinematic"])
def test_lifts_heaviest_object_without_slip_then_releases(mode):
    env = make("HybridPick-v1", suction_mode=mode, num_distractors=0)
    base = env.unwrapped
    env.reset(seed=3)
    k = int(base.pool.chosen[0, 0])
    _set_mass(base.pool.actors[k]._bodies[0], MAX_OBJECT_MASS)
    expert = ScriptedExpert(env)
    grasp_target(env, expert)
    for _ in range(2):  # off the table: at the grasp step the tip still presses it down
        env.step(expert.act())
    start = object_in_tip_frame(base)
    z0 = float(base.pool.raw_pose_of(base.pool.chosen[:, 0])[0, 2])
    assert abs(float(base.pool.actors[k]._bodies[0].mass) - MAX_OBJECT_MASS) < 1e-6

    def hold_and_check(action):
        env.step(action)
        slip = torch.linalg.norm(object_in_tip_frame(base) - start)
        assert slip < 2e-3, f"{mode}: object slipped {1e3 * float(slip):.2f} mm"

    for _ in range(10):  # the expert lifts it toward Pick's goal
        hold_and_check(expert.act())
    assert float(base.pool.raw_pose_of(base.pool.chosen[:, 0])[0, 2]) > z0 + 0.05
    # Swing it: fast base and wrist rotations, back and forth.
    for a in ([0.8, 0, 0, 0, 0, 0], [-0.8, 0, 0, 0, 0.5, 1.0], [0.5, 0, 0, 1.0, -0.5, -1.0]):
        for _ in range(4):
            hold_and_check({"joint_vel": np.asarray(a, np.float32), "suction": 1})
    # Release: the object no longer follows the tip.
    env.step({"joint_vel": np.zeros(6, np.float32), "suction": 0})
    assert not bool(base.suction.attached[0]) and bool(base.suction.released[0])
    before = object_in_tip_frame(base)
    for _ in range(5):
        env.step({"joint_vel": np.asarray([0.8, 0, 0, 0, 0, 0], np.float32), "suction": 0})
    assert torch.linalg.norm(object_in_tip_frame(base) - before) > 0.02
    env.close()


def test_suction_needs_contact_and_a_facing_surface(env_cache):
    env = env_cache("HybridPick-v1")
    base = env.unwrapped
    env.reset(seed=0)
    env.step(STILL)  # suction on at the home pose, far above every object
    assert not bool(base.suction.attached[0])


def test_state_dict_restores_suction(env_cache):
    env = env_cache("HybridPick-v1")
    base = env.unwrapped
    env.reset(seed=2)
    grasp_target(env, ScriptedExpert(env))
    state = base.get_state_dict()
    assert int(state["suction"]["held"][0]) == int(base.pool.chosen[0, 0])
    env.step({"joint_vel": np.zeros(6, np.float32), "suction": 0})
    assert not bool(base.suction.attached[0])
    base.set_state_dict(state)
    assert bool(base.suction.attached[0])
    rel = object_in_tip_frame(base)
    # Lift (a sweep of the base joint would drag it, held 4 cm above the table, through the
    # distractors): unheld, it would stay on the table, centimetres from the cup.
    for _ in range(5):
        env.step({"joint_vel": np.asarray([0, 0.5, 0, 0, 0, 0], np.float32), "suction": 1})
    assert torch.linalg.norm(object_in_tip_frame(base) - rel) < 2e-3  # held again, rigidly


def test_flat_state_vector_round_trip(env_cache):
    env = env_cache("HybridPick-v1")
    base = env.unwrapped
    env.reset(seed=4)
    grasp_target(env, ScriptedExpert(env))
    state = base.get_state()
    obs_before = base.get_obs()
    for _ in range(3):
        env.step({"joint_vel": np.full(6, 0.5, np.float32), "suction": 0})
    assert not bool(base.suction.attached[0])
    base.set_state(state)
    assert bool(base.suction.attached[0])
    assert torch.allclose(base.get_obs(), obs_before, atol=1e-4)


def test_the_cup_face_is_a_disk_so_a_tilted_rim_can_touch():
    """Distances are measured to the cup's face (radius 16 mm around the tip), not its centre."""

    down = torch.tensor([[0.0, 0.0, -1.0]])
    gaps = torch.tensor([[[0.0, 0.0, -0.003], [0.010, 0.0, -0.003], [0.020, 0.0, -0.003]]])
    assert torch.allclose(
        face_distance(gaps, down, 0.016), torch.tensor([[0.003, 0.003, 0.005]]), atol=1e-6
    )
    assert torch.allclose(face_distance(gaps, down, 0.0), torch.linalg.norm(gaps, dim=-1))
    # Tilted 30 degrees, a flat surface 6 mm below the tip: the low rim is 2 mm above it.
    tilt = torch.tensor([[0.5, 0.0, -(3**0.5) / 2]])
    rim = torch.tensor([[[-0.016 * (3**0.5) / 2, 0.0, -0.006]]])  # below the low rim point
    assert float(face_distance(rim, tilt, 0.016)) < 0.005 < float(torch.linalg.norm(rim))
