"""TD3AQ (Xu et al. 2023): a TD3 actor for the parameters and epsilon-greedy Q-learning over modes.

A deterministic actor mu(s) gives a_c; twin critics map (s, a_c) to K values, one per mode,
and see every parameter (P-DQN's Q-network; mask_inactive_parameters is not read). The mode is
a_d = argmax_k Q_1(s, mu(s), k), epsilon-greedy while exploring.
Target (min after the max over modes; smoothing noise on the parameters only):
    y = r + gamma (1 - terminated) min( max_k Q_1'(s', a_c', k), max_k Q_2'(s', a_c', k) ),
    a_c' = clip(mu'(s') + clip(N(0, sigma^2), -c, c), -1, 1).
Actor loss: L = -E_s[ max_k Q_1(s, mu(s), k) ], every `policy_delay` (2) critic updates, with
the Polyak updates of the targets, as in TD3 (`hybrid_td3` supplies the rest).
Exploration over modes: epsilon falls linearly from epsilon_start to epsilon_end > 0 over
epsilon_decay_updates updates and stays there, so no mode stops being tried; a_c = mu(s) plus
Hybrid TD3's exploration noise (`exploration.ContinuousNoise`: its schedule and correlation).
The actor's mode head (HybridActor) is unused: the critic chooses the mode.

Departures from the public code (xujinming01/TD3AQ, agents/td3aq.py), which are defects or
settings there, not the method: it drops the terminal mask from the target; it multiplies the
smoothing noise by 0; its Q2 reuses Q1's output layer (`layers_1[-1]`), so the twins share
weights; it inverts the actor's gradients although a tanh already bounds the output, and clips
gradient norms to 10 (here: the tanh alone, no clipping); its epsilon decays per episode and a
random mode comes with uniform random parameters, without Gaussian noise (here: per update,
Gaussian noise on every step); its taus (0.01 critic, 0.001 actor) and learning rates
(1e-4, 1e-5) are the config's here.
"""

from __future__ import annotations

import torch

from hybrid_agents.algorithms.hybrid_td3 import HybridTD3
from hybrid_agents.algorithms.pamdp import explore, linear_epsilon
from hybrid_agents.training.buffer import ReplayBufferSamples


@torch.no_grad()
def greedy_mode_act(
    algo: HybridTD3, obs: torch.Tensor, deterministic: bool = False
) -> tuple[torch.Tensor, torch.Tensor]:
    """(argmax_k Q_1(s, mu(s), k), mu(s)); exploring: epsilon-greedy modes, mu + noise."""
    _, mu = algo.actor(obs)
    greedy = algo.critic.all_modes(obs, mu)[0].argmax(-1)
    if deterministic:
        return greedy, mu
    return explore(greedy, mu, algo.epsilon, algo.spec.num_modes, algo.noise, algo.num_updates)


def min_of_max_target_value(algo: HybridTD3, next_obs: torch.Tensor) -> torch.Tensor:
    """min_i max_k Q_i'(s', a_c', k) with the smoothed target parameters a_c': [B]."""
    _, a_c = algo.target_policy(next_obs)
    return algo.critic_target.all_modes(next_obs, a_c).max(-1).values.min(0).values


def max_mode_actor_loss(
    algo: HybridTD3, obs: torch.Tensor
) -> tuple[torch.Tensor, dict[str, torch.Tensor]]:
    """-E[max_k Q_1(s, mu(s), k)]."""
    _, a_c = algo.actor(obs)
    return -algo.critic.all_modes(obs, a_c)[0].max(-1).values.mean(), {}


def epsilon_stats_update(algo: HybridTD3, batch: ReplayBufferSamples) -> dict[str, float]:
    """TD3's update, plus the exploration epsilon in the statistics."""
    return HybridTD3.update(algo, batch) | {"losses/epsilon": algo.epsilon}


class TD3AQ(HybridTD3):
    """TD3 parameters, modes by epsilon-greedy argmax of the first critic."""

    name = "td3aq"
    fixed_hyperparameters = {"mask_inactive_parameters": False}

    @property
    def epsilon(self) -> float:
        return linear_epsilon(self.config, self.num_updates)

    act = greedy_mode_act
    target_value = min_of_max_target_value
    actor_loss = max_mode_actor_loss
    update = epsilon_stats_update
