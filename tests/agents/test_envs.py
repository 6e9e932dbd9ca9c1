"""Vector-env construction, the autoreset adapter and truncation bookkeeping."""

from __future__ import annotations

import pytest
import torch

from hybrid_agents.envs.spaces import UnsupportedSpaceError
from hybrid_agents.envs.vector import (
    UnknownEnvError,
    build_env_kwargs,
    env_accepts_kwarg,
    make_vector_env,
)
from hybrid_agents.training.off_policy import train

from .helpers import tiny_config


def test_truncation_returns_the_real_final_observation() -> None:
    env = make_vector_env(
        "HybridToyReach-v0", 2, {"action_form": "tuple"}, vectorization="sync", max_episode_steps=3
    )
    obs = env.reset(seed=0)
    a_d, a_c = torch.zeros(2, dtype=torch.long), torch.ones(2, 2)  # move at full speed
    for _ in range(3):
        step = env.step(a_d, a_c)
        expected_pos = (obs[:, :2] + 0.1).clamp(-1, 1)
        torch.testing.assert_close(
            step.next_obs[:, :2], expected_pos
        )  # s' follows from s, even at the cut
        obs = step.obs
    assert step.truncated.all() and not step.terminated.any()
    assert not torch.equal(step.obs, step.next_obs)  # step.obs is already the reset observation
    assert [(e.length, e.terminated, e.success) for e in step.episodes] == [(3, False, False)] * 2
    env.close()


def test_episodes_report_the_share_of_each_mode() -> None:
    """Counted per env and per episode, and started afresh by the next episode."""
    env = make_vector_env(
        "HybridToyReach-v0", 2, {"action_form": "tuple"}, vectorization="sync", max_episode_steps=4
    )
    env.reset(seed=0)
    a_c = torch.zeros(2, 2)
    # Standing still, a press (mode 1) is always outside the radius: it ends no episode.
    for modes in ([0, 0], [0, 0], [0, 0], [0, 1]):
        step = env.step(torch.tensor(modes), a_c)
    shares = {e.env_index: e.mode_fractions for e in step.episodes}
    assert shares == {0: (1.0, 0.0), 1: (0.75, 0.25)}
    for _ in range(4):
        step = env.step(torch.zeros(2, dtype=torch.long), a_c)
    assert all(e.mode_fractions == (1.0, 0.0) for e in step.episodes)  # the counts were reset
    env.close()


def test_termination_and_success_are_reported() -> None:
    env = make_vector_env("HybridToyReach-v0", 1, {"radius": 5.0}, vectorization="sync")
    env.reset(seed=0)
    step = env.step(
        torch.ones(1, dtype=torch.long), torch.zeros(1, 2)
    )  # press: inside a huge radius
    assert step.terminated.all() and not step.truncated.any()
    assert step.episodes[0].success is True and step.episodes[0].terminated is True
    env.close()


def test_buffer_stores_terminations_only_and_final_observations(tmp_path) -> None:
    """In the real loop: with a huge radius every press terminates, 5 steps without one truncate."""
    config = tiny_config(
        tmp_path / "run",
        total_env_steps=200,
        learning_starts=200,
        max_episode_steps=5,
        env_kwargs='{"radius": 5.0}',
        save_buffer=True,
    )
    train(config)
    saved = torch.load(tmp_path / "run" / "checkpoints" / "buffer.pt", weights_only=True)["buffer"]
    pressed = saved["actions_discrete"] == 1
    assert torch.equal(saved["terminations"].bool(), pressed)  # terminated exactly when pressed
    # The target is fixed within an episode: a reset observation in s' would change it.
    torch.testing.assert_close(saved["next_observations"][:, 2:4], saved["observations"][:, 2:4])
    boundary = (saved["next_observations"][:-1] != saved["observations"][1:]).any(1)
    truncations = boundary & ~saved["terminations"][:-1].bool()
    assert truncations.any() and pressed.any()


