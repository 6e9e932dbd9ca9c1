"""Hybrid TD3: TD3 with the paper's weighted clipped Q-learning target.

Critic target (paper Eq. "weighted clipped target"):
    y = r + gamma (1 - terminated) sum_k pi_d'(k|s') min_i Q_i'(s', a_c', k),
    a_c' = clip(mu'(s') + clip(N(0, sigma^2), -c, c), -1, 1)
where pi_d' and mu' come from the target actor; the smoothing noise touches a_c only.
Actor loss (paper Eq. "actor loss"):
    L = -E_s[ sum_k pi_d(k|s) min_i Q_i(s, mu(s), k) ].
As in TD3, the actor and the targets are updated every `policy_delay` critic updates.

pi_d is the softmax of logits bounded to keep every mode above `min_mode_probability` (1%):
a parameterisation of the paper's pi_d, not a change of its formulas, that keeps every mode
explored. The bound does not keep the head's gradient (tanh saturates too); the optional
`logit_saturation_penalty` does (`HybridActor.logit_saturation`).

Variants override `target_value` and `actor_loss` (and the class attributes); the rest of
this file (optimisers, delays, Polyak averaging, checkpoints) is shared by them.
"""

from __future__ import annotations

import copy
from dataclasses import replace
from typing import Any, ClassVar

import torch
from torch.nn import functional as F

from hybrid_agents.algorithms.common import AlgorithmConfig, linear_schedule
from hybrid_agents.algorithms.exploration import ContinuousNoise
from hybrid_agents.algorithms.networks import CriticEnsemble, HybridActor, logit_bound
from hybrid_agents.envs.spaces import HybridActionSpec
from hybrid_agents.training.buffer import ReplayBufferSamples


def make_adam(params, lr: float) -> torch.optim.Adam:
    """Adam with the fused kernel where torch has one (CPU and CUDA since torch 2.4): the same
    update, ~7% more updates/s at batch 256 on the CPU than the per-tensor loop."""
    params = list(params)
    try:
        return torch.optim.Adam(params, lr=lr, fused=True)
    except (RuntimeError, TypeError):
        return torch.optim.Adam(params, lr=lr)


