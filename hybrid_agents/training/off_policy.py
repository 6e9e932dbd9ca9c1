"""The shared off-policy loop: collect, store, sample, update, evaluate, log, checkpoint.

Every off-policy algorithm in `hybrid_agents.algorithms` runs through `train`; the loop
knows nothing about any of them beyond `act`, `update`, `predict_q` and `state_dict`.
It reads top to bottom as `train` -> `_open_run` (everything that can fail on bad input,
before the run folder is touched) -> `_restore` (resume) -> `_loop` (collect and update)
with `_log_window`, `_evaluate` and `_save` as its parts.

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

import json
import math
import signal
import sys
import threading
import time
from collections import deque
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import torch

from hybrid_agents.analysis import episode_metrics, plots
from hybrid_agents.envs.vector import HybridVectorEnv, build_env_kwargs, make_vector_env
from hybrid_agents.training.agent import Agent, build_agent, load_agent_state
from hybrid_agents.training.buffer import ReplayBuffer, ReplayBufferSamples
from hybrid_agents.training.checkpoint import (
    BEST_CHECKPOINT,
    BUFFER_FILE,
    FORMAT_VERSION,
    LAST_CHECKPOINT,
    CheckpointError,
    atomic_torch_save,
    atomic_write_text,
    check_compatible,
    load_checkpoint,
    versions,
)
from hybrid_agents.training.config import (
    TrainConfig,
    default_run_name,
    matmul_precision,
    resolve_device,
)
from hybrid_agents.training.demos import collect_demonstrations, mixed_batch
from hybrid_agents.training.logger import CSV_NAME, MetricLogger
from hybrid_agents.training.rollouts import evaluate_policy
from hybrid_agents.training.run_lock import RunFolderLock
from hybrid_agents.training.validation import validate_train_config

EVAL_SEED_OFFSET = 10_000  # evaluation episodes use their own, fixed seeds
ENV_IDENTITY = ("env_id", "robot", "object_split", "env_kwargs", "max_episode_steps")
"""The config fields that say which env a run trains on (reward settings live in env_kwargs)."""


def env_identity_changes(
    saved: dict[str, Any], requested: dict[str, Any]
) -> dict[str, tuple[Any, Any]]:
    """Field -> (saved, requested) for every env-identity field that differs."""

    def norm(key: str, value: Any) -> Any:
        return json.loads(value) if key == "env_kwargs" and isinstance(value, str) else value

    return {
        key: (saved.get(key), requested.get(key))
        for key in ENV_IDENTITY
        if norm(key, saved.get(key)) != norm(key, requested.get(key))
    }


def train(config: TrainConfig) -> dict[str, Any]:
    """Train (or resume) one run; returns a summary with the last evaluation's metrics."""
    with matmul_precision(config.matmul_precision):
        run = _open_run(config)
        try:
            with RunFolderLock(run.run_dir), _interrupts_as_exceptions():
                _start_logging(run)
                _add_demonstrations(run)
                interrupted = False
                try:
                    _loop(run)
                    run.last_eval = _evaluate(run)
                except _Interrupted as stop:
                    interrupted = True
                    print(
                        f"{stop}: saved {run.checkpoint_dir / LAST_CHECKPOINT} at env step "
                        f"{run.counters['env_steps']}; run the same command again to resume"
                    )
                _save(run, run.checkpoint_dir / LAST_CHECKPOINT)
        finally:
            run.close()
    return {
        "run_dir": str(run.run_dir),
        "env_steps": run.counters["env_steps"],
        "updates": run.counters["updates"],
        "episodes": run.counters["episodes"],
        "interrupted": interrupted,
        **run.last_eval,
    }


# -- the run's state --------------------------------------------------------------------------


@dataclass
class _Run:
    config: TrainConfig
    device: torch.device
    run_dir: Path
    envs: HybridVectorEnv
    eval_envs: HybridVectorEnv
    agent: Agent
    buffer: ReplayBuffer
    sampler: torch.Generator
    """One generator for the replay sampling and the warm-up actions."""
    spaces: dict[str, Any]
    checkpoint: dict[str, Any] | None
    counters: dict[str, Any] = field(
        default_factory=lambda: {
            "env_steps": 0,
            "episodes": 0,
            "updates": 0,
            "best_score": -math.inf,
        }
    )
    min_buffer: int = 0
    demos: ReplayBuffer | None = None
    """The demonstrations' own buffer (``--demo-ratio`` > 0)."""
    logger: MetricLogger | None = None
    last_eval: dict[str, float] = field(default_factory=dict)

    @property
    def checkpoint_dir(self) -> Path:
        return self.run_dir / "checkpoints"

    def close(self) -> None:
        if self.logger is not None:
            self.logger.close()
        self.envs.close()
        self.eval_envs.close()


