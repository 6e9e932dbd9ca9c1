"""The on-policy loop: collect a rollout, update on it for some epochs, evaluate, log, checkpoint.

For algorithms with ``on_policy = True`` (hyppo); `hybrid_agents.training.off_policy.train`
hands them here. Beyond the Algorithm interface the loop needs `explore(obs)` (a_d, the raw
a_c, the joint log-probability and V(s)), `value(obs)` and `update(rollout)`, which runs all
epochs of one rollout. The run folder, logging, evaluation, best.pt/last.pt, the lock and
interrupts are the off-policy loop's (`hybrid_agents.training.run`).

Each rollout is `algo.rollout_steps` vector steps (the last one is cut to end at
`total_env_steps`). A time-limit truncation bootstraps with V of the real final observation
(`step.next_obs`); a termination does not. Observations are normalised with the running
statistics of the step they were collected in, and those statistics are updated with every
observation, as in the off-policy loop. Logging, evaluation and periodic checkpoints happen
after an update, when the rollout passed their interval.

Off-policy settings do not apply: --demo-episodes and --demo-ratio are refused; --buffer-size,
--batch-size, --learning-starts, --replay-ratio and --save-buffer are ignored with a warning
when they differ from their defaults (the minibatch is rollout_steps * num_envs /
num_minibatches).

Resuming: rerunning the command with a run folder that holds checkpoints/last.pt continues
from it (networks, optimiser, normaliser, counters, the algorithm's and the global RNG). An
interrupt in the middle of a rollout saves at the current step and drops the partial rollout;
the envs are reset with seed + env steps. A resumed run is not bit-identical to an
uninterrupted one.
"""

from __future__ import annotations

import math
import time
import warnings
from collections import deque
from dataclasses import dataclass, field, fields
from typing import Any

import torch

from hybrid_agents.algorithms import get_algorithm
from hybrid_agents.training.config import TrainConfig
from hybrid_agents.training.presets import task_defaults
from hybrid_agents.training.rollout_buffer import RolloutBuffer
from hybrid_agents.training.run import (
    Run,
    Window,
    periodic_work,
    progress_bar,
    show_progress,
    train_run,
)
from hybrid_agents.training.validation import validate_train_config

OFF_POLICY_FIELDS = ("buffer_size", "batch_size", "learning_starts", "replay_ratio", "save_buffer")
"""TrainConfig fields the on-policy loop does not read."""
REFUSED_FIELDS = ("demo_episodes", "demo_ratio")
"""TrainConfig fields that would change what an on-policy run learns from: refused."""


def train(config: TrainConfig) -> dict[str, Any]:
    """Train (or resume) one on-policy run; returns a summary with the last evaluation's metrics."""
    validate_on_policy_config(config)
    return train_run(config, _Run, _loop)


def validate_on_policy_config(config: TrainConfig) -> None:
    """Raise ValueError for an off-policy algorithm or demonstrations; warn about the
    off-policy settings that are set but ignored."""
    validate_train_config(config)
    if not getattr(get_algorithm(config.algorithm), "on_policy", False):
        raise ValueError(f"{config.algorithm} is off-policy; train it with the off-policy loop")
    # Set but ignored means: other than the defaults the run started from (its task's preset).
    preset = task_defaults(config.env_id, config.preset)
    defaults = {f.name: getattr(preset, f.name) for f in fields(TrainConfig)}
    flag = {name: "--" + name.replace("_", "-") for name in defaults}
    refused = [f"{flag[n]} {getattr(config, n)!r}" for n in REFUSED_FIELDS if getattr(config, n)]
    if refused:
        raise ValueError(
            f"{config.algorithm} is on-policy and learns from its own rollouts only: "
            f"{', '.join(refused)} cannot be used"
        )
    rollout = config.algo.rollout_steps * config.num_envs
    if config.algo.num_minibatches > rollout:
        raise ValueError(
            f"--algo.num-minibatches {config.algo.num_minibatches} exceeds the rollout of "
            f"{rollout} transitions (--algo.rollout-steps x --num-envs)"
        )
    ignored = [n for n in OFF_POLICY_FIELDS if getattr(config, n) != defaults[n]]
    if ignored:
        warnings.warn(
            f"{config.algorithm} is on-policy: ignoring "
            + ", ".join(f"{flag[n]} {getattr(config, n)!r}" for n in ignored)
            + f" (its minibatch is {rollout // config.algo.num_minibatches} transitions)",
            stacklevel=2,
        )


@dataclass
class _Run(Run):
    """The shared run state plus the rollout storage."""

    rollout: RolloutBuffer = field(init=False)

    def __post_init__(self) -> None:
        envs = self.envs
        self.rollout = RolloutBuffer(
            self.config.algo.rollout_steps, envs.num_envs, envs.obs_dim,
            envs.spec.continuous_dim, self.device,
        )  # fmt: skip

    def restore(self, checkpoint: dict[str, Any]) -> None:
        super().restore(checkpoint)
        print(f"Resuming {self.run_dir} at env step {self.counters['env_steps']}")


def _loop(run: _Run) -> None:
    config, counters, envs, agent = run.config, run.counters, run.envs, run.agent
    algorithm, normalizer = agent.algorithm, agent.normalizer
    obs = envs.reset(seed=config.seed + counters["env_steps"])
    # Without normalisation the statistics stay empty, which makes normalize() the identity.
    if config.normalize_observations:
        normalizer.update(obs)
    recent_success: deque[float] = deque(maxlen=100)
    window = Window()
    progress = progress_bar(config, counters["env_steps"])

    while counters["env_steps"] < config.total_env_steps:
        before = counters["env_steps"]
        left = math.ceil((config.total_env_steps - before) / envs.num_envs)
        for _ in range(min(config.algo.rollout_steps, left)):
            # collect
            norm_obs = normalizer.normalize(obs)
            policy = algorithm.explore(norm_obs)
            started = time.perf_counter()
            step = envs.step(policy.a_d, policy.a_c.clamp(-1.0, 1.0))
            window.env_seconds += time.perf_counter() - started
            bootstrap = step.truncated & ~step.terminated
            final_value = torch.zeros_like(step.reward)
            if bootstrap.any():
                final_value[bootstrap] = algorithm.value(
                    normalizer.normalize(step.next_obs[bootstrap])
                )
            run.rollout.add(
                norm_obs, policy.a_d, policy.a_c, policy.log_prob, policy.value, step.reward,
                step.terminated, step.truncated, final_value,
            )  # fmt: skip
            done = step.terminated | step.truncated
            if config.normalize_observations:
                normalizer.update(torch.cat([step.next_obs, step.obs[done]]))
            obs = step.obs
            counters["env_steps"] += envs.num_envs
            counters["episodes"] += len(step.episodes)
            window.steps += envs.num_envs
            window.episodes += step.episodes
            recent_success.extend(float(e.success) for e in step.episodes if e.success is not None)
            if progress is not None:
                show_progress(progress, envs.num_envs, counters, step.episodes, recent_success)

        # update: every epoch of this rollout
        updates_before = algorithm.num_updates
        started = time.perf_counter()
        last_value = algorithm.value(normalizer.normalize(obs))
        for name, value in algorithm.update(run.rollout.samples(last_value)).items():
            window.losses.setdefault(name, []).append(value)
        window.update_seconds += time.perf_counter() - started
        counters["updates"] += algorithm.num_updates - updates_before
        window.updates += algorithm.num_updates - updates_before

        window = periodic_work(run, window, before)
    if progress is not None:
        progress.close()
