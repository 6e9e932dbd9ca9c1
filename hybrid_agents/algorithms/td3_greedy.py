"""TD3 with a greedy discrete target: the paper's HyTD3 baseline (appendix A).

Target: y = r + gamma (1 - terminated) min_i Q_i'(s', a_c', a_d'), a_d' = argmax_k pi_d'(k|s').
Actor:  L = -max_k Q_1(s, mu(s), k)  (the appendix's TD3 actor: first critic, greedy mode).

That actor loss gives the discrete head no gradient, yet act() and the target read the
greedy mode from pi_d. We therefore also fit pi_d to the greedy mode argmax_k Q_1(s, mu(s), k)
with a cross-entropy term, so that "the actor selects a_d greedily" holds for the head.
"""

from __future__ import annotations

import torch
from torch.nn import functional as F

from hybrid_agents.algorithms.hybrid_td3 import HybridTD3


def greedy_target_value(algo: HybridTD3, next_obs: torch.Tensor) -> torch.Tensor:
    """min_i Q_i'(s', a_c', argmax pi_d'(.|s')): [B]."""
    probs, a_c = algo.target_policy(next_obs)
    return algo.critic_target(next_obs, a_c, probs.argmax(-1)).min(0).values


def greedy_actor_loss(
    algo: HybridTD3, obs: torch.Tensor
) -> tuple[torch.Tensor, dict[str, torch.Tensor]]:
    """-max_k Q_1(s, mu(s), k) plus the cross-entropy of pi_d to that greedy k."""
    logits, a_c = algo.actor(obs)
    q_first = algo.critic.all_modes(obs, a_c)[0]  # [B, K]
    greedy_mode = q_first.argmax(-1).detach()
    head_loss = F.cross_entropy(logits, greedy_mode)
    probs = F.softmax(logits, -1)
    entropy = -(probs * F.log_softmax(logits, -1)).sum(-1).mean()
    loss = -q_first.max(-1).values.mean() + head_loss
    return loss, {"losses/discrete_entropy": entropy, "losses/discrete_head_loss": head_loss}


class TD3Greedy(HybridTD3):
    """Hybrid TD3 with the greedy target and the appendix's TD3 actor."""

    name = "td3_greedy"
    target_value = greedy_target_value
    actor_loss = greedy_actor_loss
