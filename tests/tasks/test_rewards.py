"""Reward terms have the signs the paper's design asks for, and sum to the dense reward."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from maniskill_hybrid import rewards
from maniskill_hybrid.expert import ScriptedExpert
from maniskill_hybrid.tasks.step_state import PREFIX as STATE

ZERO = {"joint_vel": np.zeros(6, np.float32), "suction": 0}
TERMS = rewards.STAGE_TERMS + rewards.PENALTY_TERMS


def test_dense_reward_is_the_weighted_sum_over_ten(env_cache):
    env = env_cache("HybridPick-v1")
    env.reset(seed=0)
    expert = ScriptedExpert(env)
    w = env.unwrapped.reward_weights
    for _ in range(20):
        _, reward, terminated, truncated, info = env.step(expert.act())
        expected = sum(getattr(w, k) * info[f"reward_{k}"] for k in rewards.STAGE_TERMS)
        expected = expected - sum(
            getattr(w, k) * info[f"reward_{k}"] for k in rewards.PENALTY_TERMS
        )
        expected = (expected + w.success * info["success"].float()) / 10.0
        assert torch.allclose(reward, expected, atol=1e-6)
        if bool(terminated[0] or truncated[0]):
            break


def test_stage_rewards_follow_progress(env_cache):
    env = env_cache("HybridPick-v1")
    env.reset(seed=1)
    phi_start = env.unwrapped._prev_potential[0].clone()
    expert = ScriptedExpert(env)
    approach, transport = [], []
    while True:
        _, _, terminated, truncated, info = env.step(expert.act())
        approach.append(float(info["reward_approach"][0]))
        transport.append(float(info["reward_transport"][0]))
        if bool(terminated[0] or truncated[0]):
            break
    assert bool(info["success"][0])
    assert sum(approach[:5]) > 0  # moving toward the target pays
    assert max(transport) > 0  # attaching and carrying toward the goal pays
    # Potential differences telescope: the episode collects phi(end) - phi(start) per stage.
    phi_end = env.unwrapped._prev_potential[0]
    assert abs(sum(approach) - float(phi_end[0] - phi_start[0])) < 1e-4
    assert abs(sum(transport) - float(phi_end[1] - phi_start[1])) < 1e-4
    assert float(phi_end[1]) > 0.75  # held, within 3 cm of the goal


def _expert_until_held(env, seed):
    env.reset(seed=seed)
    expert = ScriptedExpert(env)
    for _ in range(100):
        _, _, terminated, _, info = env.step(expert.act())
        if bool(info["is_grasped"][0]) or bool(terminated[0]):
            return expert, info
    raise AssertionError("the expert never attached")


def test_dropping_the_target_gives_back_the_holding_credit(env_cache):
    """Attaching pays 0.5 transport potential; letting go anywhere but a Put's goal region
    takes it back, so attach-and-drop earns nothing."""
    env = env_cache("HybridPick-v1")
    _, info = _expert_until_held(env, seed=1)
    assert bool(info["is_grasped"][0])
    _, _, _, _, info = env.step(ZERO)  # suction off: the target drops
    assert not bool(info["is_grasped"][0])
    assert float(info["reward_transport"][0]) == pytest.approx(-0.5, abs=0.05)


def _bottom_height(env, info) -> float:
    """The target's bottom above the table: its centre's height less its half extent along z."""
    target = int(info[STATE + "target"][0])
    half = env.unwrapped.pool.half_extents[0, target, 2]
    return float(info[STATE + "obj"][0, 2] - half)


def test_drop_charges_the_height_of_a_let_go_once(env_cache):
    """The opt-in ``drop`` term is 0 while the target is held, the bottom's height over 0.1 m
    on the step the suction lets go, and 0 again on the next step, whatever its weight."""
    env = env_cache("HybridPick-v1")
    expert, info = _expert_until_held(env, seed=1)
    for _ in range(6):  # the expert lifts what it took
        _, _, _, _, info = env.step(expert.act())
        assert bool(info["is_grasped"][0]) and float(info["reward_drop"][0]) == 0.0
    _, _, _, _, info = env.step(ZERO)
    assert not bool(info["is_grasped"][0])
    height = _bottom_height(env, info)
    assert height > 0.01
    expected = min(height / 0.1, 1.0)
    assert float(info["reward_drop"][0]) == pytest.approx(expected, abs=1e-5)
    _, _, _, _, info = env.step(ZERO)
    assert float(info["reward_drop"][0]) == 0.0  # charged on the let-go's step only


def test_throw_charges_the_horizontal_speed_of_a_let_go_once(env_cache):
    """The opt-in ``throw`` term is 0 while the target is held, its horizontal speed over
    0.5 m/s (clipped) on the step the suction lets go while the base turns, and 0 after."""
    env = env_cache("HybridPick-v1")
    expert, info = _expert_until_held(env, seed=1)
    for _ in range(6):
        _, _, _, _, info = env.step(expert.act())
    swing = {"joint_vel": np.zeros(6, np.float32), "suction": 1}
    swing["joint_vel"][0] = 1.0  # the base joint at full speed: the held target swings sideways
    for _ in range(3):
        _, _, _, _, info = env.step(swing)
        assert bool(info["is_grasped"][0]) and float(info["reward_throw"][0]) == 0.0
    _, _, _, _, info = env.step({**swing, "suction": 0})
    assert not bool(info["is_grasped"][0])
    velocity = np.asarray(info[STATE + "obj_vel"][0], np.float64)
    horizontal = float(np.linalg.norm(velocity[:2]))
    assert horizontal > 0.05  # it left the cup moving
    expected = min(horizontal / 0.5, 1.0)
    assert float(info["reward_throw"][0]) == pytest.approx(expected, abs=1e-4)
    _, _, _, _, info = env.step(ZERO)
    assert float(info["reward_throw"][0]) == 0.0


def test_throw_speed_is_horizontal_and_clipped():
    velocity = torch.tensor([[0.3, 0.4, -2.0], [0.0, 0.1, 0.0], [0.0, 0.0, 0.0]])
    assert rewards.throw_speed(velocity).tolist() == pytest.approx([1.0, 0.2, 0.0])


def test_put_keeps_the_credit_for_its_release_in_the_region(env_cache):
    env = env_cache("HybridPut-v1")
    expert, info = _expert_until_held(env, seed=1)
    released_at = None
    for t in range(100):
        _, _, terminated, truncated, info = env.step(expert.act())
        if released_at is None and bool(info["stage_released_in_region"][0]):
            released_at = t
            assert float(info["reward_transport"][0]) > -0.1  # no drop penalty here
            assert float(info["reward_drop"][0]) < 0.08  # the expert sets it down
            assert float(info["reward_throw"][0]) < 0.3  # at under 0.15 m/s sideways
        if bool(terminated[0] or truncated[0]):
            break
    assert released_at is not None and bool(info["success"][0])
    assert bool(info["stage_still_in_region"][0])  # the funnel's last stage, reached at success
    assert float(env.unwrapped._prev_potential[0, 1]) > 0.5


def _approach_then_crash(env) -> tuple[float, float, dict]:
    """Six expert steps toward the target, then the forearm into the table: returns the
    approach potential at the start, the approach rewards summed, and the failing step's info."""
    env.reset(seed=0)
    phi_start = float(env.unwrapped._prev_potential[0, 0])
    expert = ScriptedExpert(env)
    gained = 0.0
    for _ in range(6):
        _, _, _, _, info = env.step(expert.act())
        gained += float(info["reward_approach"][0])
    assert gained > 0
    for _ in range(100):
        _, _, terminated, _, info = env.step(
            {"joint_vel": np.array([0, -1, -1, 0, 0, 0], np.float32), "suction": 0}
        )
        gained += float(info["reward_approach"][0])
        if bool(terminated[0]):
            break
    assert bool(info["fail"][0])
    return phi_start, gained, info


