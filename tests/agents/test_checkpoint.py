"""Run folders, checkpoints, resume, and refusals of bad checkpoints that overwrite nothing."""

from __future__ import annotations

import csv
import json
import shutil
from pathlib import Path
from types import SimpleNamespace

import pytest
import torch

from hybrid_agents.algorithms import AlgorithmConfig, get_algorithm
from hybrid_agents.envs.vector import make_vector_env
from hybrid_agents.evaluate import EvaluateConfig, run_evaluation
from hybrid_agents.training.checkpoint import (
    REQUIRED_KEYS,
    CheckpointError,
    ResultWriteError,
    load_checkpoint,
)
from hybrid_agents.training.config import TrainConfig
from hybrid_agents.training.off_policy import train

from .helpers import tiny_config


def snapshot(run_dir: Path) -> dict[str, bytes]:
    return {
        str(p.relative_to(run_dir)): p.read_bytes()
        for p in sorted(run_dir.rglob("*"))
        if p.is_file()
    }


def copy_run(run: Path, tmp_path: Path) -> Path:
    target = tmp_path / "run"
    shutil.copytree(run, target)
    return target


def test_run_folder_layout(trained_run: Path) -> None:
    for name in (
        "config.json",
        "metrics.csv",
        "learning_curve.png",
        "estimation_bias.png",
        "checkpoints/last.pt",
        "checkpoints/best.pt",
    ):
        assert (trained_run / name).is_file(), name
    config = TrainConfig.from_dict(json.loads((trained_run / "config.json").read_text()))
    assert config.env_id == "HybridToyReach-v0" and config.algo.hidden_sizes == (32, 32)
    names = {row["name"] for row in csv.DictReader(open(trained_run / "metrics.csv"))}
    namespaces = {name.split("/")[0] for name in names}
    assert namespaces == {"train", "eval", "losses", "time"}


def test_time_split_is_logged(trained_run: Path) -> None:
    """Every log window says which share of its wall time the env steps and the updates took;
    the updates start after the warm-up, so the first window has none."""
    rows = list(csv.DictReader(open(trained_run / "metrics.csv")))
    env = [float(r["value"]) for r in rows if r["name"] == "time/env_fraction"]
    update = [float(r["value"]) for r in rows if r["name"] == "time/update_fraction"]
    assert env and len(env) == len(update)
    assert all(0.0 < e < 1.0 and 0.0 <= u < 1.0 and e + u <= 1.0 for e, u in zip(env, update))
    assert max(update) > 0.0


def test_checkpoint_contents(trained_run: Path) -> None:
    checkpoint = load_checkpoint(trained_run)  # a run folder resolves to checkpoints/last.pt
    assert set(REQUIRED_KEYS) <= set(checkpoint)
    assert checkpoint["algorithm"] == "hybrid_td3"
    assert checkpoint["counters"]["env_steps"] == 300 and checkpoint["counters"]["updates"] == 201
    assert set(checkpoint["versions"]) == {"hybrid_agents", "torch", "gymnasium"}
    assert checkpoint["normalizer"]["count"].item() > 300


def test_algorithm_state_round_trip(trained_run: Path) -> None:
    checkpoint = load_checkpoint(trained_run)
    config = TrainConfig.from_dict(checkpoint["config"])
    env = make_vector_env(config.env_id, 1, {})
    copies = []
    for seed in (0, 1):  # different seeds: everything that matters must come from the state
        algo = get_algorithm("hybrid_td3")(env.obs_dim, env.spec, config.algo, "cpu", seed)
        # A fresh load each: optimisers adopt the loaded moment tensors without copying them.
        algo.load_state_dict(load_checkpoint(trained_run)["algorithm_state"])
        copies.append(algo)
    env.close()
    from hybrid_agents.training.buffer import ReplayBufferSamples

    batch = ReplayBufferSamples(
        torch.randn(16, 6),
        torch.rand(16, 2) * 2 - 1,
        torch.randint(2, (16,)),
        torch.randn(16),
        torch.randn(16, 6),
        torch.zeros(16),
    )
    stats = [algo.update(batch) for algo in copies]
    assert stats[0] == stats[1]  # same optimiser moments, same noise RNG, same update count
    for a, b in zip(copies[0].actor.parameters(), copies[1].actor.parameters(), strict=True):
        assert torch.equal(a, b)


def test_resume_continues_from_the_last_checkpoint(trained_run: Path, tmp_path: Path) -> None:
    run = copy_run(trained_run, tmp_path)
    summary = train(tiny_config(run, total_env_steps=500, save_buffer=True))
    assert summary["env_steps"] == 500
    checkpoint = load_checkpoint(run)
    assert checkpoint["counters"]["env_steps"] == 500
    # Without a saved buffer the resume refills learning_starts (100) transitions first:
    # updates resume with the 100th of them, 101 updates over steps 400..500.
    assert checkpoint["counters"]["updates"] == 201 + 101
    assert (run / "config_resume_300.json").is_file()
    rows = [(row["step"], row["name"]) for row in csv.DictReader(open(run / "metrics.csv"))]
    assert len(rows) == len(set(rows))  # no duplicated segment after the resume
    # A second resume finds the saved buffer and updates at once.
    summary = train(tiny_config(run, total_env_steps=600, save_buffer=True))
    assert load_checkpoint(run)["counters"]["updates"] == 302 + 100


