"""Every number of a training run checked before any work starts, with a message that names
the flag, the value and the allowed range (a bad batch size must not train with NaN losses, a
NaN discount must not crash after training, before the final save)."""

from __future__ import annotations

import math
from typing import Any

from hybrid_agents.training.config import TrainConfig


def _interval(
    name: str,
    value: Any,
    low: float,
    high: float,
    low_open: bool = False,
    high_open: bool = False,
    integer: bool = False,
) -> str | None:
    kind = "an integer" if integer else "a number"
    if (
        isinstance(value, bool)
        or not isinstance(value, (int, float))
        or (integer and not isinstance(value, int))
    ):
        return f"--{name} must be {kind}, got {value!r}"
    if math.isnan(value):
        return f"--{name} must be {kind}, got nan"
    below = value <= low if low_open else value < low
    above = value >= high if high_open else value > high
    if below or above:
        lo, hi = ("(" if low_open else "[") + f"{low:g}", f"{high:g}" + (")" if high_open else "]")
        return f"--{name} {value!r} is outside the allowed range {lo}, {hi}"
    return None


def validate_train_config(config: TrainConfig) -> None:
    """Raise ValueError listing every out-of-range number of ``config``."""
    inf = math.inf
    a = config.algo
    checks = [
        ("total-env-steps", config.total_env_steps, 1, inf, False, False, True),
        ("num-envs", config.num_envs, 1, inf, False, False, True),
        ("num-eval-envs", config.num_eval_envs, 1, inf, False, False, True),
        ("buffer-size", config.buffer_size, 1, inf, False, False, True),
        ("batch-size", config.batch_size, 1, inf, False, False, True),
        ("learning-starts", config.learning_starts, 0, inf, False, False, True),
        ("replay-ratio", config.replay_ratio, 0, inf, True, True, False),
        ("eval-interval", config.eval_interval, 0, inf, False, False, True),
        ("eval-episodes", config.eval_episodes, 1, inf, False, False, True),
        ("checkpoint-interval", config.checkpoint_interval, 1, inf, False, False, True),
        ("log-interval", config.log_interval, 1, inf, False, False, True),
        ("obs-std-floor", config.obs_std_floor, 0, inf, False, True, False),
        ("bias-tail-tolerance", config.bias_tail_tolerance, 0, 1, True, True, False),
        ("demo-episodes", config.demo_episodes, 0, inf, False, False, True),
        ("demo-ratio", config.demo_ratio, 0, 1, False, True, False),
        ("algo.gamma", a.gamma, 0, 1, False, True, False),
        ("algo.tau", a.tau, 0, 1, True, False, False),
        ("algo.actor-lr", a.actor_lr, 0, inf, True, True, False),
        ("algo.critic-lr", a.critic_lr, 0, inf, True, True, False),
        ("algo.policy-delay", a.policy_delay, 1, inf, False, False, True),
        ("algo.target-noise", a.target_noise, 0, inf, False, True, False),
        ("algo.target-noise-clip", a.target_noise_clip, 0, inf, False, True, False),
        ("algo.exploration-noise", a.exploration_noise, 0, inf, False, True, False),
        (
            "algo.exploration-noise-correlation",
            a.exploration_noise_correlation,
            0,
            1,
            False,
            True,
            False,
        ),
        ("algo.discrete-epsilon", a.discrete_epsilon, 0, 1, False, False, False),
        ("algo.logit-saturation-penalty", a.logit_saturation_penalty, 0, inf, False, True, False),
        ("algo.mode-hold-steps", a.mode_hold_steps, 1, inf, False, False, True),
        ("algo.hold-extension-steps", a.hold_extension_steps, 0, inf, False, False, True),
        ("algo.alpha-lr", a.alpha_lr, 0, inf, True, True, False),
        ("algo.initial-alpha", a.initial_alpha, 0, inf, False, True, False),
        (
            "algo.target-entropy-discrete-scale",
            a.target_entropy_discrete_scale,
            0,
            1,
            False,
            False,
            False,
        ),
        ("algo.epsilon-start", a.epsilon_start, 0, 1, False, False, False),
        ("algo.epsilon-end", a.epsilon_end, 0, 1, False, False, False),
        ("algo.epsilon-decay-updates", a.epsilon_decay_updates, 1, inf, False, False, True),
        ("algo.darc-nu", a.darc_nu, 0, 1, False, False, False),
        (
            "algo.darc-critic-regularization",
            a.darc_critic_regularization,
            0,
            inf,
            False,
            True,
            False,
        ),
        ("algo.num-quantile-critics", a.num_quantile_critics, 1, inf, False, False, True),
        ("algo.num-quantiles", a.num_quantiles, 1, inf, False, False, True),
        ("algo.dropped-atoms-per-critic", a.dropped_atoms_per_critic, 0, inf, False, False, True),
        ("algo.acc-beta", a.acc_beta, 0, inf, False, True, False),
        ("algo.acc-beta-max", a.acc_beta_max, 0, inf, False, True, False),
        ("algo.acc-beta-lr", a.acc_beta_lr, 0, inf, False, True, False),
        ("algo.acc-update-interval", a.acc_update_interval, 1, inf, False, False, True),
        ("algo.acc-window", a.acc_window, 1, inf, False, False, True),
        ("algo.rollout-steps", a.rollout_steps, 1, inf, False, False, True),
        ("algo.ppo-epochs", a.ppo_epochs, 1, inf, False, False, True),
        ("algo.num-minibatches", a.num_minibatches, 1, inf, False, False, True),
        ("algo.clip-coef", a.clip_coef, 0, inf, True, True, False),
        ("algo.gae-lambda", a.gae_lambda, 0, 1, False, False, False),
        ("algo.entropy-coef", a.entropy_coef, 0, inf, False, True, False),
        ("algo.value-coef", a.value_coef, 0, inf, False, True, False),
        ("algo.max-grad-norm", a.max_grad_norm, 0, inf, True, True, False),
        ("algo.ppo-lr", a.ppo_lr, 0, inf, True, True, False),
    ]
    if a.min_mode_probability is not None:
        checks.append(
            ("algo.min-mode-probability", a.min_mode_probability, 0, 0.5, True, True, False)
        )
    if a.exploration_noise_end is not None:
        checks.append(
            ("algo.exploration-noise-end", a.exploration_noise_end, 0, inf, False, True, False)
        )
        checks.append(
            (
                "algo.exploration-noise-decay-updates",
                a.exploration_noise_decay_updates,
                1,
                inf,
                False,
                False,
                True,
            )
        )
    if a.discrete_epsilon_end is not None:
        checks.append(
            ("algo.discrete-epsilon-end", a.discrete_epsilon_end, 0, 1, False, False, False)
        )
        checks.append(
            (
                "algo.discrete-epsilon-decay-updates",
                a.discrete_epsilon_decay_updates,
                1,
                inf,
                False,
                False,
                True,
            )
        )
    if a.target_entropy_continuous is not None:
        checks.append(
            (
                "algo.target-entropy-continuous",
                a.target_entropy_continuous,
                -inf,
                inf,
                True,
                True,
                False,
            )
        )
    if config.obs_clip is not None:
        checks.append(("obs-clip", config.obs_clip, 0, inf, True, True, False))
    if config.max_episode_steps is not None:
        checks.append(("max-episode-steps", config.max_episode_steps, 1, inf, False, False, True))
    if config.torch_threads is not None:
        checks.append(("torch-threads", config.torch_threads, 1, inf, False, False, True))
    errors = [e for e in (_interval(*c) for c in checks) if e]
    if not a.hidden_sizes or any(
        isinstance(h, bool) or not isinstance(h, int) or h < 1 for h in a.hidden_sizes
    ):
        errors.append(
            f"--algo.hidden-sizes must be one or more positive integers, got {a.hidden_sizes!r}"
        )
    if config.demo_ratio > 0 and config.demo_episodes == 0:
        errors.append(f"--demo-ratio {config.demo_ratio!r} needs --demo-episodes > 0")
    if a.dropped_atoms_per_critic >= a.num_quantiles:
        errors.append(
            f"--algo.dropped-atoms-per-critic {a.dropped_atoms_per_critic} must be below "
            f"--algo.num-quantiles {a.num_quantiles}"
        )
    if errors:
        raise ValueError("; ".join(errors))
