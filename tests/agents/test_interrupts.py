"""Work is never lost: an interrupt saves a checkpoint, a folder with results is never wiped,
and two trainings never share a run folder."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from hybrid_agents.training.checkpoint import CheckpointError, load_checkpoint
from hybrid_agents.training.logger import CSV_NAME
from hybrid_agents.training.off_policy import train
from hybrid_agents.training.run_lock import RunFolderBusyError, RunFolderLock

from .helpers import tiny_config

TRAIN = [sys.executable, "-m", "hybrid_agents.train", "--env-id", "HybridToyReach-v0", "--device", "cpu",
         "--total-env-steps", "10000000", "--checkpoint-interval", "10000000", "--eval-interval", "0",
         "--no-progress-bar", "--no-tensorboard", "--learning-starts", "100", "--batch-size", "32",
         "--algo.hidden-sizes", "32", "32"]  # fmt: skip


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_signal_saves_a_checkpoint_and_exits_cleanly(tmp_path: Path, sig: signal.Signals) -> None:
    run_dir = tmp_path / "run"
    proc = subprocess.Popen(
        [*TRAIN, "--run-dir", str(run_dir)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    deadline = time.time() + 120
    while time.time() < deadline and not (run_dir / CSV_NAME).exists():  # training has begun
        time.sleep(0.2)
    time.sleep(1.0)
    os.kill(proc.pid, sig)
    out, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    assert "Traceback" not in err
    assert f"{sig.name}: saved" in out
    checkpoint = load_checkpoint(run_dir, "cpu")
    assert checkpoint["counters"]["env_steps"] > 0  # nothing before the first interval is lost


def test_folder_with_results_but_no_checkpoint_is_refused(tmp_path: Path) -> None:
    run_dir = tmp_path / "run"
    train(tiny_config(run_dir, total_env_steps=200, checkpoint_interval=100))
    rows = (run_dir / CSV_NAME).read_text()
    for f in (run_dir / "checkpoints").iterdir():
        f.unlink()
    with pytest.raises(CheckpointError, match="no last.pt to resume from"):
        train(tiny_config(run_dir, total_env_steps=400))
    assert (run_dir / CSV_NAME).read_text() == rows  # not truncated


def test_second_training_on_one_folder_is_refused(tmp_path: Path) -> None:
    run_dir = tmp_path / "run"
    with (
        RunFolderLock(run_dir),
        pytest.raises(RunFolderBusyError, match="in use by a training run"),
    ):
        train(tiny_config(run_dir))
    assert not (run_dir / CSV_NAME).exists()
    train(tiny_config(run_dir, total_env_steps=100))  # free again once the holder is gone