def test_failure_gives_back_the_shaping(env_cache):
    phi_start, gained, _ = _approach_then_crash(env_cache("HybridReach-v1", num_distractors=0))
    assert abs(gained - (0.0 - phi_start)) < 1e-4  # the failure state's potential is zero


def test_a_failure_can_keep_the_shaping(env_cache):
    """failure_keeps_shaping=True: the crash step's potential is the state's own, not zero."""
    env = env_cache("HybridReach-v1", num_distractors=0, failure_keeps_shaping=True)
    phi_start, gained, info = _approach_then_crash(env)
    phi_end = float(rewards.closeness(info["state_tip_to_object_dist"][0]))
    assert phi_end > 0.01  # not the zero a failure has by default
    assert abs(gained - (phi_end - phi_start)) < 1e-4
    with pytest.raises(ValueError, match="failure_keeps_shaping must be True or False, got 1"):
        env_cache("HybridReach-v1", failure_keeps_shaping=1)


def test_moving_away_is_penalised_by_approach(env_cache):
    env = env_cache("HybridReach-v1", num_distractors=0)
    env.reset(seed=0)
    expert = ScriptedExpert(env)
    for _ in range(8):
        env.step(expert.act())
    _, _, _, _, info = env.step(
        {"joint_vel": np.array([0, 0.6, 0, 0, 0, 0], np.float32), "suction": 0}
    )
    assert float(info["reward_approach"][0]) < 0


