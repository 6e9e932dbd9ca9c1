"""Integration with the robot tasks: a few hundred steps on HybridReach-v1 and 2 evaluation
episodes. Skipped cleanly when maniskill_hybrid (or its ManiSkill stack) is not usable here."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import torch

from hybrid_agents.algorithms import AlgorithmConfig
from hybrid_agents.evaluate import EvaluateConfig, run_evaluation
from hybrid_agents.training.off_policy import train

from .helpers import tiny_config


@pytest.fixture(scope="module")
def robot_tasks() -> None:
    """Skip unless `import maniskill_hybrid; gym.make("HybridReach-v1")` works (checked lazily,
    so collecting the suite does not pay for importing the simulator)."""
    try:
        import gymnasium as gym

        import maniskill_hybrid  # noqa: F401

        gym.make("HybridReach-v1", obs_mode="state", sim_backend="physx_cpu").close()
    except Exception as err:  # any failure of the optional stack means: not available here
        pytest.skip(f"HybridReach-v1 not available: {type(err).__name__}: {err}")


def test_train_and_evaluate_hybrid_reach(robot_tasks: None, tmp_path: Path) -> None:
    run = tmp_path / "reach"
    config = tiny_config(
        run,
        env_id="HybridReach-v1",
        robot="uf850",
        object_split="train",
        total_env_steps=200,
        learning_starts=100,
        max_episode_steps=50,
        algo=AlgorithmConfig(hidden_sizes=(32, 32)),
    )
    summary = train(config)
    assert summary["env_steps"] == 200 and summary["updates"] == 101
    assert "eval/success_rate" in summary  # the task reports success
    report = run_evaluation(
        EvaluateConfig(
            checkpoint=str(run),
            num_trials=2,
            object_split="unseen",
            output=str(tmp_path / "eval.json"),
        )
    )
    assert report["object_split"] == "unseen" and report["num_episodes"] == 2
    written = json.loads((tmp_path / "eval.json").read_text())
    assert written["env_id"] == "HybridReach-v1"
    # Success per target category, from the unseen split, and Reach's one-stage funnel.
    by_category = written["success_by_category"]
    assert sum(c["episodes"] for c in by_category.values()) == 2
    assert {e["category"] for e in written["episodes"]} == set(by_category)
    assert set(written["funnel"]) == {"approached"}
    assert set(written["mode_fractions"]) == {"0", "1"}  # suction off / on, steps per mode
    assert sum(written["mode_fractions"].values()) == pytest.approx(1.0)
    assert {"reward_approach", "reward_collision"} <= {
        f"reward_{k}" for k in written["episodes"][0]["reward_terms"]
    }
    assert (run / "stage_funnel.png").exists()
    assert written["transfer"] == {"object_split": ["train", "unseen"]}  # zero-shot, and said so


def test_maniskill_vector_env_adapter_on_cpu(robot_tasks: None) -> None:
    """The adapter's ManiSkillVectorEnv branch (used with physx_cuda) on a one-env CPU sim:
    batched torch outputs, final_observation at a truncation, success from final_info."""
    import gymnasium as gym
    import torch
    from mani_skill.vector.wrappers.gymnasium import ManiSkillVectorEnv

    from hybrid_agents.envs.vector import HybridVectorEnv

    base = gym.make(
        "HybridReach-v1", num_envs=1, obs_mode="state", sim_backend="physx_cpu", max_episode_steps=3
    )
    env = HybridVectorEnv(
        ManiSkillVectorEnv(base, 1, ignore_terminations=False), "maniskill", "cpu"
    )
    obs = env.reset(seed=0)
    assert obs.shape == (1, env.obs_dim) and env.spec.form == "dict"
    for _ in range(3):
        step = env.step(torch.zeros(1, dtype=torch.long), torch.zeros(1, env.spec.continuous_dim))
        if step.episodes:
            break
    assert step.episodes and step.episodes[0].success is not None
    episode = step.episodes[0]
    assert episode.category in base.unwrapped.category_names
    assert "approached" in episode.stages and "approach" in episode.reward_terms
    if step.truncated.all():
        assert not torch.equal(step.next_obs, step.obs)  # the final observation, not the reset one
    env.close()


def test_demonstrations_fill_their_own_buffer(robot_tasks: None, tmp_path: Path) -> None:
    from hybrid_agents.training.logger import CSV_NAME, read_metrics

    run = tmp_path / "demos"
    config = tiny_config(
        run, env_id="HybridReach-v1", robot="uf850", total_env_steps=120, learning_starts=100,
        max_episode_steps=50, demo_episodes=2, demo_ratio=0.25,
        algo=AlgorithmConfig(hidden_sizes=(32, 32)),
    )  # fmt: skip
    summary = train(config)
    assert summary["updates"] == 21
    metrics = read_metrics(run / CSV_NAME)
    assert metrics["demos/success_rate"][1] == [1.0]  # the scripted expert solves Reach
    assert 2 <= metrics["demos/transitions"][1][0] <= 100  # two episodes of at most 50 steps


def test_a_resume_does_not_add_the_demonstrations_twice(robot_tasks: None, tmp_path: Path) -> None:
    """With --demo-ratio 0 the demonstrations are rows of the replay buffer; a resume that
    restores the saved buffer finds them there and must not append a second copy."""
    from hybrid_agents.training.checkpoint import BUFFER_FILE
    from hybrid_agents.training.logger import CSV_NAME, read_metrics

    run = tmp_path / "demos_resume"
    settings = dict(
        env_id="HybridReach-v1", robot="uf850", learning_starts=100, max_episode_steps=50,
        demo_episodes=2, save_buffer=True, algo=AlgorithmConfig(hidden_sizes=(32, 32)),
    )  # fmt: skip

    def buffer_rows() -> int:
        return torch.load(run / "checkpoints" / BUFFER_FILE, weights_only=True)["buffer"]["size"]

    train(tiny_config(run, total_env_steps=120, **settings))
    demos = int(read_metrics(run / CSV_NAME)["demos/transitions"][1][0])
    assert buffer_rows() == demos + 120
    train(tiny_config(run, total_env_steps=160, **settings))
    assert buffer_rows() == demos + 160


def test_train_on_pybullet_and_evaluate_across_simulators(robot_tasks: None, tmp_path: Path):
    """The PyBullet twin trains unchanged, and `evaluate --env-id` takes its policy to SAPIEN
    (cross-simulator transfer is reported as such)."""
    pytest.importorskip("pybullet")
    run = tmp_path / "bullet_reach"
    config = tiny_config(
        run,
        env_id="pybullet/HybridReach-v1",
        robot="uf850",
        object_split="train",
        total_env_steps=200,
        learning_starts=100,
        max_episode_steps=50,
        algo=AlgorithmConfig(hidden_sizes=(32, 32)),
    )
    summary = train(config)
    assert summary["env_steps"] == 200 and "eval/success_rate" in summary
    report = run_evaluation(
        EvaluateConfig(
            checkpoint=str(run),
            num_trials=2,
            env_id="HybridReach-v1",
            output=str(tmp_path / "sapien.json"),
        )
    )
    assert report["env_id"] == "HybridReach-v1" and report["num_episodes"] == 2
    assert report["transfer"]["env_id"] == ["pybullet/HybridReach-v1", "HybridReach-v1"]
    # Headless videos of PyBullet episodes (TinyRenderer), as on SAPIEN.
    report = run_evaluation(
        EvaluateConfig(
            checkpoint=str(run), num_trials=1, video=True, output=str(tmp_path / "bullet.json")
        )
    )
    assert list(Path(report["video_dir"]).glob("*.mp4"))


def test_videos_of_a_maniskill_env_are_capped(robot_tasks: None, tmp_path: Path) -> None:
    """One CPU env records through ManiSkill's RecordEpisode: MAX_VIDEOS mp4s, not one per
    episode (a 100-trial evaluation with --video would render all 100)."""
    import torch

    from hybrid_agents.envs.vector import MAX_VIDEOS, build_env_kwargs, make_vector_env

    env = make_vector_env(
        "HybridReach-v1", 1, build_env_kwargs("uf850", "train", ""),
        max_episode_steps=2, render_mode="rgb_array", video_dir=str(tmp_path),
    )  # fmt: skip
    env.reset(seed=0)
    for _ in range(2 * (MAX_VIDEOS + 2)):
        env.step(torch.zeros(1, dtype=torch.long), torch.zeros(1, env.spec.continuous_dim))
    env.close()
    assert len(list(tmp_path.glob("*.mp4"))) == MAX_VIDEOS
