"""Success-rate interval and estimation-bias bookkeeping."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hybrid_agents.training.rollouts import (
    EpisodeTrace,
    discounted_returns,
    estimation_bias,
    wilson_interval,
)


def test_wilson_interval_known_values() -> None:
    low, high = wilson_interval(5, 10)
    assert (low, high) == pytest.approx((0.2366, 0.7634), abs=1e-4)
    assert wilson_interval(0, 10) == pytest.approx((0.0, 0.2775), abs=1e-4)
    assert wilson_interval(10, 10) == pytest.approx((0.7225, 1.0), abs=1e-4)
    assert wilson_interval(94, 100) == pytest.approx((0.8752, 0.9722), abs=1e-4)
    assert all(math.isnan(x) for x in wilson_interval(0, 0))


def test_discounted_returns() -> None:
    np.testing.assert_allclose(discounted_returns(np.array([1.0, 0.0, 2.0]), 0.5), [1.5, 1.0, 2.0])


def test_bias_uses_min_critic_and_reports_each() -> None:
    # One terminated episode: rewards (1, 1), gamma 0.5 -> G = (1.5, 1).
    trace = EpisodeTrace(
        rewards=[1.0, 1.0], q_values=[np.array([2.0, 1.0]), np.array([1.5, 0.5])], terminated=True
    )
    stats = estimation_bias([trace], gamma=0.5)
    assert stats["bias_pairs"] == 2 and stats["bias_pairs_excluded"] == 0
    assert stats["estimation_bias"] == pytest.approx(
        ((1.0 - 1.5) + (0.5 - 1.0)) / 2
    )  # min of critics
    assert stats["estimation_bias_mean_critic"] == pytest.approx(((1.5 - 1.5) + (1.0 - 1.0)) / 2)
    assert stats["estimation_bias_critic1"] == pytest.approx(((2.0 - 1.5) + (1.5 - 1.0)) / 2)
    assert stats["estimation_bias_critic2"] == pytest.approx(((1.0 - 1.5) + (0.5 - 1.0)) / 2)


def test_truncated_tail_is_excluded_or_bootstrapped() -> None:
    # Truncated after 3 steps, gamma 0.1, tolerance 0.01: gamma^(T-t) = 1e-3, 1e-2, 1e-1.
    q = [np.array([1.0, 1.0])] * 3
    trace = EpisodeTrace(rewards=[0.0, 0.0, 0.0], q_values=q, terminated=False, final_value=10.0)
    stats = estimation_bias([trace], gamma=0.1, tail_tolerance=0.01)
    assert (
        stats["bias_pairs"] == 2
        and stats["bias_pairs_excluded"] == 1
        and stats["bias_pairs_bootstrapped"] == 3
    )
    assert stats["estimation_bias"] == pytest.approx(1.0)  # G = 0 for the two kept pairs
    boot = np.mean([1.0 - 1e-3 * 10, 1.0 - 1e-2 * 10, 1.0 - 1e-1 * 10])
    assert stats["estimation_bias_bootstrapped"] == pytest.approx(boot)


def test_no_exact_pairs_gives_nan_not_a_fake_number() -> None:
    trace = EpisodeTrace(
        rewards=[1.0] * 5, q_values=[np.array([0.0, 0.0])] * 5, terminated=False, final_value=0.0
    )
    stats = estimation_bias([trace], gamma=0.99)
    assert stats["bias_pairs"] == 0 and math.isnan(stats["estimation_bias"])
    assert stats["bias_pairs_bootstrapped"] == 5 and not math.isnan(
        stats["estimation_bias_bootstrapped"]
    )
