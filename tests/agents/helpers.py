"""Helpers shared by the hybrid_agents tests."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path
from types import ModuleType

from hybrid_agents.algorithms import AlgorithmConfig
from hybrid_agents.training.config import TrainConfig

BENCHMARKS = Path(__file__).resolve().parents[2] / "benchmarks"


def load_benchmark(name: str) -> ModuleType:
    """benchmarks/<name>.py as a module (the scripts are not a package)."""
    spec = importlib.util.spec_from_file_location(name, BENCHMARKS / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # dataclasses look their module up there
    spec.loader.exec_module(module)
    return module


def tiny_config(run_dir: Path | str, **overrides) -> TrainConfig:
    """A run of a few hundred toy steps with tiny networks (a few seconds)."""
    algo = overrides.pop("algo", AlgorithmConfig(hidden_sizes=(32, 32)))
    values = dict(
        env_id="HybridToyReach-v0",
        algorithm="hybrid_td3",
        total_env_steps=300,
        num_envs=1,
        seed=3,
        device="cpu",
        run_dir=str(run_dir),
        buffer_size=5_000,
        batch_size=32,
        learning_starts=100,
        eval_interval=0,
        eval_episodes=2,
        checkpoint_interval=100,
        log_interval=100,
        tensorboard=False,
        progress_bar=False,
        algo=algo,
    )
    values.update(overrides)
    return TrainConfig(**values)


def restore_and_compare(original, make, batch) -> None:
    """Save `original`'s state, load it into `make()` (a fresh instance of another seed) and
    check that both act, update and estimate Q alike to the last bit."""
    import io

    import torch

    buffer = io.BytesIO()
    torch.save(original.state_dict(), buffer)
    buffer.seek(0)
    restored = make()
    restored.load_state_dict(torch.load(buffer, weights_only=True))
    obs = torch.randn(32, batch.observations.shape[1])
    for deterministic in (True, False):
        for a, b in zip(original.act(obs, deterministic), restored.act(obs, deterministic)):
            torch.testing.assert_close(a, b, rtol=0, atol=0)
    assert original.update(batch) == restored.update(batch)
    for a, b in zip(original.state_dict().values(), restored.state_dict().values(), strict=True):
        if isinstance(a, dict) and "state" not in a:  # a module's parameters
            for key in a:
                torch.testing.assert_close(a[key], b[key], rtol=0, atol=0)
    torch.testing.assert_close(
        original.predict_q(obs, *original.act(obs, True)[::-1]),
        restored.predict_q(obs, *restored.act(obs, True)[::-1]),
    )


def train_through_the_loop(run_dir: Path, algorithm: str, form: str) -> str:
    """300 toy steps of `algorithm` with the toy's 3 modes in action `form`; the metrics log."""
    import numpy as np

    from hybrid_agents.training.off_policy import train

    env_kwargs = f'{{"action_form": "{form}", "num_modes": 3}}'
    config = tiny_config(run_dir, algorithm=algorithm, env_kwargs=env_kwargs, total_env_steps=300)
    summary = train(config)
    assert summary["env_steps"] == 300 and summary["updates"] == 201
    assert np.isfinite(summary["eval/return"]) and "eval/estimation_bias_bootstrapped" in summary
    logged = (run_dir / "metrics.csv").read_text()
    assert "losses/critic_loss" in logged
    return logged
