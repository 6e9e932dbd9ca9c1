"""The shared off-policy loop: collect, store, sample, update, evaluate, log, checkpoint.

Every off-policy algorithm in `hybrid_agents.algorithms` runs through `train`; the loop
knows nothing about any of them beyond `act`, `update`, `predict_q` and `state_dict`.
An on-policy algorithm (class attribute ``on_policy``, e.g. hyppo) is handed to
`hybrid_agents.training.on_policy.train`, so every caller of `train` can run any algorithm.
It reads top to bottom as `train` -> `hybrid_agents.training.run.train_run` (open the run,
resume, lock, log, evaluate and save: the parts both loops share) -> `_Run.restore`
(resume) -> `_loop` (collect and update).

Resuming: calling `train` with a run folder that holds checkpoints/last.pt continues from
it. Restored: models, target networks, optimisers, the observation normaliser, the step /
episode / update counters, the algorithm's noise RNG, the replay-sampling RNG and the
global torch RNG, and the replay buffer when the run saved it (`save_buffer`). Not
restored: the envs' internal state (episodes in progress are lost; the envs are reset with
seed + env steps) and, without a saved buffer, the buffer (it is refilled by the current
policy for `learning_starts` steps before updates resume). A resumed run is therefore
not bit-identical to an uninterrupted one.

Interrupting: Ctrl-C (SIGINT) or SIGTERM writes checkpoints/last.pt at the current step and
returns cleanly (the summary says ``interrupted``), so rerunning the command resumes there.
"""

from __future__ import annotations

import time
from collections import deque
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import torch

from hybrid_agents.algorithms import ALGORITHMS
from hybrid_agents.envs.vector import build_env_kwargs
from hybrid_agents.training import on_policy
from hybrid_agents.training.agent import Agent
from hybrid_agents.training.buffer import ReplayBuffer, ReplayBufferSamples
from hybrid_agents.training.checkpoint import (
    BUFFER_FILE,
    LAST_CHECKPOINT,
    CheckpointError,
    atomic_torch_save,
)
from hybrid_agents.training.config import TrainConfig
from hybrid_agents.training.demos import collect_demonstrations, mixed_batch
from hybrid_agents.training.episode_returns import RecentReturns
from hybrid_agents.training.run import (
    Run,
    Window,
    crossed,
    periodic_work,
    progress_bar,
    show_progress,
    train_run,
)


def train(config: TrainConfig) -> dict[str, Any]:
    """Train (or resume) one run; returns a summary with the last evaluation's metrics."""
    algorithm = ALGORITHMS.get(config.algorithm)  # an unknown name fails in the run's opening
    if algorithm is not None and getattr(algorithm, "on_policy", False):
        return on_policy.train(config)
    return train_run(config, _Run, _loop, before_loop=_add_demonstrations)


# -- the run's state --------------------------------------------------------------------------


