"""The Welford normaliser matches numpy and the paper's formula."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from hybrid_agents.training.normalizer import RunningNormalizer


def test_matches_numpy_mean_and_population_variance() -> None:
    rng = np.random.default_rng(0)
    data = rng.normal(loc=[3.0, -1.0, 100.0], scale=[0.5, 2.0, 10.0], size=(1000, 3))
    normalizer = RunningNormalizer(3)
    start = 0
    for size in (1, 7, 1, 300, 191, 500):  # uneven batches, including single samples
        normalizer.update(torch.as_tensor(data[start : start + size], dtype=torch.float32))
        start += size
    assert normalizer.count.item() == 1000
    np.testing.assert_allclose(
        normalizer.mean.numpy(),
        data.astype(np.float32).astype(np.float64).mean(0),
        rtol=1e-9,
        atol=1e-9,
    )
    np.testing.assert_allclose(
        normalizer.var.numpy(), data.astype(np.float32).astype(np.float64).var(0), rtol=1e-9
    )


def test_equals_the_one_sample_welford_recursion() -> None:
    rng = np.random.default_rng(1)
    data = rng.normal(size=(50, 2))
    n, mu, m2 = 0, np.zeros(2), np.zeros(2)
    for x in data:  # the paper's recursion, sample by sample
        n += 1
        delta = x - mu
        mu = mu + delta / n
        m2 = m2 + delta * (x - mu)
    normalizer = RunningNormalizer(2)
    normalizer.update(torch.as_tensor(data[:20]))
    normalizer.update(torch.as_tensor(data[20:]))
    np.testing.assert_allclose(normalizer.mean.numpy(), mu, rtol=1e-12)
    np.testing.assert_allclose(normalizer.m2.numpy(), m2, rtol=1e-12)


def test_normalize_uses_sigma_plus_eps() -> None:
    normalizer = RunningNormalizer(2, clip=None)
    x = torch.tensor([[1.0, 5.0], [3.0, 5.0]], dtype=torch.float64)
    normalizer.update(x)
    out = normalizer.normalize(torch.tensor([[4.0, 5.0]], dtype=torch.float64))
    # mu = (2, 5), sigma = (1, 0): x_hat = (x - mu) / (sigma + 1e-7)
    np.testing.assert_allclose(out.numpy(), [[2.0 / (1.0 + 1e-7), 0.0]], rtol=1e-12)


def test_clip_and_identity_before_any_data() -> None:
    normalizer = RunningNormalizer(1, clip=10.0)
    x = torch.tensor([[7.0]])
    assert torch.equal(normalizer.normalize(x), x)
    normalizer.update(torch.tensor([[0.0], [0.0]]))  # sigma = 0: a change would be / 1e-7
    assert normalizer.normalize(torch.tensor([[1.0]])).item() == pytest.approx(10.0)


def test_std_floor_bounds_the_amplification_of_barely_varying_features() -> None:
    x = torch.tensor([[0.0, 0.0], [2.0, 0.002]], dtype=torch.float64)  # sigma = (1, 0.001)
    probe = torch.tensor([[3.0, 0.011]], dtype=torch.float64)
    plain, floored = RunningNormalizer(2, clip=None), RunningNormalizer(2, clip=None, std_floor=0.1)
    plain.update(x)
    floored.update(x)
    eps = 1e-7
    np.testing.assert_allclose(
        plain.normalize(probe).numpy(), [[2 / (1 + eps), 0.01 / (0.001 + eps)]], rtol=1e-9
    )
    # the floor leaves the wide feature alone and divides the narrow one by 0.1, not 0.001
    np.testing.assert_allclose(
        floored.normalize(probe).numpy(), [[2 / (1 + eps), 0.01 / (0.1 + eps)]], rtol=1e-9
    )
    with pytest.raises(ValueError, match="std_floor"):
        RunningNormalizer(2, std_floor=-1.0)


def test_state_dict_round_trip() -> None:
    a = RunningNormalizer(3, std_floor=0.5)
    a.update(torch.randn(64, 3))
    b = RunningNormalizer(3)
    b.load_state_dict(a.state_dict())
    x = torch.randn(5, 3)
    assert torch.equal(a.normalize(x), b.normalize(x)) and b.std_floor == 0.5
    # a checkpoint from before the floor existed
    older = {k: v for k, v in a.state_dict().items() if k != "std_floor"}
    c = RunningNormalizer(3)
    c.load_state_dict(older)
    assert c.std_floor == 0.0
    with pytest.raises(ValueError, match="dimension"):
        RunningNormalizer(4).load_state_dict(a.state_dict())


def test_normalize_follows_every_update_and_load() -> None:
    """The cached shift and scale must never outlive the statistics they came from."""
    normalizer = RunningNormalizer(1, clip=None)
    probe = torch.tensor([[3.0]])
    normalizer.update(torch.tensor([[0.0], [2.0]]))  # mu 1, sigma 1
    assert normalizer.normalize(probe).item() == pytest.approx(2.0, rel=1e-6)
    normalizer.update(torch.tensor([[10.0], [12.0]]))  # mu 6, sigma sqrt(26)
    assert normalizer.normalize(probe).item() == pytest.approx(-3.0 / 26**0.5, rel=1e-6)
    fresh = RunningNormalizer(1, clip=None)
    fresh.normalize(probe)  # identity, and nothing cached that load must forget
    fresh.load_state_dict(normalizer.state_dict())
    assert fresh.normalize(probe).item() == pytest.approx(-3.0 / 26**0.5, rel=1e-6)
