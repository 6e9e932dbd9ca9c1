"""The algorithm comparison's bookkeeping (benchmarks/compare_algorithms.py): finished runs are
reused only for the same settings, and the bias table orders what it measured against theory."""

import json
import shutil
import sys
from pathlib import Path

import pytest

from hybrid_agents.algorithms.common import AlgorithmConfig

from .helpers import load_benchmark


@pytest.fixture(scope="module")
def compare():
    return load_benchmark("compare_algorithms")


def test_a_result_is_reused_only_for_the_same_steps_and_trials(compare, tmp_path):
    args = compare.Args(out=tmp_path, total_env_steps=3000, final_episodes=50)
    run = tmp_path / "hydarc" / "seed1"
    run.mkdir(parents=True)
    (run / compare.RESULT_NAME).write_text(json.dumps({"env_steps": 3000, "final_episodes": 50}))
    assert compare.read_result(args, "hydarc", 1) is not None
    assert compare.read_result(args, "hydarc", 2) is None
    longer = compare.Args(out=tmp_path, total_env_steps=6000, final_episodes=50)
    more_trials = compare.Args(out=tmp_path, total_env_steps=3000, final_episodes=100)
    assert compare.read_result(longer, "hydarc", 1) is None
    assert compare.read_result(more_trials, "hydarc", 1) is None


def test_theory_follows_the_run_settings(compare):
    default = compare.theory_bias(AlgorithmConfig())
    assert default["hybrid_td3"] == pytest.approx(-0.5642, abs=1e-4)  # -1/sqrt(pi)
    # DARC between TD3's min and DATD3's max; more weight on the min pulls it down.
    assert default["hybrid_td3"] < default["hydarc"] < default["hydatd3"]
    assert compare.theory_bias(AlgorithmConfig(darc_nu=0.4))["hydarc"] < default["hydarc"]
    # Dropping more atoms lowers TQC's target; ACC drops beta more than TQC.
    assert default["hyacc"] < default["hytqc"]
    deeper = compare.theory_bias(AlgorithmConfig(dropped_atoms_per_critic=4))
    assert deeper["hytqc"] < default["hytqc"]


def test_bias_ordering_names_the_reversed_pairs(compare):
    theory = {"hybrid_td3": -0.56, "hydarc": -0.30, "hytqc": -0.16}
    rows = [
        {"algorithm": "hybrid_td3", "estimation_bias_mean": -1.0},
        {"algorithm": "hydarc", "estimation_bias_mean": 0.5},
        {"algorithm": "hytqc", "estimation_bias_mean": 0.2},
        {"algorithm": "ddpg", "estimation_bias_mean": 3.0},  # not a bias variant: left out
        {"algorithm": "hyacc", "estimation_bias_mean": None},  # nothing measured: left out
    ]
    ordering = compare.bias_ordering(rows, theory)
    assert ordering["predicted"] == ["hybrid_td3", "hydarc", "hytqc"]
    assert ordering["measured"] == ["hybrid_td3", "hytqc", "hydarc"]
    assert ordering["disagree"] == [("hydarc", "hytqc")]


def test_a_pick_sweep_runs_on_the_task_preset_with_its_envs_and_device(
    compare, monkeypatch, tmp_path
):
    from hybrid_agents.training.presets import preset_fields

    argv = ["compare_algorithms.py", "--env-id", "HybridPick-v1", "--robot", "uf850"]
    argv += ["--num-envs", "4", "--device", "cpu", "--out", str(tmp_path)]
    monkeypatch.setattr(sys, "argv", argv)
    args = compare.benchmark_cli(compare.Args)
    config = compare.train_config(args, "tsmpdqn", 2)
    assert (config.num_envs, config.device, config.seed) == (4, "cpu", 2)
    # The task's algorithm settings reach every algorithm of the sweep, not the class defaults.
    pick = preset_fields("HybridPick-v1")
    for name, value in pick["algo"].items():
        assert getattr(config.algo, name) == value, name
    assert config.replay_ratio == pick["replay_ratio"]
    assert config.run_dir == str(tmp_path / "tsmpdqn" / "seed2")
    # A cut sweep resumes its off-policy runs with their buffers; on-policy runs have none.
    assert config.save_buffer and not compare.train_config(args, "hyppo", 1).save_buffer


def _finished_run(compare, root: Path, algorithm: str, seed: int, steps: int) -> None:
    run = root / algorithm / f"seed{seed}"
    run.mkdir(parents=True)
    result = {"algorithm": algorithm, "seed": seed, "env_steps": steps, "final_episodes": 10,
              "train_wall_s": 1.0, "success_rate": 0.5, "mean_return": 1.5, "returns": [1.0, 2.0],
              "estimation_bias": 0.1, "env_steps_per_s": 90.0}  # fmt: skip
    (run / compare.RESULT_NAME).write_text(json.dumps(result))
    (run / "config.json").write_text("{}")
    rows = ["step,name,value,wall_time"]
    for step in (1000, 2000, 3000):
        rows += [f"{step},time/env_steps_per_s,90.0,0", f"{step},losses/critic_loss,2.0,0"]
        rows += [f"{step},losses/discrete_entropy,0.6,0", f"{step},eval/success_rate,0.5,0"]
    (run / "metrics.csv").write_text("\n".join(rows) + "\n")
    (run / "checkpoints").mkdir()
    (run / "checkpoints" / "last.pt").write_bytes(b"not a checkpoint")


def test_an_exported_sweep_is_reported_without_its_checkpoints(compare, monkeypatch, tmp_path):
    source, shared = tmp_path / "here", tmp_path / "shared"
    _finished_run(compare, source, "hybrid_td3", 1, 3000)
    _finished_run(compare, shared, "pdqn", 1, 3000)  # from an earlier part of the sweep
    settings = ["--seeds", "1", "--total-env-steps", "3000", "--final-episodes", "10"]
    first = ["x", "--algorithms", "hybrid_td3", *settings, "--out", str(source)]
    monkeypatch.setattr(sys, "argv", [*first, "--report-only", "--export", str(shared)])
    compare.main()
    copied = shared / "hybrid_td3" / "seed1"
    assert not (copied / "checkpoints").exists()
    assert json.loads((copied / compare.RESULT_NAME).read_text())["success_rate"] == 0.5
    names = {line.split(",")[1] for line in (copied / "metrics.csv").read_text().splitlines()}
    assert names == {"name", "eval/success_rate", "losses/discrete_entropy", "time/env_steps_per_s"}
    # Both parts report together from the shared folder, which holds no checkpoint at all.
    both = ["x", "--algorithms", "hybrid_td3", "pdqn", "mpdqn", *settings, "--out", str(shared)]
    shutil.rmtree(shared / "pdqn" / "seed1" / "checkpoints")
    monkeypatch.setattr(sys, "argv", [*both, "--report-only"])
    compare.main()
    table = (shared / "final.csv").read_text().splitlines()
    assert [line.split(",")[0] for line in table[1:]] == ["hybrid_td3", "pdqn"]  # mpdqn: not run
    assert (shared / "curves.png").exists()
