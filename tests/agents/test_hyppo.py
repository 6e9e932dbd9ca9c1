"""HyPPO and the on-policy loop: GAE, the clipped joint-ratio losses and the log-probability of
the stored raw action against numpy and torch.distributions; resume, interrupts, the two
commands and learning on the toy task."""

from __future__ import annotations

import copy
import csv
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import torch
from gymnasium import spaces
from torch.distributions import Categorical, Normal

from hybrid_agents import evaluate
from hybrid_agents import train as train_command
from hybrid_agents.algorithms import AlgorithmConfig, HyPPO
from hybrid_agents.algorithms.hyppo import generalized_advantages, ppo_losses
from hybrid_agents.envs.spaces import HybridActionSpec
from hybrid_agents.training.checkpoint import load_checkpoint
from hybrid_agents.training.config import TrainConfig
from hybrid_agents.training.logger import CSV_NAME
from hybrid_agents.training.off_policy import train
from hybrid_agents.training.on_policy import validate_on_policy_config
from hybrid_agents.training.rollout_buffer import RolloutBuffer, RolloutSamples

from .test_learning import random_success_rate

OBS_DIM = 4
SPACES = {
    "shared": spaces.Tuple((spaces.Discrete(3), spaces.Box(-1, 1, (2,)))),
    "per_mode": spaces.Tuple(
        (
            spaces.Discrete(3),
            spaces.Tuple(
                (spaces.Box(-1, 1, (2,)), spaces.Box(-1, 1, (1,)), spaces.Box(-1, 1, (2,)))
            ),
        )
    ),
}


def hyppo_config(run_dir: Path | str, **overrides) -> TrainConfig:
    """A short on-policy toy run with tiny networks (no off-policy fields set)."""
    algo = overrides.pop(
        "algo",
        AlgorithmConfig(hidden_sizes=(32, 32), rollout_steps=64, ppo_epochs=2, num_minibatches=4),
    )
    values = dict(
        env_id="HybridToyReach-v0", algorithm="hyppo", total_env_steps=256, seed=3,
        device="cpu", run_dir=str(run_dir), eval_interval=0, eval_episodes=2,
        checkpoint_interval=128, log_interval=64, tensorboard=False, progress_bar=False,
    )  # fmt: skip
    return TrainConfig(**(values | overrides), algo=algo)


def make_algo(space_name: str = "shared", **algo) -> HyPPO:
    spec = HybridActionSpec.from_space(SPACES[space_name])
    return HyPPO(OBS_DIM, spec, AlgorithmConfig(hidden_sizes=(16, 16), **algo), "cpu", seed=0)


def torch_log_prob_entropy(algo: HyPPO, obs, a_d, a_c) -> tuple[torch.Tensor, ...]:
    """log p_d + log p_c (chosen block), H(p_d), H(p_c) (chosen block) by torch.distributions."""
    with torch.no_grad():
        logits, mean = algo.distributions(obs)
        p_d = Categorical(logits=logits)
        p_c = Normal(mean, algo.nets.log_std.exp().expand_as(mean))
        block = algo.mode_mask[a_d]
        log_prob = p_d.log_prob(a_d) + (p_c.log_prob(a_c) * block).sum(-1)
        return log_prob, p_d.entropy(), (p_c.entropy() * block).sum(-1)


# -- formulas -----------------------------------------------------------------------------------


def test_gae_with_terminations_and_truncation_bootstraps() -> None:
    steps, envs, gamma, lam = 7, 3, 0.9, 0.8
    rng = np.random.default_rng(0)
    rewards, values, final_values = (rng.normal(size=(steps, envs)) for _ in range(3))
    terminated = np.zeros((steps, envs), dtype=bool)
    truncated = np.zeros((steps, envs), dtype=bool)
    terminated[2, 0] = terminated[5, 1] = True
    truncated[3, 0] = truncated[1, 2] = truncated[6, 1] = True
    terminated[4, 2] = truncated[4, 2] = True  # a time limit on a terminal step: no bootstrap
    last_value = rng.normal(size=envs)
    buffer = RolloutBuffer(steps + 2, envs, OBS_DIM, 2)
    as_t = lambda x: torch.as_tensor(x, dtype=torch.float32)  # noqa: E731
    for t in range(steps):
        buffer.add(
            torch.zeros(envs, OBS_DIM), torch.zeros(envs, dtype=torch.long), torch.zeros(envs, 2),
            torch.zeros(envs), as_t(values[t]), as_t(rewards[t]), torch.as_tensor(terminated[t]),
            torch.as_tensor(truncated[t]), as_t(final_values[t]),
        )  # fmt: skip
    rollout = buffer.samples(as_t(last_value))
    advantages = generalized_advantages(rollout, gamma, lam).double().numpy()

    expected = np.zeros((steps, envs))
    for i in range(envs):
        running = 0.0
        for t in reversed(range(steps)):
            if terminated[t, i]:
                successor = 0.0
            elif truncated[t, i]:
                successor = final_values[t, i]  # V of the real final observation
            else:
                successor = values[t + 1, i] if t + 1 < steps else last_value[i]
            delta = rewards[t, i] + gamma * successor - values[t, i]
            ended = terminated[t, i] or truncated[t, i]
            running = delta + (0.0 if ended else gamma * lam * running)
            expected[t, i] = running
    np.testing.assert_allclose(advantages, expected, rtol=1e-5, atol=1e-5)
    assert len(buffer) == 0  # samples() starts the next rollout


