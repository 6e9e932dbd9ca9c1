"""Evaluate a deterministic policy: success rate with a Wilson interval, return, and the
estimation bias of the critics.

Estimation bias, for every state-action pair (s_t, a_t) visited in the evaluation
episodes: predicted Q(s_t, a_t) minus the discounted Monte-Carlo return G_t from that
pair (positive = overestimation). The headline number uses min_i Q_i, the value the
clipped target bootstraps from; the mean of the critics and each critic are reported too.

An episode cut by the time limit at step T leaves G_t short of the true return by
gamma^(T-t) V(s_T). Two answers are reported and neither hides the problem:
- `estimation_bias` (exact): only pairs whose Monte-Carlo return is complete, i.e. all
  pairs of terminated episodes, and pairs of truncated episodes with gamma^(T-t) <=
  `tail_tolerance` (default 0.01). With gamma = 0.99 and 100-step episodes a truncated
  episode contributes no pair, so this can be NaN while no episode terminates.
- `estimation_bias_bootstrapped`: every pair; the return of a truncated episode is
  completed with gamma^(T-t) min_i Q_i(s_T, pi(s_T)), so the critic's own error enters
  these pairs with weight gamma^(T-t).
Both come with the number of pairs used.
Note: the critic of Hybrid TD3 estimates the value of the policy that samples a_d from
pi_d, while the Monte-Carlo returns follow the deterministic (argmax) policy.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np
import torch

from hybrid_agents.algorithms.common import Algorithm
from hybrid_agents.analysis import episode_metrics
from hybrid_agents.envs.vector import HybridVectorEnv
from hybrid_agents.training.normalizer import RunningNormalizer


def wilson_interval(successes: int, trials: int, z: float = 1.96) -> tuple[float, float]:
    """95% Wilson score interval of a binomial proportion (sound at 0% and 100%)."""
    if trials <= 0:
        return (math.nan, math.nan)
    p = successes / trials
    denom = 1.0 + z**2 / trials
    centre = (p + z**2 / (2 * trials)) / denom
    half = z * math.sqrt(p * (1 - p) / trials + z**2 / (4 * trials**2)) / denom
    return (max(0.0, centre - half), min(1.0, centre + half))


def discounted_returns(rewards: np.ndarray, gamma: float) -> np.ndarray:
    """G_t = sum_{j >= t} gamma^(j - t) r_j for every t of one episode."""
    returns = np.zeros(len(rewards))
    running = 0.0
    for t in range(len(rewards) - 1, -1, -1):
        running = rewards[t] + gamma * running
        returns[t] = running
    return returns


@dataclass
class EpisodeTrace:
    """What one evaluation episode leaves for the statistics."""

    rewards: list[float] = field(default_factory=list)
    q_values: list[np.ndarray] = field(default_factory=list)  # per step: [E] critic estimates
    terminated: bool = False
    success: bool | None = None
    final_value: float = 0.0  # min_i Q_i(s_T, pi(s_T)) when truncated


def estimation_bias(
    traces: list[EpisodeTrace], gamma: float, tail_tolerance: float = 0.01
) -> dict[str, float]:
    """Bias statistics (see the module docstring) over all pairs of `traces`."""
    exact_q, exact_g, boot_q, boot_g = [], [], [], []
    excluded = 0
    for trace in traces:
        if not trace.rewards:
            continue
        rewards = np.asarray(trace.rewards, dtype=np.float64)
        q = np.stack(trace.q_values)  # [T, E]
        returns = discounted_returns(rewards, gamma)
        steps_left = len(rewards) - np.arange(len(rewards))  # T - t
        tail_weight = np.zeros(len(rewards)) if trace.terminated else gamma**steps_left
        # A relative slack of 1e-9: gamma^k that equals the tolerance up to rounding counts as
        # exact (numpy's correctly rounded 0.1**2 is 0.010000000000000002, above 0.01).
        complete = tail_weight <= tail_tolerance * (1.0 + 1e-9)
        exact_q.append(q[complete])
        exact_g.append(returns[complete])
        excluded += int((~complete).sum())
        boot_q.append(q)
        boot_g.append(returns + tail_weight * trace.final_value)
    stats: dict[str, float] = {
        "bias_pairs": 0.0,
        "bias_pairs_excluded": float(excluded),
        "bias_pairs_bootstrapped": 0.0,
    }
    if not boot_q:
        return stats | {"estimation_bias": math.nan, "estimation_bias_bootstrapped": math.nan}
    q_exact, g_exact = np.concatenate(exact_q), np.concatenate(exact_g)
    q_boot, g_boot = np.concatenate(boot_q), np.concatenate(boot_g)
    stats["bias_pairs"], stats["bias_pairs_bootstrapped"] = float(len(g_exact)), float(len(g_boot))

    def mean(x: np.ndarray) -> float:
        return float(x.mean()) if len(x) else math.nan

    stats["estimation_bias"] = mean(q_exact.min(1) - g_exact)
    stats["estimation_bias_mean_critic"] = mean(q_exact.mean(1) - g_exact)
    for i in range(q_exact.shape[1]):
        stats[f"estimation_bias_critic{i + 1}"] = mean(q_exact[:, i] - g_exact)
    stats["estimation_bias_bootstrapped"] = mean(q_boot.min(1) - g_boot)
    stats["estimation_bias_bootstrapped_mean_critic"] = mean(q_boot.mean(1) - g_boot)
    return stats


@dataclass
class EvaluationResult:
    """Aggregates of N evaluation episodes; `to_metrics` names them for the logger."""

    num_episodes: int
    success_rate: float | None
    success_ci95: tuple[float, float] | None
    mean_return: float
    std_return: float
    mean_length: float
    bias: dict[str, float]
    episodes: list[dict[str, Any]]

    def to_metrics(self, prefix: str = "eval/") -> dict[str, float]:
        metrics = {
            "return": self.mean_return,
            "return_std": self.std_return,
            "episode_length": self.mean_length,
            **self.bias,
        }
        if self.success_rate is not None and self.success_ci95 is not None:
            metrics |= {
                "success_rate": self.success_rate,
                "success_ci_low": self.success_ci95[0],
                "success_ci_high": self.success_ci95[1],
            }
        metrics = {prefix + name: float(value) for name, value in metrics.items()}
        return metrics | episode_metrics.summary_metrics(self.episodes, prefix)

    @property
    def success_by_category(self) -> dict[str, dict[str, float]]:
        """Category -> successes, episodes and rate (empty when the env names no categories)."""
        return {
            name: {"successes": s, "episodes": n, "success_rate": s / n}
            for name, (s, n) in episode_metrics.success_by_category(self.episodes).items()
        }

    @property
    def funnel(self) -> dict[str, float]:
        return episode_metrics.funnel(self.episodes)

    @property
    def outcomes(self) -> dict[str, float]:
        return episode_metrics.outcomes(self.episodes)

    @property
    def mode_fractions(self) -> dict[int, float]:
        return episode_metrics.mode_fractions(self.episodes)

    def to_dict(self) -> dict[str, Any]:
        return asdict(self) | {
            "success_by_category": self.success_by_category,
            "funnel": self.funnel,
            "outcomes": self.outcomes,
            "mode_fractions": self.mode_fractions,
        }


@torch.no_grad()
def evaluate_policy(
    algorithm: Algorithm,
    normalizer: RunningNormalizer,
    env: HybridVectorEnv,
    num_episodes: int,
    seed: int,
    gamma: float,
    tail_tolerance: float = 0.01,
    step_limit: int = 10_000_000,
) -> EvaluationResult:
    """Run `num_episodes` deterministic episodes (a_d = argmax pi_d, a_c = mu(s)).

    Each env runs a fixed quota of episodes, so that short episodes are not
    over-represented (stopping at the first N finished episodes would favour them).
    """
    n = env.num_envs
    quota = np.full(n, num_episodes // n) + (np.arange(n) < num_episodes % n)
    finished = np.zeros(n, dtype=np.int64)
    current = [EpisodeTrace() for _ in range(n)]
    traces: list[EpisodeTrace] = []
    records: list[dict[str, Any]] = []
    obs = env.reset(seed=seed)
    for _ in range(step_limit):
        if (finished >= quota).all():
            break
        norm = normalizer.normalize(obs)
        a_d, a_c = algorithm.act(norm, deterministic=True)
        q = algorithm.predict_q(norm, a_c, a_d).cpu().numpy()  # [E, N]
        step = env.step(a_d, a_c)
        rewards = step.reward.cpu().numpy()
        for i in range(n):
            if finished[i] < quota[i]:
                current[i].rewards.append(float(rewards[i]))
                current[i].q_values.append(q[:, i])
        counted = [ep for ep in step.episodes if finished[ep.env_index] < quota[ep.env_index]]
        truncated = [ep.env_index for ep in counted if not ep.terminated]
        values: dict[int, float] = {}
        if truncated:
            final = normalizer.normalize(step.next_obs[truncated])
            f_d, f_c = algorithm.act(final, deterministic=True)
            final_values = algorithm.predict_q(final, f_c, f_d).min(0).values.cpu().numpy()
            values = dict(zip(truncated, final_values, strict=True))
        for ep in counted:
            trace = current[ep.env_index]
            trace.terminated, trace.success = ep.terminated, ep.success
            trace.final_value = float(values[ep.env_index]) if not ep.terminated else 0.0
            traces.append(trace)
            records.append(
                {
                    "return": ep.episode_return,
                    "length": ep.length,
                    "success": ep.success,
                    "terminated": ep.terminated,
                    "category": ep.category,
                    "outcome": ep.outcome,
                    "stages": ep.stages,
                    "reward_terms": ep.reward_terms,
                    "mode_fractions": list(ep.mode_fractions),
                }
            )
            finished[ep.env_index] += 1
            current[ep.env_index] = EpisodeTrace()
        obs = step.obs
    else:
        raise RuntimeError(
            f"evaluation did not finish {num_episodes} episodes in {step_limit} steps; does the env have a time limit?"
        )

    returns = np.array([r["return"] for r in records])
    successes = [r["success"] for r in records]
    has_success = all(s is not None for s in successes)
    n_success = int(sum(bool(s) for s in successes))
    return EvaluationResult(
        num_episodes=len(records),
        success_rate=n_success / len(records) if has_success else None,
        success_ci95=wilson_interval(n_success, len(records)) if has_success else None,
        mean_return=float(returns.mean()),
        std_return=float(returns.std()),
        mean_length=float(np.mean([r["length"] for r in records])),
        bias=estimation_bias(traces, gamma, tail_tolerance),
        episodes=records,
    )
