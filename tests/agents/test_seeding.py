"""The same seed reproduces a run on the CPU; another seed does not."""

from __future__ import annotations

import csv

import torch

from hybrid_agents.training.checkpoint import load_checkpoint
from hybrid_agents.training.off_policy import train

from .helpers import tiny_config


def first_losses(run_dir) -> list[tuple[str, str, str]]:
    return [
        (r["step"], r["name"], r["value"])
        for r in csv.DictReader(open(run_dir / "metrics.csv"))
        if r["name"].startswith(("losses/", "train/", "eval/"))
    ]


def test_same_seed_same_updates(tmp_path) -> None:
    runs = {}
    for name, seed in (("a", 5), ("b", 5), ("c", 6)):
        train(
            tiny_config(tmp_path / name, seed=seed, total_env_steps=250, checkpoint_interval=1000)
        )
        runs[name] = load_checkpoint(tmp_path / name)["algorithm_state"]
    for key in ("actor", "critic", "critic_target"):
        for tensor_name, value in runs["a"][key].items():
            assert torch.equal(value, runs["b"][key][tensor_name]), (key, tensor_name)
    assert first_losses(tmp_path / "a") == first_losses(tmp_path / "b")
    assert not torch.equal(
        runs["a"]["actor"]["trunk.0.weight"], runs["c"]["actor"]["trunk.0.weight"]
    )