@pytest.mark.parametrize("clip_value", [False, True])
def test_clipped_surrogate_and_value_loss(clip_value: bool) -> None:
    rng = np.random.default_rng(1)
    log_prob, old_log_prob, adv, value, old_value, returns = (
        rng.normal(scale=0.4, size=16) for _ in range(6)
    )
    eps = 0.2
    policy_loss, value_loss = ppo_losses(
        *(torch.as_tensor(x) for x in (log_prob, old_log_prob, adv, value, old_value, returns)),
        eps, clip_value,
    )  # fmt: skip
    a_hat = (adv - adv.mean()) / (adv.std() + 1e-8)
    ratio = np.exp(log_prob - old_log_prob)
    expected_policy = -np.minimum(ratio * a_hat, np.clip(ratio, 1 - eps, 1 + eps) * a_hat).mean()
    error = (value - returns) ** 2
    if clip_value:
        moved = old_value + np.clip(value - old_value, -eps, eps)
        error = np.maximum(error, (moved - returns) ** 2)
    assert np.clip(ratio, 1 - eps, 1 + eps).tolist() != ratio.tolist()  # clipping takes part
    np.testing.assert_allclose(float(policy_loss), expected_policy, rtol=1e-6)
    np.testing.assert_allclose(float(value_loss), error.mean(), rtol=1e-6)


@pytest.mark.parametrize("space_name", list(SPACES))
def test_log_prob_of_the_stored_raw_action(space_name: str) -> None:
    algo = make_algo(space_name)
    obs = torch.randn(256, OBS_DIM)
    step = algo.explore(obs)
    assert (step.a_c.abs() > 1).any()  # raw samples leave [-1, 1]; the env gets them clipped
    log_prob, _, _ = torch_log_prob_entropy(algo, obs, step.a_d, step.a_c)
    torch.testing.assert_close(step.log_prob, log_prob)
    torch.testing.assert_close(step.value, algo.nets.value(obs).squeeze(-1).detach())
    if space_name == "per_mode":  # only the chosen block counts: others may change freely
        other = step.a_c.clone()
        other[:, 2] += 5.0  # mode 1's block
        moved, _, _ = torch_log_prob_entropy(algo, obs, step.a_d, other)
        own, _, _ = algo.log_prob_entropy(*algo.distributions(obs), step.a_d, other)
        torch.testing.assert_close(own.detach(), moved)
        torch.testing.assert_close(own[step.a_d != 1].detach(), step.log_prob[step.a_d != 1])
    a_d, a_c = algo.act(obs, deterministic=True)
    logits, mean = algo.distributions(obs)
    assert torch.equal(a_d, logits.argmax(-1)) and torch.equal(a_c, mean.clamp(-1, 1))
    assert algo.act(obs)[1].abs().max() <= 1.0
    assert algo.predict_q(obs, a_c, a_d).shape == (1, 256)


def hand_rollout(algo: HyPPO, steps: int = 8, envs: int = 4) -> RolloutSamples:
    """A rollout acted by `algo`, with old log-probabilities moved so that ratios differ from 1."""
    gen = torch.Generator().manual_seed(2)
    obs = torch.randn(steps, envs, OBS_DIM, generator=gen)
    acted = algo.explore(obs.flatten(0, 1))
    shift = 0.5 * torch.randn(steps * envs, generator=gen)
    ends = (torch.rand(steps, envs, generator=gen) < 0.2).float()
    return RolloutSamples(
        obs, acted.a_d.view(steps, envs), acted.a_c.view(steps, envs, -1),
        (acted.log_prob + shift).view(steps, envs), acted.value.view(steps, envs),
        torch.randn(steps, envs, generator=gen), torch.randn(steps, envs, generator=gen),
        ends * (torch.rand(steps, envs, generator=gen) < 0.5), ends,
    )  # fmt: skip


