"""Every deterministic-actor algorithm explores with the same continuous noise: the std's
schedule, its AR(1) correlation and the correlated state in the checkpoint, so a task preset's
noise settings mean the same for every algorithm a comparison runs."""

from __future__ import annotations

import pytest
import torch
from gymnasium import spaces

from hybrid_agents.algorithms import AlgorithmConfig, get_algorithm
from hybrid_agents.envs.spaces import HybridActionSpec

OBS_DIM = 4
SPEC = HybridActionSpec.from_space(spaces.Tuple((spaces.Discrete(2), spaces.Box(-1, 1, (3,)))))
DETERMINISTIC_ACTORS = (
    "hybrid_td3", "td3_greedy", "ddpg", "hydarc", "hydatd3",
    "td3aq", "tsmpdqn", "pdqn", "mpdqn", "paddpg",
)  # fmt: skip
NOISE = dict(
    exploration_noise=0.1,
    exploration_noise_end=0.05,
    exploration_noise_decay_updates=100,
    exploration_noise_correlation=0.8,
)


def build(name: str, seed: int = 0):
    config = AlgorithmConfig(hidden_sizes=(8, 8), epsilon_start=0.0, epsilon_end=0.0, **NOISE)
    return get_algorithm(name)(OBS_DIM, SPEC, config, "cpu", seed=seed)


def lag1(series: torch.Tensor) -> float:
    a, b = series[:-1].flatten(), series[1:].flatten()
    return float(torch.corrcoef(torch.stack([a, b]))[0, 1])


@pytest.mark.parametrize("name", DETERMINISTIC_ACTORS)
def test_the_noise_falls_on_schedule_is_correlated_and_resumes(name: str) -> None:
    algo = build(name)
    obs = torch.zeros(4096, OBS_DIM)
    mean = algo.act(obs, deterministic=True)[1]
    inside = mean[0].abs() < 0.5  # dimensions the [-1, 1] clamp leaves alone at 5 sigma
    assert inside.any()

    def series(steps: int) -> torch.Tensor:
        return torch.stack([(algo.act(obs)[1] - mean)[:, inside] for _ in range(steps)])

    start = series(12)
    assert abs(float(start.std()) - 0.1) < 0.005
    assert abs(lag1(start) - 0.8) < 0.03
    algo.num_updates = 100  # the end of the fall
    series(30)  # the AR(1) state forgets the wider draws (0.8^30 < 0.002)
    assert abs(float(series(12).std()) - 0.05) < 0.003
    twin = build(name, seed=1)
    twin.load_state_dict(algo.state_dict())
    torch.testing.assert_close(twin.act(obs)[1], algo.act(obs)[1], rtol=0, atol=0)