@dataclass
class _Run(Run):
    """The shared run state plus the replay buffer and its sampler."""

    buffer: ReplayBuffer = field(init=False)
    sampler: torch.Generator = field(init=False)
    """One generator for the replay sampling and the warm-up actions."""
    min_buffer: int = field(init=False)
    demos: ReplayBuffer | None = None
    """The demonstrations' own buffer (``--demo-ratio`` > 0)."""

    def __post_init__(self) -> None:
        config, envs = self.config, self.envs
        self.buffer = ReplayBuffer(
            config.buffer_size, envs.obs_dim, envs.spec.continuous_dim, envs.spec.num_modes,
            self.device,
        )  # fmt: skip
        self.sampler = torch.Generator(self.device).manual_seed(config.seed + 1)
        self.min_buffer = config.batch_size

    def restore(self, checkpoint: dict[str, Any]) -> None:
        """Continue from a checkpoint: agent, counters, RNGs and (if saved) the replay buffer."""
        config = self.config
        super().restore(checkpoint)
        self.sampler.set_state(checkpoint["rng"]["sampler"])
        buffer_path = self.checkpoint_dir / BUFFER_FILE
        saved_buffer = None
        if buffer_path.exists():
            try:
                saved_buffer = torch.load(buffer_path, map_location=self.device, weights_only=True)
            except Exception as err:
                raise CheckpointError(
                    f"{buffer_path} is not a readable replay buffer: {err}"
                ) from None
        if saved_buffer is not None and saved_buffer.get("env_steps") == self.counters["env_steps"]:
            self.buffer.load_state_dict(saved_buffer["buffer"])
        else:
            self.min_buffer = max(
                config.batch_size, min(config.learning_starts, config.buffer_size)
            )
        print(
            f"Resuming {self.run_dir} at env step {self.counters['env_steps']} "
            f"(replay buffer {'restored' if len(self.buffer) else 'refilled'})"
        )

    def rng_states(self) -> dict[str, Any]:
        return super().rng_states() | {"sampler": self.sampler.get_state()}

    def save(self, path: Path) -> None:
        super().save(path)
        if self.config.save_buffer and path.name == LAST_CHECKPOINT:
            atomic_torch_save(
                {"env_steps": self.counters["env_steps"], "buffer": self.buffer.state_dict()},
                self.checkpoint_dir / BUFFER_FILE,
            )


def _add_demonstrations(run: _Run) -> None:
    config = run.config
    if config.demo_episodes <= 0:
        return
    if config.demo_ratio == 0 and run.checkpoint is not None and len(run.buffer):
        # A restored replay buffer holds them already (its first rows, unless a full buffer
        # has overwritten them, as it would have without the stop): adding them again would
        # put a second copy of every demonstration in the buffer.
        print("Demonstrations: in the restored replay buffer already")
        return
    observe = (
        run.agent.normalizer.update
        if config.normalize_observations and run.checkpoint is None
        else None
    )
    stats, demo = collect_demonstrations(
        config.env_id, build_env_kwargs(config.robot, config.object_split, config.env_kwargs),
        config.demo_episodes, config.seed, config.max_episode_steps, observe,
    )  # fmt: skip
    target = run.buffer
    if config.demo_ratio > 0:  # a buffer of their own, exactly their size
        target = run.demos = ReplayBuffer(
            stats.transitions, run.envs.obs_dim, run.envs.spec.continuous_dim,
            run.envs.spec.num_modes, run.device,
        )  # fmt: skip
    target.add(
        demo.observations, demo.actions_continuous, demo.actions_discrete,
        demo.rewards, demo.next_observations, demo.terminations,
    )  # fmt: skip
    print(
        f"Demonstrations: {stats.episodes} scripted-expert episodes, {stats.transitions} transitions, "
        f"success {stats.success_rate:.0%}"
    )
    run.logger.log(
        run.counters["env_steps"],
        {"demos/success_rate": stats.success_rate, "demos/transitions": stats.transitions},
    )


# -- the parts of the loop ----------------------------------------------------------------------


def _normalized(batch: ReplayBufferSamples, agent: Agent) -> ReplayBufferSamples:
    return batch._replace(
        observations=agent.normalizer.normalize(batch.observations),
        next_observations=agent.normalizer.normalize(batch.next_observations),
    )


def _exploration_action(
    run: _Run, obs: torch.Tensor
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor | None]:
    """Uniformly random actions during the warm-up, the exploring policy after it, with the
    discrete output the mode came from where the algorithm records one (None: one-hot)."""
    envs, device, algorithm = run.envs, run.device, run.agent.algorithm
    if run.counters["env_steps"] >= run.config.learning_starts:
        norm = run.agent.normalizer.normalize(obs)
        recorded = getattr(algorithm, "act_with_mode_inputs", None)
        return recorded(norm) if recorded is not None else (*algorithm.act(norm), None)
    n = envs.num_envs
    a_d = torch.randint(envs.spec.num_modes, (n,), generator=run.sampler, device=device)
    a_c = (
        torch.rand((n, envs.spec.continuous_dim), generator=run.sampler, device=device) * 2.0 - 1.0
    )
    warmup = getattr(algorithm, "warmup_mode_inputs", None)
    return a_d, a_c, (warmup(a_d) if warmup is not None else None)