def _open_run(config: TrainConfig) -> _Run:
    """Everything that can fail on bad input fails here, before the run folder is touched."""
    validate_train_config(config)
    device = resolve_device(config.device)
    env_kwargs = build_env_kwargs(config.robot, config.object_split, config.env_kwargs)
    run_dir = (
        Path(config.run_dir)
        if config.run_dir
        else Path(config.runs_root) / default_run_name(config)
    )
    last = run_dir / "checkpoints" / LAST_CHECKPOINT
    # Loaded on the CPU: RNG states must stay there; load_state_dict moves the rest.
    checkpoint = load_checkpoint(last, "cpu") if last.exists() else None
    if checkpoint is None and (run_dir / CSV_NAME).exists():
        raise CheckpointError(
            f"{run_dir} holds results ({CSV_NAME}) but no {LAST_CHECKPOINT} to resume from; "
            "choose another --run-dir or delete that folder yourself"
        )
    if checkpoint is not None:
        changed = env_identity_changes(checkpoint["config"], config.to_dict())
        if changed:
            raise CheckpointError(
                f"{checkpoint['path']} was trained on another env; a resume must not change "
                + ", ".join(f"{key} ({old!r} -> {new!r})" for key, (old, new) in changed.items())
            )
    env_args = dict(
        env_kwargs=env_kwargs,
        device=device,
        sim_backend=config.sim_backend,
        vectorization=config.vectorization,
        max_episode_steps=config.max_episode_steps,
    )
    envs = make_vector_env(config.env_id, config.num_envs, **env_args)
    eval_envs = make_vector_env(config.env_id, config.num_eval_envs, **env_args)
    spaces = {"obs_dim": envs.obs_dim, "action": envs.spec.describe()}
    try:
        if checkpoint is not None:
            check_compatible(checkpoint, config.algorithm, spaces)
        threads = config.torch_threads
        if threads is None and device.type == "cpu":
            threads = 1
        if threads is not None:
            torch.set_num_threads(threads)
        torch.manual_seed(config.seed)
        agent = build_agent(config, envs.obs_dim, envs.spec, device, config.seed)
        if config.torch_compile:
            agent.algorithm.compile()
    except Exception:
        envs.close()
        eval_envs.close()
        raise
    run = _Run(
        config=config, device=device, run_dir=run_dir, envs=envs, eval_envs=eval_envs, agent=agent,
        buffer=ReplayBuffer(config.buffer_size, envs.obs_dim, envs.spec.continuous_dim, device),
        sampler=torch.Generator(device).manual_seed(config.seed + 1), spaces=spaces,
        checkpoint=checkpoint, min_buffer=config.batch_size,
    )  # fmt: skip
    if checkpoint is not None:
        try:
            _restore(run, checkpoint)
        except Exception:
            run.close()
            raise
    return run


def _restore(run: _Run, checkpoint: dict[str, Any]) -> None:
    """Continue from a checkpoint: agent, counters, RNGs and (if saved) the replay buffer."""
    config = run.config
    load_agent_state(run.agent, checkpoint)
    run.counters.update(checkpoint["counters"])
    torch.set_rng_state(checkpoint["rng"]["torch"])
    run.sampler.set_state(checkpoint["rng"]["sampler"])
    buffer_path = run.checkpoint_dir / BUFFER_FILE
    saved_buffer = None
    if buffer_path.exists():
        try:
            saved_buffer = torch.load(buffer_path, map_location=run.device, weights_only=True)
        except Exception as err:
            raise CheckpointError(f"{buffer_path} is not a readable replay buffer: {err}") from None
    if saved_buffer is not None and saved_buffer.get("env_steps") == run.counters["env_steps"]:
        run.buffer.load_state_dict(saved_buffer["buffer"])
    else:
        run.min_buffer = max(config.batch_size, min(config.learning_starts, config.buffer_size))
    print(
        f"Resuming {run.run_dir} at env step {run.counters['env_steps']} "
        f"(replay buffer {'restored' if len(run.buffer) else 'refilled'})"
    )