@pytest.mark.parametrize("algorithm", ["hybrid_td3", "pasac", "paddpg"])
def test_buffer_records_the_discrete_output_the_mode_came_from(tmp_path, algorithm: str) -> None:
    """One-hot(a_d) for most algorithms; PASAC's probability vector (uniform in the warm-up),
    PA-DDPG's scores with their argmax at the executed mode. A buffer saved before the
    column existed loads with one-hot rows."""
    config = tiny_config(
        tmp_path / "run", algorithm=algorithm, total_env_steps=120, learning_starts=60,
        save_buffer=True,
    )  # fmt: skip
    train(config)
    saved = torch.load(tmp_path / "run" / "checkpoints" / "buffer.pt", weights_only=True)["buffer"]
    m, a_d = saved["mode_inputs"], saved["actions_discrete"]
    one_hot = torch.nn.functional.one_hot(a_d, m.shape[1]).float()
    warm, policy = slice(0, 60), slice(60, 120)
    if algorithm == "hybrid_td3":
        torch.testing.assert_close(m, one_hot)
    elif algorithm == "pasac":
        torch.testing.assert_close(m[warm], torch.full_like(m[warm], 0.5))
        torch.testing.assert_close(m[policy].sum(1), torch.ones(60))
        assert not torch.equal(m[policy], one_hot[policy])
    else:
        assert (m.argmax(1) == a_d).all() and ((m >= 0) & (m <= 1)).all()
        assert not torch.isin(m, torch.tensor([0.0, 1.0])).all()

    from hybrid_agents.training.buffer import ReplayBuffer

    old = {k: v for k, v in saved.items() if k != "mode_inputs"}
    obs_dim, continuous_dim = saved["observations"].shape[1], saved["actions_continuous"].shape[1]
    buffer = ReplayBuffer(saved["capacity"], obs_dim, continuous_dim, m.shape[1])
    buffer.load_state_dict(old)
    torch.testing.assert_close(buffer.mode_inputs[: len(a_d)], one_hot)


@pytest.mark.parametrize(
    ("algorithm", "form"),
    [
        ("hybrid_td3", "dict"),
        ("hybrid_td3", "tuple"),
        ("hybrid_td3", "tuple_per_mode"),
        ("td3_greedy", "tuple"),
        ("ddpg", "dict"),
    ],
)
def test_every_form_and_algorithm_trains(tmp_path, algorithm: str, form: str) -> None:
    summary = train(
        tiny_config(
            tmp_path / "run",
            algorithm=algorithm,
            env_kwargs=f'{{"action_form": "{form}", "num_modes": 3}}',
            total_env_steps=200,
        )
    )
    assert summary["env_steps"] == 200 and summary["updates"] == 101
    assert "eval/return" in summary and "eval/estimation_bias_bootstrapped" in summary


def test_async_vector_env_trains(tmp_path) -> None:
    summary = train(
        tiny_config(tmp_path / "run", num_envs=2, total_env_steps=200, vectorization="async")
    )
    assert summary["env_steps"] == 200 and summary["updates"] == 102  # 2 updates per vector step


def test_unsupported_action_space_names_the_env_space() -> None:
    with pytest.raises(UnsupportedSpaceError, match=r"Discrete\(2\)"):
        make_vector_env("CartPole-v1", 1, {})


def test_unknown_env_lists_close_matches() -> None:
    with pytest.raises(UnknownEnvError, match="HybridToyReach-v0") as info:
        make_vector_env("HybridToyReech-v0", 1, {})
    assert "'HybridToyReech-v0'" in str(info.value)


def test_env_kwargs() -> None:
    assert build_env_kwargs(None, None, "{}") == {}
    assert build_env_kwargs("uf850", "unseen", '{"a": 1}') == {
        "a": 1,
        "robot_uids": "uf850",
        "object_split": "unseen",
    }
    with pytest.raises(ValueError, match="not valid JSON"):
        build_env_kwargs(None, None, "{bad")
    assert env_accepts_kwarg("HybridToyReach-v0", "radius")
    assert not env_accepts_kwarg("HybridToyReach-v0", "object_split")
