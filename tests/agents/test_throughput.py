"""The update-throughput tool (python -m hybrid_agents.throughput): --task times the update a
run of that task makes, and a task it has no preset for is refused by name."""

import pytest

from hybrid_agents.algorithms.common import AlgorithmConfig
from hybrid_agents.throughput import ThroughputConfig, algorithm_config, measure
from hybrid_agents.training.presets import preset_fields


def test_task_takes_the_preset_and_changed_flags_go_over_it():
    assert algorithm_config(ThroughputConfig()) == AlgorithmConfig()
    pick = algorithm_config(ThroughputConfig(task="HybridPick-v1"))
    for name, value in preset_fields("HybridPick-v1")["algo"].items():
        assert getattr(pick, name) == value, name
    assert pick.exploration_noise_correlation > 0  # Pick's own noise, not Move's
    smaller = ThroughputConfig(task="HybridPut-v1", algo=AlgorithmConfig(hidden_sizes=(64, 64)))
    assert algorithm_config(smaller).hidden_sizes == (64, 64)
    assert (
        algorithm_config(smaller).critic_layer_norm
        == preset_fields("HybridPut-v1")["algo"]["critic_layer_norm"]
    )


def test_a_task_without_a_preset_is_refused_by_name():
    with pytest.raises(ValueError, match="'HybridPik-v1'.*HybridPick-v1"):
        algorithm_config(ThroughputConfig(task="HybridPik-v1"))


def test_profile_prints_the_update_kernels(capsys):
    small = AlgorithmConfig(hidden_sizes=(32, 32))
    rate = measure(ThroughputConfig(updates=5, threads=1, profile=True, algo=small))
    assert rate > 0
    assert "aten::" in capsys.readouterr().out