def _add_demonstrations(run: _Run) -> None:
    config = run.config
    if config.demo_episodes <= 0:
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
            stats.transitions, run.envs.obs_dim, run.envs.spec.continuous_dim, run.device
        )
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


def _start_logging(run: _Run) -> None:
    config = run.config
    run.run_dir.mkdir(parents=True, exist_ok=True)
    resumed = run.checkpoint is not None
    name = f"config_resume_{run.counters['env_steps']}.json" if resumed else "config.json"
    atomic_write_text(run.run_dir / name, json.dumps(config.to_dict(), indent=2) + "\n")
    # Rows after the restored step go (they belong to the part of the run that was lost).
    run.logger = MetricLogger(
        run.run_dir, tensorboard=config.tensorboard, resume_step=run.counters["env_steps"]
    )
    if not resumed:
        run.logger.log_text("config", "```\n" + json.dumps(config.to_dict(), indent=2) + "\n```")


# -- the parts of the loop ----------------------------------------------------------------------


def _save(run: _Run, path: Path) -> None:
    config, agent = run.config, run.agent
    payload = {
        "format_version": FORMAT_VERSION,
        "algorithm": config.algorithm,
        "config": config.to_dict(),
        "algorithm_state": agent.algorithm.state_dict(),
        "normalizer": agent.normalizer.state_dict(),
        "counters": dict(run.counters),
        "rng": {"torch": torch.get_rng_state(), "sampler": run.sampler.get_state()},
        "spaces": run.spaces,
        "versions": versions(),
    }
    atomic_torch_save(payload, path)
    if config.save_buffer and path.name == LAST_CHECKPOINT:
        atomic_torch_save(
            {"env_steps": run.counters["env_steps"], "buffer": run.buffer.state_dict()},
            run.checkpoint_dir / BUFFER_FILE,
        )


def _evaluate(run: _Run) -> dict[str, float]:
    """Deterministic evaluation; keeps best.pt; logs and plots."""
    config, counters = run.config, run.counters
    started = time.perf_counter()
    result = evaluate_policy(
        run.agent.algorithm,
        run.agent.normalizer,
        run.eval_envs,
        config.eval_episodes,
        config.seed + EVAL_SEED_OFFSET,
        config.algo.gamma,
        config.bias_tail_tolerance,
    )
    metrics = result.to_metrics()
    score = result.success_rate if result.success_rate is not None else result.mean_return
    if score > counters["best_score"]:
        counters["best_score"] = float(score)
        _save(run, run.checkpoint_dir / BEST_CHECKPOINT)
    # Evaluation time, so that training throughput can be told apart from it.
    metrics["time/eval_seconds"] = time.perf_counter() - started
    run.logger.log(counters["env_steps"], metrics)
    plots.plot_run(run.run_dir)  # after logging: the plots read this evaluation from the CSV
    return metrics


@dataclass
class _Window:
    """What the loop gathers between two log lines."""

    started: float = field(default_factory=time.perf_counter)
    steps: int = 0
    updates: int = 0
    episodes: list[Any] = field(default_factory=list)
    losses: dict[str, list[float]] = field(default_factory=dict)


def _log_window(run: _Run, window: _Window) -> None:
    elapsed = time.perf_counter() - window.started
    metrics = {
        "time/env_steps_per_s": window.steps / elapsed,
        "time/updates_per_s": window.updates / elapsed,
        "train/episodes": run.counters["episodes"],
        "train/updates": run.counters["updates"],
        "train/buffer_size": len(run.buffer),
    }
    episodes = window.episodes
    if episodes:
        metrics["train/episode_return"] = sum(e.episode_return for e in episodes) / len(episodes)
        metrics["train/episode_length"] = sum(e.length for e in episodes) / len(episodes)
        successes = [e.success for e in episodes if e.success is not None]
        if successes:
            metrics["train/success_rate"] = sum(successes) / len(successes)
        metrics |= episode_metrics.summary_metrics(episodes, "train/")
    metrics |= {name: sum(values) / len(values) for name, values in window.losses.items()}
    run.logger.log(run.counters["env_steps"], metrics)


