"""The algorithm comparison's bookkeeping (benchmarks/compare_algorithms.py): finished runs are
reused only for the same settings, and the bias table orders what it measured against theory."""

import importlib.util
import json
import sys
from pathlib import Path

import pytest

from hybrid_agents.algorithms.common import AlgorithmConfig

SCRIPT = Path(__file__).resolve().parents[2] / "benchmarks" / "compare_algorithms.py"


@pytest.fixture(scope="module")
def compare():
    spec = importlib.util.spec_from_file_location("compare_algorithms", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # dataclasses look their module up there
    spec.loader.exec_module(module)
    return module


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
    from hybrid_agents.training.presets import MULTI_STAGE

    argv = ["compare_algorithms.py", "--env-id", "HybridPick-v1", "--robot", "uf850"]
    argv += ["--num-envs", "4", "--device", "cpu", "--out", str(tmp_path)]
    monkeypatch.setattr(sys, "argv", argv)
    args = compare.benchmark_cli(compare.Args)
    config = compare.train_config(args, "tsmpdqn", 2)
    assert (config.num_envs, config.device, config.seed) == (4, "cpu", 2)
    # The task's algorithm settings reach every algorithm of the sweep, not the class defaults.
    for name, value in MULTI_STAGE["algo"].items():
        assert getattr(config.algo, name) == value, name
    assert config.replay_ratio == MULTI_STAGE["replay_ratio"]
    assert config.run_dir == str(tmp_path / "tsmpdqn" / "seed2")
