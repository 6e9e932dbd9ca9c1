"""What a batch of finished episodes says beyond its return: the stage funnel, the reward
terms, how episodes ended, the share of each discrete mode and the success per target category.

The funnel is the fraction of episodes that reached each stage of the task (the env's
``info["stage_*"]`` flags, in the task's order: approached, attached, carried, near_goal,
...). Where a learning curve stays flat it shows which stage the policy fails to get past;
the per-term reward sums show what the return was made of; success per category shows which
shapes fail.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any


def _field(episode: Any, name: str) -> Any:
    return episode[name] if isinstance(episode, dict) else getattr(episode, name)


def funnel(episodes: Sequence[Any]) -> dict[str, float]:
    """Stage name -> fraction of the episodes that reached it (stage order kept)."""
    stages: dict[str, list[bool]] = {}
    for episode in episodes:
        for name, reached in (_field(episode, "stages") or {}).items():
            stages.setdefault(name, []).append(bool(reached))
    return {name: sum(flags) / len(flags) for name, flags in stages.items()}


def reward_term_means(episodes: Sequence[Any]) -> dict[str, float]:
    """Reward term -> its mean per-episode sum (unweighted, info units)."""
    sums: dict[str, list[float]] = {}
    for episode in episodes:
        for name, value in (_field(episode, "reward_terms") or {}).items():
            sums.setdefault(name, []).append(float(value))
    return {name: sum(values) / len(values) for name, values in sums.items()}


def outcomes(episodes: Sequence[Any]) -> dict[str, float]:
    """Outcome ("success", a failure name, "time_limit") -> fraction of the episodes, most
    frequent first; empty when the env reports no failure reasons."""
    counts: dict[str, int] = {}
    for episode in episodes:
        outcome = _field(episode, "outcome") if _has(episode, "outcome") else None
        if outcome is not None:
            counts[outcome] = counts.get(outcome, 0) + 1
    total = sum(counts.values())
    return {k: n / total for k, n in sorted(counts.items(), key=lambda kv: (-kv[1], kv[0]))}


def _has(episode: Any, name: str) -> bool:
    return name in episode if isinstance(episode, dict) else hasattr(episode, name)


def success_by_category(episodes: Sequence[Any]) -> dict[str, tuple[int, int]]:
    """Category -> (successes, episodes), sorted by category; empty without categories."""
    counts: dict[str, list[int]] = {}
    for episode in episodes:
        category, success = _field(episode, "category"), _field(episode, "success")
        if category is None or success is None:
            continue
        tally = counts.setdefault(category, [0, 0])
        tally[0] += int(bool(success))
        tally[1] += 1
    return {name: (s, n) for name, (s, n) in sorted(counts.items())}


def mode_fractions(episodes: Sequence[Any]) -> dict[int, float]:
    """Mode k -> the mean over episodes of the share of steps that took it; empty for episodes
    that did not record their modes."""
    rows = [_field(e, "mode_fractions") for e in episodes if _has(e, "mode_fractions")]
    rows = [r for r in rows if r]
    if not rows:
        return {}
    return {k: sum(r[k] for r in rows) / len(rows) for k in range(len(rows[0]))}


def summary_metrics(episodes: Sequence[Any], prefix: str) -> dict[str, float]:
    """Funnel, outcomes, reward terms and modes as logger metrics: ``{prefix}funnel/{stage}``,
    ``{prefix}outcome/{name}``, ``{prefix}reward_terms/{term}``, ``{prefix}mode_fraction/{k}``."""
    if not episodes:
        return {}
    metrics = {f"{prefix}funnel/{k}": v for k, v in funnel(episodes).items()}
    metrics |= {f"{prefix}outcome/{k}": v for k, v in outcomes(episodes).items()}
    metrics |= {f"{prefix}reward_terms/{k}": v for k, v in reward_term_means(episodes).items()}
    metrics |= {f"{prefix}mode_fraction/{k}": v for k, v in mode_fractions(episodes).items()}
    return metrics