def test_penalties_are_non_negative_and_zero_at_rest_pointing_down(env_cache):
    env = env_cache("HybridReach-v1", num_distractors=0)
    env.reset(seed=0)
    _, _, _, _, info = env.step(ZERO)
    for key in rewards.PENALTY_TERMS:
        assert float(info[f"reward_{key}"][0]) >= 0
    assert float(info["reward_inclination"][0]) < 0.01  # home pose: cup points down
    assert float(info["reward_jerk"][0]) == 0.0
    assert float(info["reward_collision"][0]) == 0.0
    _, _, _, _, info = env.step({"joint_vel": np.full(6, 0.8, np.float32), "suction": 0})
    assert float(info["reward_jerk"][0]) > 0  # a sudden change of command


def test_sparse_and_normalized_modes(env_cache):
    env = env_cache("HybridReach-v1", reward_mode="sparse")
    env.reset(seed=5)
    expert = ScriptedExpert(env)
    rewards_seen = []
    for _ in range(100):
        _, reward, terminated, _, info = env.step(expert.act())
        rewards_seen.append(float(reward[0]))
        if bool(terminated[0]):
            break
    assert rewards_seen[-1] == 1.0 and set(rewards_seen[:-1]) == {0.0}
    dense = env_cache("HybridReach-v1", reward_mode="normalized_dense")
    dense.reset(seed=5)
    expert = ScriptedExpert(dense)
    for _ in range(100):
        _, reward, terminated, _, _ = dense.step(expert.act())
        if bool(terminated[0]):
            break
    assert 0.9 < float(reward[0]) < 1.2  # a success step is ~1 in normalized_dense


def test_weights_are_configurable_and_checked():
    w = rewards.RewardWeights.from_any({"success": 20.0})
    assert w.success == 20.0 and w.scale == 10.0
    with pytest.raises(ValueError, match="bogus"):
        rewards.RewardWeights.from_any({"bogus": 1.0})