@pytest.mark.parametrize("space_name", list(SPACES))
def test_update_losses_and_joint_ratio_match_numpy(space_name: str) -> None:
    """One epoch, one minibatch: the statistics are the losses at the rollout's networks."""
    algo = make_algo(space_name, ppo_epochs=1, num_minibatches=1, gamma=0.9, gae_lambda=0.8)
    rollout = hand_rollout(algo)
    obs, a_d, a_c = (x.flatten(0, 1) for x in rollout[:3])
    log_prob, entropy_d, entropy_c = (
        x.double().numpy() for x in torch_log_prob_entropy(algo, obs, a_d, a_c)
    )
    with torch.no_grad():
        logits, mean = algo.distributions(obs)
        p_d = torch.softmax(logits, -1).gather(1, a_d[:, None]).squeeze(1).double().numpy()
        p_c = Normal(mean, algo.nets.log_std.exp()).log_prob(a_c).exp().double().numpy()
    block = algo.mode_mask[a_d].double().numpy().astype(bool)
    p_c = np.where(block, p_c, 1.0).prod(1)  # the density of the chosen block only
    old = rollout.log_probs.flatten().double().numpy()
    ratio = p_c * p_d / np.exp(old)  # p_c p_d / (p_c_old p_d_old)
    np.testing.assert_allclose(ratio, np.exp(log_prob - old), rtol=1e-4)

    adv = generalized_advantages(rollout, 0.9, 0.8).flatten().double().numpy()
    values = rollout.values.flatten().double().numpy()
    returns = adv + values
    a_hat = (adv - adv.mean()) / (adv.std() + 1e-8)
    eps = algo.config.clip_coef
    policy_loss = -np.minimum(ratio * a_hat, np.clip(ratio, 1 - eps, 1 + eps) * a_hat).mean()
    stats = algo.update(rollout)
    assert algo.num_updates == 1
    np.testing.assert_allclose(stats["losses/policy_loss"], policy_loss, rtol=1e-4, atol=1e-6)
    np.testing.assert_allclose(  # V has not moved from the rollout's V before the step
        stats["losses/value_loss"], ((values - returns) ** 2).mean(), rtol=1e-4
    )
    np.testing.assert_allclose(stats["losses/discrete_entropy"], entropy_d.mean(), rtol=1e-5)
    np.testing.assert_allclose(stats["losses/continuous_entropy"], entropy_c.mean(), rtol=1e-5)


def test_state_round_trip_continues_exactly() -> None:
    source = make_algo(ppo_epochs=2, num_minibatches=2)
    source.update(hand_rollout(source))
    copies = []
    for seed in (5, 6):  # everything that matters must come from the state
        algo = HyPPO(OBS_DIM, source.spec, source.config, "cpu", seed)
        # A copy each: an optimiser adopts the loaded moment tensors without copying them.
        algo.load_state_dict(copy.deepcopy(source.state_dict()))
        copies.append(algo)
    rollout = hand_rollout(source)  # acted by neither copy: their generators stay equal
    assert copies[0].update(rollout) == copies[1].update(rollout)
    for a, b in zip(copies[0].nets.parameters(), copies[1].nets.parameters(), strict=True):
        assert torch.equal(a, b)


# -- the on-policy loop ------------------------------------------------------------------------


def test_config_checks(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="--demo-episodes 3 cannot be used"):
        validate_on_policy_config(hyppo_config(tmp_path / "a", demo_episodes=3))
    too_many = AlgorithmConfig(rollout_steps=4, num_minibatches=8)
    with pytest.raises(ValueError, match="num-minibatches 8 exceeds the rollout of 4"):
        train(hyppo_config(tmp_path / "b", algo=too_many))
    with pytest.warns(UserWarning, match="ignoring --batch-size 32, --learning-starts 100"):
        validate_on_policy_config(hyppo_config(tmp_path, batch_size=32, learning_starts=100))
    with pytest.raises(ValueError, match="hybrid_td3 is off-policy"):
        validate_on_policy_config(hyppo_config(tmp_path, algorithm="hybrid_td3"))
    assert not any(tmp_path.iterdir())  # refused before anything was written


