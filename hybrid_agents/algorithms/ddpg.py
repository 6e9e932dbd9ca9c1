"""DDPG for hybrid actions (appendix A): TD3's greedy variant with one critic.

Target: y = r + gamma (1 - terminated) Q'(s', mu'(s'), argmax pi_d'(.|s')); no target
smoothing noise, no delayed actor updates. Actor: -max_k Q(s, mu(s), k), with the same
cross-entropy fit of pi_d to the greedy mode as `td3_greedy`.
"""

from __future__ import annotations

from hybrid_agents.algorithms.hybrid_td3 import HybridTD3
from hybrid_agents.algorithms.td3_greedy import greedy_actor_loss, greedy_target_value


class DDPG(HybridTD3):
    """One critic, no delay, no target noise; the greedy target and actor of td3_greedy."""

    name = "ddpg"
    num_critics = 1
    fixed_hyperparameters = {"policy_delay": 1, "target_noise": 0.0}
    target_value = greedy_target_value
    actor_loss = greedy_actor_loss
