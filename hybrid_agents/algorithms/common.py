"""What every algorithm shares: its hyperparameters and the interface the loops call."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Protocol

import torch

from hybrid_agents.envs.spaces import HybridActionSpec
from hybrid_agents.training.buffer import ReplayBufferSamples


def linear_schedule(start: float, end: float | None, span: int, num_updates: int) -> float:
    """start -> end linearly over the first `span` updates, then end; start throughout when
    end is None or span <= 0 (a constant hyperparameter)."""
    if end is None or span <= 0:
        return start
    return start + (end - start) * min(1.0, num_updates / span)


@dataclass
class AlgorithmConfig:
    """Hyperparameters of the TD3 family (defaults: TD3's paper values)."""

    gamma: float = 0.99
    """Discount factor."""
    tau: float = 0.005
    """Polyak factor of the target networks (target <- (1 - tau) target + tau online)."""
    actor_lr: float = 1e-3
    """Adam learning rate of the actor (the TD3 paper's 1e-3; docs/benchmarks.md)."""
    critic_lr: float = 1e-3
    """Adam learning rate of the critics."""
    hidden_sizes: tuple[int, ...] = (256, 256)
    """Hidden layer widths of the actor trunk and of each critic."""
    policy_delay: int = 2
    """Critic updates per actor (and target) update; ddpg fixes it to 1."""
    target_noise: float = 0.2
    """Std of the target smoothing noise on a_c' (in [-1, 1] units); ddpg fixes it to 0."""
    target_noise_clip: float = 0.5
    """The smoothing noise is clipped to +-this."""
    exploration_noise: float = 0.1
    """Std of the Gaussian noise added to a_c while collecting (in [-1, 1] units)."""
    exploration_noise_correlation: float = 0.0
    """Hybrid TD3, td3_greedy, ddpg, HyDARC and HyDATD3: step-to-step correlation rho in [0, 1)
    of that noise in each env (0: independent draws; TD3AQ and TSMPDQN explore their own way). With rho > 0 it is an AR(1) process of the same std, so over n steps
    of joint-velocity control it moves the arm ~sqrt((1 + rho) / (1 - rho)) times further."""
    exploration_noise_end: float | None = None
    """The Hybrid TD3 family: the std that exploration_noise falls to, linearly over
    exploration_noise_decay_updates gradient updates (None: a constant std). Wide noise finds a
    target that a narrow one stops short of; narrow noise lets the later, precise stages (a
    release that must come to rest) be tried as the policy would act."""
    exploration_noise_decay_updates: int = 0
    """Gradient updates over which the exploration std goes from exploration_noise to
    exploration_noise_end (the schedule is keyed on updates, as epsilon_decay_updates is, so a
    resumed run continues it from its checkpointed update count)."""
    discrete_epsilon: float = 0.05
    """Epsilon floor of the exploration over modes: a_d ~ (1 - eps) pi_d + eps uniform."""
    discrete_epsilon_end: float | None = None
    """The Hybrid TD3 family: the epsilon that discrete_epsilon falls to, linearly over
    discrete_epsilon_decay_updates gradient updates (None: a constant epsilon). With suction,
    an exploratory "off" during a carry lets go of the target: at 0.1 (runs of 1..10 steps)
    about three carries of four of 30 steps take one, 43% at 0.02 (the head's own 1% floor
    takes the rest; benchmarks/exploration_drops.py), so many releases in the buffer are timed
    by the exploration, not the policy; a falling epsilon lets more carries end as the policy
    would end them."""
    discrete_epsilon_decay_updates: int = 0
    """Gradient updates over which epsilon goes from discrete_epsilon to discrete_epsilon_end
    (keyed on the checkpointed update count, as exploration_noise_decay_updates is)."""
    mode_hold_steps: int = 1
    """Temporally extended mode exploration (Dabney et al. 2021's ez-greedy): an exploratory
    mode, drawn with probability discrete_epsilon, is held for a uniform 1..N steps in that env
    (1: a fresh draw every step). A suction that must stay on through an approach is found far
    more often when its exploration comes in runs."""
    hold_extension_steps: int = 0
    """With mode_hold_steps > 1 and the trainer's ``--hold-extension-flag``: when that flag rises
    in an env during one of its exploratory runs, the run goes on for a uniform 1..N more steps
    (0: never). An exploratory suction-on that attaches then tries a carry instead of dropping
    the object when its short run ends, so the critics see what an attach is worth."""
    min_mode_probability: float | None = 0.01
    """Hybrid TD3 family: the actor's logits are bounded so that, when one mode dominates, each
    other mode keeps this probability (a softmax head would saturate onto one mode and stop
    exploring the others); None: the unbounded softmax head. In (0, 1/K)."""
    logit_saturation_penalty: float = 0.0
    """Hybrid TD3 family with bounded logits: weight of the mean squared excess of the actor's
    pre-bound logits beyond 3 x the bound, added to the actor loss (0: off). It keeps the mode
    head able to change its mind: without it a steady small preference saturates the head
    (`HybridActor.logit_saturation`). Zero inside the range, so the paper's loss is unchanged
    wherever the head is not saturating."""
    mask_inactive_parameters: bool = True
    """Per-mode blocks only: the critic sees only the parameters of the mode taken."""
    critic_layer_norm: bool = False
    """LayerNorm before every hidden ReLU of the critics."""
    critic_mode_heads: bool = True
    """Shared parameter block: critics map (s, a_c) to K outputs Q(s, a_c, k), so summing over
    modes costs one pass (False: the mode as a one-hot input, K passes)."""
    # -- the SAC family (hybrid_sac, pasac, adsac, ...) -------------------------------------
    alpha_lr: float = 3e-4
    """Adam learning rate of the entropy temperatures (SAC's automatic tuning)."""
    initial_alpha: float = 0.02
    """Starting temperature of the continuous and the discrete entropy terms. SAC's usual 0.2
    is large beside these tasks' rewards (the robot tasks divide theirs by 10): on the toy task
    an entropy bonus of ~alpha H per step outweighed the +5 that ends an episode, and the
    deterministic policy never pressed (0% success where 0.02 gave 42-90%, seeds 1-3)."""
    autotune_alpha: bool = True
    """Tune the temperatures towards the target entropies (False: keep initial_alpha)."""
    target_entropy_continuous: float | None = None
    """Target entropy of the continuous parameters; None: -C (SAC's heuristic)."""
    target_entropy_discrete_scale: float = 0.5
    """Target entropy of the mode distribution as a fraction of its maximum log K."""
    # -- epsilon-greedy over modes (pdqn, mpdqn, paddpg, tsmpdqn, td3aq, ...) ---------------
    epsilon_start: float = 1.0
    """Epsilon of epsilon-greedy mode selection at the first update."""
    epsilon_end: float = 0.05
    """Epsilon after epsilon_decay_updates gradient updates (and from then on)."""
    epsilon_decay_updates: int = 50_000
    """Gradient updates over which epsilon falls linearly from epsilon_start to epsilon_end."""
    inverting_gradients: bool = True
    """P-DQN / PA-DDPG: bound the parameters by inverting gradients (Hausknecht & Stone 2016)
    instead of trusting the tanh alone."""
    # -- double actors (hydatd3, hydarc; Lyu et al. 2022) -----------------------------------
    darc_nu: float = 0.1
    """HyDARC: weight of the min in the target's convex combination nu min + (1 - nu) max."""
    darc_critic_regularization: float = 0.005
    """HyDARC: lambda of the critic regulariser lambda (Q_1 - Q_2)^2."""
    # -- distributional critics (hytqc, hyacc; Kuznetsov et al. 2020, Dorka et al. 2022) ----
    num_quantile_critics: int = 5
    """M critics, each with num_quantiles atoms."""
    num_quantiles: int = 25
    """N quantile atoms per critic."""
    dropped_atoms_per_critic: int = 2
    """Atoms dropped from the top of the pooled, sorted target atoms, per critic (TQC's d)."""
    acc_adaptive: bool = True
    """HyACC: adapt the extra dropped atoms beta from the gap to Monte-Carlo returns (ACC);
    False keeps acc_beta fixed (the paper's table)."""
    acc_beta: float = 2.5
    """HyACC: starting (or fixed) number of dropped atoms per critic."""
    acc_beta_max: float = 5.0
    """HyACC: upper bound of the adapted beta."""
    acc_beta_lr: float = 0.1
    """HyACC: SGD step of beta's adaptation."""
    acc_update_interval: int = 1000
    """HyACC: env steps between adaptations of beta."""
    acc_window: int = 5000
    """HyACC: latest state-action pairs whose returns drive the adaptation."""
    # -- on-policy (hyppo) ------------------------------------------------------------------
    rollout_steps: int = 2048
    """HyPPO: env steps per env in each rollout before the update epochs."""
    ppo_epochs: int = 10
    """HyPPO: passes over each rollout."""
    num_minibatches: int = 32
    """HyPPO: minibatches per epoch."""
    clip_coef: float = 0.2
    """HyPPO: clip range of the joint probability ratio (and of the value, if clipped)."""
    gae_lambda: float = 0.95
    """HyPPO: lambda of generalised advantage estimation."""
    entropy_coef: float = 0.0
    """HyPPO: weight of the summed entropies of the two heads."""
    value_coef: float = 0.5
    """HyPPO: weight of the value loss."""
    max_grad_norm: float = 0.5
    """HyPPO: global gradient-norm clip."""
    ppo_lr: float = 3e-4
    """HyPPO: Adam learning rate (one optimiser for policy and value)."""


class Algorithm(Protocol):
    """The interface of one algorithm file; the off-policy loop needs nothing else.

    Optional: an algorithm whose critic takes the actor's discrete output as an input (PASAC,
    PA-DDPG) records it in the replay buffer with ``act_with_mode_inputs(obs) -> (a_d, a_c,
    m)`` (exploring) and ``warmup_mode_inputs(a_d) -> m`` (the warm-up's uniformly drawn
    modes), m in [0, 1]^K; the loop stores one-hot(a_d) for every other algorithm.
    """

    name: str

    def __init__(
        self,
        obs_dim: int,
        spec: HybridActionSpec,
        config: AlgorithmConfig,
        device: torch.device,
        seed: int,
    ) -> None: ...

    def act(
        self, obs: torch.Tensor, deterministic: bool = False
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """Normalised observations [N, D] -> (a_d [N] int64, a_c [N, C] in [-1, 1])."""
        ...

    def update(self, batch: ReplayBufferSamples) -> dict[str, float]:
        """One gradient step on a normalised batch; returns namespaced statistics."""
        ...

    def predict_q(self, obs: torch.Tensor, a_c: torch.Tensor, a_d: torch.Tensor) -> torch.Tensor:
        """Critic estimates [E, N] of given pairs (for the estimation bias)."""
        ...

    def state_dict(self) -> dict[str, Any]: ...

    def load_state_dict(self, state: dict[str, Any]) -> None: ...