@pytest.mark.parametrize("form", ["dict", "tuple_per_mode"])
def test_resume_continues_to_the_same_step_count(tmp_path: Path, form: str) -> None:
    run = tmp_path / "run"
    env_kwargs = json.dumps({"action_form": form})
    first = train(hyppo_config(run, env_kwargs=env_kwargs))
    assert first["env_steps"] == 256 and first["updates"] == 4 * 2 * 4
    assert {"checkpoints/last.pt", "checkpoints/best.pt", "config.json", "learning_curve.png"} <= {
        str(p.relative_to(run)) for p in run.rglob("*")
    }
    rows_before = list(csv.DictReader(open(run / CSV_NAME)))
    split = [float(r["value"]) for r in rows_before if r["name"] == "time/update_fraction"]
    assert split and all(0.0 < u < 1.0 for u in split)  # every window held a rollout's update
    # 160 is not a multiple of the 64-step rollout: the last rollout is cut to end there.
    summary = train(hyppo_config(run, env_kwargs=env_kwargs, total_env_steps=256 + 160))
    assert summary["env_steps"] == 416 and summary["updates"] == 32 + 3 * 2 * 4
    checkpoint = load_checkpoint(run)
    assert checkpoint["algorithm"] == "hyppo" and checkpoint["counters"]["env_steps"] == 416
    assert checkpoint["algorithm_state"]["num_updates"] == 56
    assert (run / "config_resume_256.json").is_file()
    rows = list(csv.DictReader(open(run / CSV_NAME)))
    assert rows[: len(rows_before)] == rows_before  # the first part's metrics are kept
    keys = [(r["step"], r["name"]) for r in rows]
    assert len(keys) == len(set(keys))
    names = {r["name"] for r in rows}
    assert {n.split("/")[0] for n in names} == {"train", "eval", "losses", "time"}
    assert {"losses/policy_loss", "losses/approx_kl", "train/episode_return"} <= names


def test_sigint_saves_last_pt(tmp_path: Path) -> None:
    run_dir = tmp_path / "run"
    command = [
        sys.executable, "-m", "hybrid_agents.train", "--algorithm", "hyppo", "--env-id",
        "HybridToyReach-v0", "--device", "cpu", "--total-env-steps", "10000000",
        "--checkpoint-interval", "10000000", "--eval-interval", "0", "--no-progress-bar",
        "--no-tensorboard", "--algo.rollout-steps", "64", "--algo.hidden-sizes", "32", "32",
        "--run-dir", str(run_dir),
    ]  # fmt: skip
    proc = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.time() + 120
    while time.time() < deadline and not (run_dir / CSV_NAME).exists():  # training has begun
        time.sleep(0.2)
    time.sleep(1.5)
    os.kill(proc.pid, signal.SIGINT)
    out, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    assert "Traceback" not in err and "SIGINT: saved" in out
    checkpoint = load_checkpoint(run_dir, "cpu")
    assert checkpoint["algorithm"] == "hyppo" and checkpoint["counters"]["env_steps"] > 0


def test_train_and_evaluate_commands(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    run_dir = tmp_path / "hyppo_try"
    code = train_command.main(
        ["--algorithm", "hyppo", "--env-id", "HybridToyReach-v0", "--total-env-steps", "4096",
         "--algo.rollout-steps", "256", "--no-progress-bar", "--run-dir", str(run_dir),
         "--device", "cpu"]
    )  # fmt: skip
    assert code == 0
    assert '"env_steps": 4096' in capsys.readouterr().out
    assert load_checkpoint(run_dir)["counters"]["env_steps"] == 4096
    assert list(run_dir.glob("events.out.tfevents.*"))
    code = evaluate.main(["--checkpoint", str(run_dir), "--num-trials", "10", "--device", "cpu"])
    assert code == 0
    report = json.loads(next((run_dir / "eval").glob("*.json")).read_text())
    assert report["algorithm"] == "hyppo" and report["num_episodes"] == 10
    assert report["bias"]["bias_pairs_bootstrapped"] > 0  # the bias of V


def test_hyppo_learns_toy_reach(tmp_path: Path) -> None:
    """20k env steps from 8 envs (about 12 s): the stochastic policy succeeds almost always by
    then, the deterministic one in 72-96% of the episodes (seeds 1-3)."""
    config = hyppo_config(
        tmp_path / "run", seed=1, total_env_steps=20_000, num_envs=8, vectorization="sync",
        eval_episodes=50, checkpoint_interval=100_000, log_interval=2_048,
        algo=AlgorithmConfig(hidden_sizes=(64, 64), rollout_steps=64, num_minibatches=8),
    )  # fmt: skip
    summary = train(config)
    baseline = random_success_rate()
    assert baseline < 0.1
    assert summary["eval/success_rate"] >= 0.4, summary  # deterministic policy, 50 episodes
    assert summary["eval/success_ci_low"] > baseline + 0.1