class HybridTD3:
    """Twin critics, a softmax-over-modes + tanh actor, and the weighted clipped target."""

    name: ClassVar[str] = "hybrid_td3"
    num_critics: ClassVar[int] = 2
    fixed_hyperparameters: ClassVar[dict[str, Any]] = {}
    """Config fields a variant pins, whatever the command line says (DDPG: no delay)."""

    def __init__(
        self,
        obs_dim: int,
        spec: HybridActionSpec,
        config: AlgorithmConfig,
        device: torch.device | str = "cpu",
        seed: int = 0,
    ) -> None:
        self.config = replace(config, **self.fixed_hyperparameters)
        self.spec, self.device = spec, torch.device(device)
        self.generator = torch.Generator(self.device)
        self.generator.manual_seed(seed)
        # Initialise the networks from the seed, independently of the global torch RNG.
        with torch.random.fork_rng(devices=[]):
            torch.manual_seed(seed)
            k, c, hidden = spec.num_modes, spec.continuous_dim, self.config.hidden_sizes
            per_mode = not spec.shared_parameters and self.config.mask_inactive_parameters
            mask = torch.as_tensor(spec.mode_mask()) if per_mode else None
            heads = self.config.critic_mode_heads and mask is None
            p_min = self.config.min_mode_probability
            bound = logit_bound(k, p_min) if p_min is not None else None
            self.actor = HybridActor(obs_dim, k, c, hidden, logit_bound=bound).to(self.device)
            self.critic = CriticEnsemble(
                obs_dim,
                k,
                c,
                hidden,
                self.num_critics,
                mask,
                mode_heads=heads,
                layer_norm=self.config.critic_layer_norm,
            ).to(self.device)
        self.actor_target = copy.deepcopy(self.actor).requires_grad_(False)
        self.critic_target = copy.deepcopy(self.critic).requires_grad_(False)
        self.actor_optimizer = make_adam(self.actor.parameters(), self.config.actor_lr)
        self.critic_optimizer = make_adam(self.critic.parameters(), self.config.critic_lr)
        self.num_updates = 0
        # Per-env runs of exploratory modes (mode_hold_steps > 1), created at the first act().
        self._held_steps: torch.Tensor | None = None
        self._held_mode: torch.Tensor | None = None
        self._exploring: torch.Tensor | None = None
        """Which envs took an exploratory held mode at the last act() (for extend_holds)."""
        self._flag: torch.Tensor | None = None
        """The extension flag of each env at the last extend_holds() (its rising edge counts)."""
        self.noise = ContinuousNoise(self.config, self.generator, self.device)
        """The continuous exploration noise (its schedule, and its AR(1) state when correlated)."""

    # -- acting ---------------------------------------------------------------------------

    @torch.no_grad()
    def act(
        self, obs: torch.Tensor, deterministic: bool = False
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """Deterministic: (argmax pi_d, mu). Exploring: a_d ~ pi_d with an epsilon floor, a_c + N(0, sigma^2)."""
        logits, a_c = self.actor(obs)
        if deterministic:
            return logits.argmax(-1), a_c
        a_d = self._explore_modes(logits)
        return a_d, (a_c + self._exploration_noise(a_c.shape)).clamp(-1.0, 1.0)

    def _exploration_noise(self, shape: torch.Size) -> torch.Tensor:
        """N(0, sigma^2) per step, or correlated (`exploration.ContinuousNoise`), so that
        joint-velocity noise moves the arm away from where a frozen policy keeps it instead of
        averaging out."""
        return self.noise.sample(shape, self.num_updates)

    def exploration_std(self) -> float:
        """The std of the continuous exploration noise at the current update count: the
        constant exploration_noise, or its linear fall to exploration_noise_end."""
        return self.noise.std(self.num_updates)

    def mode_epsilon(self) -> float:
        """The epsilon of the exploration over modes at the current update count: the
        constant discrete_epsilon, or its linear fall to discrete_epsilon_end."""
        c = self.config
        return linear_schedule(
            c.discrete_epsilon, c.discrete_epsilon_end, c.discrete_epsilon_decay_updates,
            self.num_updates,
        )  # fmt: skip

    def _explore_modes(self, logits: torch.Tensor) -> torch.Tensor:
        """a_d ~ (1 - eps) pi_d + eps uniform; with mode_hold_steps N > 1 an exploratory draw
        starts a run of 1..N steps of that mode in its env (ez-greedy), held across calls."""
        n, k, eps = logits.shape[0], self.spec.num_modes, self.mode_epsilon()
        hold = self.config.mode_hold_steps
        if hold <= 1:
            probs = (1.0 - eps) * F.softmax(logits, -1) + eps / k
            return torch.multinomial(probs, 1, generator=self.generator).squeeze(-1)
        if self._held_steps is None or self._held_steps.shape[0] != n:
            self._held_steps = torch.zeros(n, dtype=torch.long, device=self.device)
            self._held_mode = torch.zeros(n, dtype=torch.long, device=self.device)
        greedy = torch.multinomial(F.softmax(logits, -1), 1, generator=self.generator).squeeze(-1)
        start = (self._held_steps == 0) & (self._rand((n,)) < eps)
        draw = torch.randint(k, (n,), generator=self.generator, device=self.device)
        length = torch.randint(1, hold + 1, (n,), generator=self.generator, device=self.device)
        self._held_mode = torch.where(start, draw, self._held_mode)
        self._held_steps = torch.where(start, length, self._held_steps)
        exploring = self._held_steps > 0
        self._exploring = exploring
        self._held_steps = (self._held_steps - 1).clamp(min=0)
        return torch.where(exploring, self._held_mode, greedy)

    def extend_holds(self, flag: torch.Tensor, episode_over: torch.Tensor) -> float:
        """Go on with an exploratory run for 1..hold_extension_steps more steps in each env whose
        `flag` (bool [N], the state the last action reached) rose during that run; an env whose
        episode is over starts its next one with the flag down and no run. Returns how many
        runs were extended."""
        n, extra = flag.shape[0], self.config.hold_extension_steps
        if extra <= 0 or self._exploring is None or self._exploring.shape[0] != n:
            return 0.0
        flag = flag.to(self.device, torch.bool)
        over = episode_over.to(self.device, torch.bool)
        previous = self._flag if self._flag is not None else torch.zeros_like(flag)
        rose = flag & ~previous & self._exploring & ~over
        length = torch.randint(1, extra + 1, (n,), generator=self.generator, device=self.device)
        self._held_steps = torch.where(
            rose, torch.maximum(self._held_steps, length), self._held_steps
        )
        self._held_steps = torch.where(over, torch.zeros_like(self._held_steps), self._held_steps)
        self._flag = flag & ~over
        return float(rose.sum())

    @torch.no_grad()
    def predict_q(self, obs: torch.Tensor, a_c: torch.Tensor, a_d: torch.Tensor) -> torch.Tensor:
        return self.critic(obs, a_c, a_d)

    def _randn(self, shape: torch.Size) -> torch.Tensor:
        return torch.randn(shape, generator=self.generator, device=self.device)

    def _rand(self, shape: tuple[int, ...]) -> torch.Tensor:
        return torch.rand(shape, generator=self.generator, device=self.device)

    # -- the two formulas a variant changes -----------------------------------------------

    def target_policy(self, next_obs: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """(pi_d'(.|s') [B, K], smoothed a_c' [B, C]); the noise is added to a_c only."""
        logits, a_c = self.actor_target(next_obs)
        clip = self.config.target_noise_clip
        noise = (self._randn(a_c.shape) * self.config.target_noise).clamp(-clip, clip)
        return F.softmax(logits, -1), (a_c + noise).clamp(-1.0, 1.0)

    def target_value(self, next_obs: torch.Tensor) -> torch.Tensor:
        """sum_k pi_d'(k|s') min_i Q_i'(s', a_c', k): [B]."""
        probs, a_c = self.target_policy(next_obs)
        q_min = self.critic_target.all_modes(next_obs, a_c).min(0).values
        return (probs * q_min).sum(-1)

    def actor_loss(self, obs: torch.Tensor) -> tuple[torch.Tensor, dict[str, torch.Tensor]]:
        """-E[sum_k pi_d(k|s) min_i Q_i(s, mu(s), k)] and statistics of pi_d."""
        logits, a_c = self.actor(obs)
        probs = F.softmax(logits, -1)
        q_min = self.critic.all_modes(obs, a_c).min(0).values
        entropy = -(probs * F.log_softmax(logits, -1)).sum(-1).mean()
        return -(probs * q_min).sum(-1).mean(), {"losses/discrete_entropy": entropy}

    # -- learning -------------------------------------------------------------------------

    def critic_target_values(self, batch: ReplayBufferSamples) -> torch.Tensor:
        """y = r + gamma (1 - terminated) V'(s'); truncations were stored as not terminated."""
        with torch.no_grad():
            return batch.rewards + self.config.gamma * (
                1.0 - batch.terminations
            ) * self.target_value(batch.next_observations)

    def update(self, batch: ReplayBufferSamples) -> dict[str, float]:
        y = self.critic_target_values(batch)
        q = self.critic(batch.observations, batch.actions_continuous, batch.actions_discrete)
        critic_loss = ((q - y) ** 2).mean(1).sum()  # sum over critics of each critic's MSE
        self.critic_optimizer.zero_grad(set_to_none=True)
        critic_loss.backward()
        self.critic_optimizer.step()
        self.num_updates += 1
        stats = {
            "losses/critic_loss": critic_loss,
            "losses/q_mean": q.mean(),
            "losses/target_mean": y.mean(),
        }
        if self.config.exploration_noise_end is not None:
            stats["exploration/noise_std"] = torch.tensor(self.exploration_std())
        if self.config.discrete_epsilon_end is not None:
            stats["exploration/mode_epsilon"] = torch.tensor(self.mode_epsilon())

        if self.num_updates % self.config.policy_delay == 0:
            self.critic.requires_grad_(False)  # the actor step must not spend time on critic grads
            actor_loss, actor_stats = self.actor_loss(batch.observations)
            penalty, saturation = self._saturation_penalty(self.actor, batch.observations)
            actor_loss = actor_loss + penalty
            actor_stats |= saturation
            self.actor_optimizer.zero_grad(set_to_none=True)
            actor_loss.backward()
            self.actor_optimizer.step()
            self.critic.requires_grad_(True)
            self._polyak_update()
            stats.update({"losses/actor_loss": actor_loss, **actor_stats})
        return {name: float(value.detach()) for name, value in stats.items()}

    def _saturation_penalty(
        self, actor: HybridActor, obs: torch.Tensor
    ) -> tuple[torch.Tensor | float, dict[str, torch.Tensor]]:
        """(logit_saturation_penalty x the mean squared saturation of the actor's mode logits,
        the share of logits past the range as a statistic); (0, {}) for an unbounded head."""
        if actor.logit_bound is None:
            return 0.0, {}
        weight = self.config.logit_saturation_penalty
        with torch.set_grad_enabled(weight > 0.0 and torch.is_grad_enabled()):
            excess = actor.logit_saturation(obs)
        stats = {"losses/logit_saturated": (excess > 0).float().mean().detach()}
        return (weight * excess.square().mean() if weight > 0.0 else 0.0), stats

    @torch.no_grad()
    def _polyak_update(self) -> None:
        for online, target in ((self.actor, self.actor_target), (self.critic, self.critic_target)):
            torch._foreach_lerp_(
                list(target.parameters()), list(online.parameters()), self.config.tau
            )

    def compile(self) -> None:
        """torch.compile the network forwards; parameter names (and checkpoints) stay the same."""
        for net in (self.actor, self.critic, self.actor_target, self.critic_target):
            net.forward = torch.compile(net.forward)

    # -- checkpoints ----------------------------------------------------------------------

    def state_dict(self) -> dict[str, Any]:
        return {
            "actor": self.actor.state_dict(),
            "critic": self.critic.state_dict(),
            "actor_target": self.actor_target.state_dict(),
            "critic_target": self.critic_target.state_dict(),
            "actor_optimizer": self.actor_optimizer.state_dict(),
            "critic_optimizer": self.critic_optimizer.state_dict(),
            "generator": self.generator.get_state(),
            "num_updates": self.num_updates,
            **(
                {"held_steps": self._held_steps, "held_mode": self._held_mode}
                if self._held_steps is not None
                else {}
            ),
            **self.noise.state_dict(),
        }

    def load_state_dict(self, state: dict[str, Any]) -> None:
        for name in (
            "actor",
            "critic",
            "actor_target",
            "critic_target",
            "actor_optimizer",
            "critic_optimizer",
        ):
            getattr(self, name).load_state_dict(state[name])
        self.generator.set_state(state["generator"].cpu())
        self.num_updates = int(state["num_updates"])
        if "held_steps" in state:
            self._held_steps = state["held_steps"].to(self.device)
            self._held_mode = state["held_mode"].to(self.device)
        self.noise.load_state_dict(state)
        # The config, not the saved optimiser state, decides the learning rates of a resumed run.
        for optimizer, lr in (
            (self.actor_optimizer, self.config.actor_lr),
            (self.critic_optimizer, self.config.critic_lr),
        ):
            for group in optimizer.param_groups:
                group["lr"] = lr