def _loop(run: _Run) -> None:
    config, counters, envs, agent = run.config, run.counters, run.envs, run.agent
    obs = envs.reset(seed=config.seed + counters["env_steps"])
    # Without normalisation the statistics stay empty, which makes normalize() the identity.
    if config.normalize_observations:
        agent.normalizer.update(obs)
    recent_success: deque[float] = deque(maxlen=100)
    # Algorithms that steer by Monte-Carlo returns (HyACC) get the latest episodes' pairs.
    adapt = getattr(agent.algorithm, "adapt_beta", None)
    returns = (
        RecentReturns(envs.num_envs, config.algo.gamma, config.algo.acc_window) if adapt else None
    )
    # Held exploratory runs extended on an info flag (the Hybrid TD3 family; others have no runs).
    extend = getattr(agent.algorithm, "extend_holds", None)
    held = config.hold_extension_flag and config.algo.hold_extension_steps > 0
    extend = extend if held and config.algo.mode_hold_steps > 1 else None
    update_debt = 0.0
    window = Window()
    progress = progress_bar(config, counters["env_steps"])

    while counters["env_steps"] < config.total_env_steps:
        # collect
        a_d, a_c, mode_inputs = _exploration_action(run, obs)
        started = time.perf_counter()
        step = envs.step(a_d, a_c)
        window.env_seconds += time.perf_counter() - started
        run.buffer.add(obs, a_c, a_d, step.reward, step.next_obs, step.terminated, mode_inputs)
        done = step.terminated | step.truncated
        if returns is not None:
            returns.add(obs, a_c, a_d, step.reward, done)
        if config.normalize_observations:
            agent.normalizer.update(torch.cat([step.next_obs, step.obs[done]]))
        obs = step.obs
        if extend is not None:  # the flag is read from the first step on: a wrong key fails at once
            flag = envs.info_flag(config.hold_extension_flag)
            if counters["env_steps"] >= config.learning_starts:
                window.losses.setdefault("train/hold_extensions", []).append(extend(flag, done))
        before = counters["env_steps"]
        counters["env_steps"] += envs.num_envs
        counters["episodes"] += len(step.episodes)
        window.steps += envs.num_envs
        window.episodes += step.episodes
        recent_success.extend(float(e.success) for e in step.episodes if e.success is not None)

        # update: replay_ratio gradient steps per collected transition
        if counters["env_steps"] >= config.learning_starts and len(run.buffer) >= run.min_buffer:
            update_debt += envs.num_envs * config.replay_ratio
            started = time.perf_counter()
            while update_debt >= 1.0:
                raw = mixed_batch(
                    run.buffer, run.demos, config.batch_size, config.demo_ratio, run.sampler
                )
                batch = _normalized(raw, agent)
                for name, value in agent.algorithm.update(batch).items():
                    window.losses.setdefault(name, []).append(value)
                counters["updates"] += 1
                window.updates += 1
                update_debt -= 1.0
            window.update_seconds += time.perf_counter() - started

        if (
            returns is not None
            and len(returns)
            and counters["env_steps"] >= config.learning_starts
            and crossed(before, counters["env_steps"], config.algo.acc_update_interval)
        ):
            obs_g, a_c_g, a_d_g, g = returns.batch(run.device)
            stats = adapt(agent.normalizer.normalize(obs_g), a_c_g, a_d_g, g)
            for name, value in stats.items():
                window.losses.setdefault(name, []).append(value)
        if progress is not None:
            show_progress(progress, envs.num_envs, counters, step.episodes, recent_success)
        window = periodic_work(run, window, before, {"train/buffer_size": len(run.buffer)})
    if progress is not None:
        progress.close()