def test_level_form_pays_the_potentials_every_step(env_cache):
    """reward_form='level': approach and transport are the potentials themselves, and a success
    pays the best level (approach + transport = 1 each) for the whole time limit on top."""
    env = env_cache("HybridPick-v1", reward_form="level")
    env.reset(seed=1)
    base = env.unwrapped
    w = base.reward_weights
    assert (w.approach, w.transport) == (1.0, 2.0)  # the level form's own defaults
    expert = ScriptedExpert(env)
    held_levels = []
    for _ in range(100):
        _, reward, terminated, truncated, info = env.step(expert.act())
        phi = base._next_potential[0]
        assert float(info["reward_approach"][0]) == pytest.approx(float(phi[0]), abs=1e-6)
        assert float(info["reward_transport"][0]) == pytest.approx(float(phi[1]), abs=1e-6)
        if bool(info["is_grasped"][0]):
            held_levels.append(float(info["reward_transport"][0]))
        if bool(terminated[0] or truncated[0]):
            break
    assert bool(info["success"][0]) and min(held_levels) >= 0.5  # holding pays every step
    success_weight = w.success + base.time_limit * (w.approach + w.transport)
    assert rewards.success_reward(w, "level", base.time_limit) == success_weight / w.scale
    stage = sum(getattr(w, k) * float(info[f"reward_{k}"][0]) for k in rewards.STAGE_TERMS)
    penalty = sum(getattr(w, k) * float(info[f"reward_{k}"][0]) for k in rewards.PENALTY_TERMS)
    assert float(reward[0]) == pytest.approx((stage - penalty + success_weight) / w.scale, abs=1e-4)


def test_level_form_failure_pays_no_level(env_cache):
    env = env_cache("HybridReach-v1", num_distractors=0, reward_form="level")
    _, _, info = _approach_then_crash(env)
    assert float(info["reward_approach"][0]) == 0.0  # a failure state is worth nothing
    with pytest.raises(
        ValueError, match=r"Unknown reward_form 'steps'; allowed: \('progress', 'level'\)"
    ):
        env_cache("HybridReach-v1", reward_form="steps")


def test_arrival_velocity_caps_speed_near_the_goal():
    """Against numpy: speed toward the goal pays, and speed past a limit proportional to the
    distance (0.5 m/s at 0.15 m, 0 at the goal, no cap further out) costs twice what it pays."""
    rng = np.random.default_rng(0)
    velocity = rng.normal(0, 0.4, (64, 3))
    to_goal = rng.normal(size=(64, 3))
    to_goal /= np.linalg.norm(to_goal, axis=1, keepdims=True)
    distance = rng.uniform(0, 0.5, 64)
    limit = 0.5 * distance / 0.15
    excess = np.maximum(np.linalg.norm(velocity, axis=1) - limit, 0)
    expected = np.clip(((velocity * to_goal).sum(1) - 2 * excess) / 0.5, -1, 1)
    got = rewards.arrival_velocity(
        *(torch.tensor(x, dtype=torch.float32) for x in (velocity, to_goal, distance))
    )
    np.testing.assert_allclose(got.numpy(), expected, atol=1e-5)
    toward = torch.tensor([[0.0, 0.0, -1.0]])
    fast_down = torch.tensor([[0.0, 0.0, -0.5]])
    assert float(rewards.arrival_velocity(fast_down, toward, torch.tensor([0.3]))) == 1.0
    assert float(rewards.arrival_velocity(fast_down, toward, torch.tensor([0.0]))) == -1.0
    sideways = torch.tensor([[1.0, 0.0, 0.0]])  # fast, but far away: not charged
    assert float(rewards.arrival_velocity(sideways, toward, torch.tensor([0.6]))) == 0.0
    assert float(rewards.arrival_velocity(sideways, toward, torch.tensor([0.1]))) == -1.0
    still = torch.zeros(1, 3)
    assert float(rewards.arrival_velocity(still, toward, torch.tensor([0.0]))) == 0.0
    assert float(rewards.toward_goal_velocity(fast_down, toward)) == 1.0  # paid at any distance


