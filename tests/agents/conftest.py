"""Fixtures of the hybrid_agents tests: everything runs on the toy env, on the CPU."""

from __future__ import annotations

from pathlib import Path

import pytest
import torch

from .helpers import tiny_config


@pytest.fixture(scope="session", autouse=True)
def single_torch_thread() -> None:
    """Tiny networks gain nothing from threads, and on a busy CPU two threads are many times slower."""
    torch.set_num_threads(1)


@pytest.fixture(scope="session")
def trained_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """One short toy run shared by the checkpoint and evaluation tests (read-only for them)."""
    from hybrid_agents.training.off_policy import train

    run_dir = tmp_path_factory.mktemp("runs") / "toy"
    train(tiny_config(run_dir))
    return run_dir