@pytest.mark.parametrize("damage", ["garbage", "truncated", "not_a_dict"])
def test_corrupt_checkpoint_is_refused_and_nothing_overwritten(
    trained_run: Path, tmp_path: Path, damage: str
) -> None:
    run = copy_run(trained_run, tmp_path)
    last = run / "checkpoints" / "last.pt"
    if damage == "garbage":
        last.write_bytes(b"this is not a checkpoint")
    elif damage == "truncated":
        last.write_bytes(last.read_bytes()[:1000])
    else:
        torch.save({"weights": torch.zeros(2)}, last)
    before = snapshot(run)
    with pytest.raises(CheckpointError, match="last.pt"):
        train(tiny_config(run, total_env_steps=400))
    with pytest.raises(CheckpointError, match="last.pt"):
        run_evaluation(EvaluateConfig(checkpoint=str(run), num_trials=2))
    assert snapshot(run) == before


@pytest.mark.parametrize(
    ("overrides", "message"),
    [
        ({"algorithm": "ddpg"}, "algorithm 'hybrid_td3', not 'ddpg'"),
        ({"env_kwargs": '{"action_form": "tuple_per_mode"}'}, "must not change env_kwargs"),
        ({"env_kwargs": '{"num_modes": 3}'}, "must not change env_kwargs"),
        # Same spaces, another env: accepted silently before; the differences are listed.
        ({"env_kwargs": '{"radius": 5.0}'}, r"env_kwargs \('{}' -> '{\"radius\": 5.0}'\)"),
        ({"max_episode_steps": 7}, r"max_episode_steps \(None -> 7\)"),
        # A run of the class defaults resumed under a task preset: say how to resume it.
        (
            {"env_kwargs": '{"radius": 5.0}', "preset": "task"},
            "started from preset 'none', so add --preset none",
        ),
        ({"env_id": "CartPole-v1"}, r"env_id \('HybridToyReach-v0' -> 'CartPole-v1'\)"),
        ({"algo": AlgorithmConfig(hidden_sizes=(16, 16))}, "does not fit the requested networks"),
    ],
)
def test_incompatible_resume_is_refused(
    trained_run: Path, tmp_path: Path, overrides: dict, message: str
) -> None:
    run = copy_run(trained_run, tmp_path)
    before = snapshot(run)
    with pytest.raises(CheckpointError, match=message):
        train(tiny_config(run, total_env_steps=400, **overrides))
    assert snapshot(run) == before


def test_evaluate_refuses_other_spaces(trained_run: Path, tmp_path: Path) -> None:
    with pytest.raises(CheckpointError, match="does not fit this env"):
        run_evaluation(
            EvaluateConfig(
                checkpoint=str(trained_run),
                env_kwargs='{"num_modes": 3}',
                num_trials=2,
                output=str(tmp_path / "x.json"),
            )
        )
    assert not (tmp_path / "x.json").exists()


def test_missing_checkpoint() -> None:
    with pytest.raises(CheckpointError, match="does not exist"):
        load_checkpoint("/nonexistent/last.pt")


def test_full_disk_names_the_file_and_keeps_the_last_checkpoint(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """torch reports a failed write as a bare RuntimeError; the error says which file and why."""
    from hybrid_agents.training import checkpoint

    run_dir = tmp_path / "run"
    train(tiny_config(run_dir, total_env_steps=200))
    last = run_dir / "checkpoints" / "last.pt"
    before = last.read_bytes()

    def failing_save(obj, f):
        f.write(b"partial")
        raise RuntimeError("[enforce fail at inline_container.cc:595] . unexpected pos 64")

    monkeypatch.setattr(checkpoint.torch, "save", failing_save)
    monkeypatch.setattr(checkpoint.shutil, "disk_usage", lambda _: SimpleNamespace(free=0))
    with pytest.raises(ResultWriteError) as raised:
        train(tiny_config(run_dir, total_env_steps=400))
    assert str(raised.value) == (
        f"could not write {last}: the disk is full (0.0 MiB free) (the previous file is kept)"
    )
    assert last.read_bytes() == before
    assert not list((run_dir / "checkpoints").glob(".*.tmp"))


def test_cli_reports_a_failed_write_in_one_line(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture
) -> None:
    from hybrid_agents import train as train_cli

    def no_space(config):
        raise ResultWriteError("could not write runs/x/metrics.csv: No space left on device")

    monkeypatch.setattr(train_cli, "train", no_space)
    assert train_cli.main(["--env-id", "HybridToyReach-v0"]) == 1
    assert capsys.readouterr().err == (
        "error: could not write runs/x/metrics.csv: No space left on device\n"
    )


def test_hold_extension_reads_its_flag_from_the_env(tmp_path: Path) -> None:
    """--hold-extension-flag: a flag the env reports trains; one it does not report fails at
    the first step with the keys it does report; an algorithm without held runs ignores it."""
    algo = AlgorithmConfig(hidden_sizes=(32, 32), mode_hold_steps=3, hold_extension_steps=5)
    summary = train(tiny_config(tmp_path / "ok", hold_extension_flag="success", algo=algo))
    assert summary["env_steps"] == 300
    assert "train/hold_extensions" in _metric_names(tmp_path / "ok")  # the loop asked the agent
    with pytest.raises(KeyError, match=r"no info 'stage_attached'; it reports: .*success"):
        train(tiny_config(tmp_path / "bad", hold_extension_flag="stage_attached", algo=algo))
    other = tiny_config(
        tmp_path / "mpdqn", algorithm="mpdqn", hold_extension_flag="stage_attached", algo=algo
    )
    assert train(other)["env_steps"] == 300
    assert "train/hold_extensions" not in _metric_names(tmp_path / "mpdqn")


def _metric_names(run_dir: Path) -> set[str]:
    with open(run_dir / "metrics.csv") as f:
        return {row["name"] for row in csv.DictReader(f)}