def test_settle_velocity_pays_the_carry_and_charges_the_arrival():
    """Against numpy: beyond 0.1 m the speed along the goal direction over 0.5 m/s pays (as
    toward_goal); within it any speed costs, in full from 0.25 m/s on."""
    rng = np.random.default_rng(1)
    velocity = rng.normal(0, 0.3, (64, 2))
    to_goal = rng.normal(size=(64, 2))
    to_goal /= np.linalg.norm(to_goal, axis=1, keepdims=True)
    distance = rng.uniform(0, 0.3, 64)
    along = np.clip((velocity * to_goal).sum(1) / 0.5, -1, 1)
    settle = -np.minimum(np.linalg.norm(velocity, axis=1) / 0.25, 1)
    expected = np.where(distance < 0.1, settle, along)
    got = rewards.settle_velocity(
        *(torch.tensor(x, dtype=torch.float32) for x in (velocity, to_goal, distance))
    )
    np.testing.assert_allclose(got.numpy(), expected, atol=1e-5)
    toward = torch.tensor([[1.0, 0.0]])
    fast_in = torch.tensor([[0.5, 0.0]])
    assert float(rewards.settle_velocity(fast_in, toward, torch.tensor([0.3]))) == 1.0
    assert float(rewards.settle_velocity(fast_in, toward, torch.tensor([0.05]))) == -1.0
    still = torch.zeros(1, 2)
    assert float(rewards.settle_velocity(still, toward, torch.tensor([0.0]))) == 0.0


def test_put_arrive_form_counts_the_released_target(env_cache):
    """velocity_form='arrive' on Put: the expert's held steps pay at most what toward_goal pays,
    and the term goes on counting after the release in the region, where toward_goal is 0;
    'arrive_xy' counts the same steps but leaves the vertical speed (lift, set-down) free."""
    values = {}
    for form in rewards.VELOCITY_FORMS:
        env = env_cache("HybridPut-v1", velocity_form=form)
        env.reset(seed=1)
        expert, steps = ScriptedExpert(env), []
        for _ in range(100):
            _, _, terminated, truncated, info = env.step(expert.act())
            steps.append(
                (
                    float(info["reward_velocity"][0]),
                    bool(info["is_grasped"][0]),
                    bool(info["stage_released_in_region"][0]),
                    info["state_obj_vel"][0].cpu().numpy().copy(),
                )
            )
            if bool(terminated[0] or truncated[0]):
                break
        assert bool(info["success"][0])
        values[form] = steps
    toward, arrive, planar = values["toward_goal"], values["arrive"], values["arrive_xy"]
    settle = values["settle_xy"]
    assert len(toward) == len(arrive) == len(planar) == len(settle)  # the reward changes only
    # settle_xy pays the expert's carry and charges its slow arrival and the released target.
    assert max(v[0] for v in settle if v[1]) > 0.3
    assert min(v[0] for v in settle if v[1]) < -0.3
    assert all(v[0] <= 0.0 for v in settle if v[2]) and any(v[0] < 0.0 for v in settle if v[2])
    assert all(a[0] <= t[0] + 1e-6 for t, a in zip(toward, arrive) if t[1])
    released = [(t[0], a[0]) for t, a in zip(toward, arrive) if t[2]]
    assert released and all(t == 0.0 for t, _ in released)
    assert any(a != 0.0 for _, a in released)  # the falling target is counted
    # A step of mostly vertical motion (the lift, the set-down, the fall) costs in 3-D only.
    vertical = [
        (a[0], p[0])
        for a, p in zip(arrive, planar)
        if (a[1] or a[2]) and abs(a[3][2]) > 0.05 and abs(a[3][2]) > 3 * np.linalg.norm(a[3][:2])
    ]
    assert vertical and any(p > a + 0.05 for a, p in vertical)
    with pytest.raises(
        ValueError,
        match=r"Unknown velocity_form 'fast'; allowed: \('toward_goal', 'arrive', 'arrive_xy', "
        r"'settle_xy'\)",
    ):
        env_cache("HybridPut-v1", velocity_form="fast")