def _normalized(batch: ReplayBufferSamples, agent: Agent) -> ReplayBufferSamples:
    return batch._replace(
        observations=agent.normalizer.normalize(batch.observations),
        next_observations=agent.normalizer.normalize(batch.next_observations),
    )


def _exploration_action(run: _Run, obs: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """Uniformly random actions during the warm-up, the exploring policy after it."""
    envs, device = run.envs, run.device
    if run.counters["env_steps"] >= run.config.learning_starts:
        return run.agent.algorithm.act(run.agent.normalizer.normalize(obs))
    n = envs.num_envs
    a_d = torch.randint(envs.spec.num_modes, (n,), generator=run.sampler, device=device)
    a_c = (
        torch.rand((n, envs.spec.continuous_dim), generator=run.sampler, device=device) * 2.0 - 1.0
    )
    return a_d, a_c


def _crossed(before: int, after: int, interval: int) -> bool:
    return interval > 0 and after // interval > before // interval


def _loop(run: _Run) -> None:
    config, counters, envs, agent = run.config, run.counters, run.envs, run.agent
    obs = envs.reset(seed=config.seed + counters["env_steps"])
    # Without normalisation the statistics stay empty, which makes normalize() the identity.
    if config.normalize_observations:
        agent.normalizer.update(obs)
    recent_success: deque[float] = deque(maxlen=100)
    update_debt = 0.0
    window = _Window()
    progress = _progress_bar(config, counters["env_steps"])

    while counters["env_steps"] < config.total_env_steps:
        # collect
        a_d, a_c = _exploration_action(run, obs)
        step = envs.step(a_d, a_c)
        run.buffer.add(obs, a_c, a_d, step.reward, step.next_obs, step.terminated)
        done = step.terminated | step.truncated
        if config.normalize_observations:
            agent.normalizer.update(torch.cat([step.next_obs, step.obs[done]]))
        obs = step.obs
        before = counters["env_steps"]
        counters["env_steps"] += envs.num_envs
        counters["episodes"] += len(step.episodes)
        window.steps += envs.num_envs
        window.episodes += step.episodes
        recent_success.extend(float(e.success) for e in step.episodes if e.success is not None)

        # update: replay_ratio gradient steps per collected transition
        if counters["env_steps"] >= config.learning_starts and len(run.buffer) >= run.min_buffer:
            update_debt += envs.num_envs * config.replay_ratio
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

        if progress is not None:
            _show_progress(progress, envs.num_envs, counters, step.episodes, recent_success)
        if _crossed(before, counters["env_steps"], config.log_interval):
            _log_window(run, window)
            window = _Window()
        if (
            _crossed(before, counters["env_steps"], config.eval_interval)
            and counters["env_steps"] < config.total_env_steps
        ):
            run.last_eval = _evaluate(run)
        if _crossed(before, counters["env_steps"], config.checkpoint_interval):
            _save(run, run.checkpoint_dir / LAST_CHECKPOINT)
    if progress is not None:
        progress.close()


# -- progress and interrupts --------------------------------------------------------------------


def _progress_bar(config: TrainConfig, initial: int):
    if not config.progress_bar:
        return None
    from tqdm import tqdm

    # Off a terminal (CI logs, a redirected make demo) a line every 30 s instead of thousands
    # of carriage-return updates.
    interactive = sys.stderr.isatty()
    return tqdm(
        total=config.total_env_steps, initial=initial, unit="step", dynamic_ncols=interactive,
        mininterval=0.1 if interactive else 30.0, ascii=not interactive,
    )  # fmt: skip


def _show_progress(
    progress, num_envs: int, counters: dict, episodes: list, recent_success: deque
) -> None:
    progress.update(num_envs)
    if episodes:
        postfix = {"episodes": counters["episodes"], "return": f"{episodes[-1].episode_return:.2f}"}
        if recent_success:
            postfix["success"] = f"{sum(recent_success) / len(recent_success):.2f}"
        progress.set_postfix(postfix, refresh=False)


class _Interrupted(Exception):
    """SIGINT or SIGTERM arrived during training."""


@contextmanager
def _interrupts_as_exceptions() -> Iterator[None]:
    """Turn SIGINT and SIGTERM into `_Interrupted` while training (main thread only)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def handler(signum, _frame):
        raise _Interrupted(signal.Signals(signum).name)

    previous = {sig: signal.signal(sig, handler) for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield
    finally:
        for sig, old in previous.items():
            signal.signal(sig, old)
