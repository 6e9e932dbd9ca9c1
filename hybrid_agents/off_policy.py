"""The shared off-policy loop: collect, store, sample, update, evaluate, log, checkpoint.

Every off-policy algorithm in `hybrid_agents.algorithms` runs through `train`; the loop
knows nothing about any of them beyond `act`, `update`, `predict_q` and `state_dict`.

Resuming: calling `train` with a run folder that holds checkpoints/last.pt continues from
it. Restored: models, target networks, optimisers, the observation normaliser, the step /
episode / update counters, the algorithm's noise RNG, the replay-sampling RNG and the
global torch RNG, and the replay buffer when the run saved it (`save_buffer`). Not
restored: the envs' internal state (episodes in progress are lost; the envs are reset with
seed + env steps) and, without a saved buffer, the buffer (it is refilled by the current
policy for `learning_starts` steps before updates resume). A resumed run is therefore
not bit-identical to an uninterrupted one.
"""

from __future__ import annotations

import json
import math
import time
from collections import deque
from pathlib import Path
from typing import Any

import torch

from hybrid_agents import episode_metrics, plots
from hybrid_agents.algorithms import get_algorithm
from hybrid_agents.buffer import ReplayBuffer, ReplayBufferSamples
from hybrid_agents.checkpoint import (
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
from hybrid_agents.config import TrainConfig, default_run_name, matmul_precision, resolve_device
from hybrid_agents.envs import build_env_kwargs, make_vector_env
from hybrid_agents.evaluation import evaluate_policy
from hybrid_agents.logger import MetricLogger
from hybrid_agents.normalizer import RunningNormalizer

EVAL_SEED_OFFSET = 10_000  # evaluation episodes use their own, fixed seeds


def _crossed(before: int, after: int, interval: int) -> bool:
    return interval > 0 and after // interval > before // interval


def _normalized(batch: ReplayBufferSamples, normalizer: RunningNormalizer) -> ReplayBufferSamples:
    return batch._replace(
        observations=normalizer.normalize(batch.observations),
        next_observations=normalizer.normalize(batch.next_observations),
    )


def train(config: TrainConfig) -> dict[str, Any]:
    """Train (or resume) one run; returns a summary with the last evaluation's metrics."""
    with matmul_precision(config.matmul_precision):
        return _train(config)


def _train(config: TrainConfig) -> dict[str, Any]:
    # -- everything that can fail on bad input fails here, before the run folder is touched
    device = resolve_device(config.device)
    algorithm_cls = get_algorithm(config.algorithm)
    env_kwargs = build_env_kwargs(config.robot, config.object_split, config.env_kwargs)
    run_dir = (
        Path(config.run_dir)
        if config.run_dir
        else Path(config.runs_root) / default_run_name(config)
    )
    checkpoint_dir = run_dir / "checkpoints"
    # Loaded on the CPU: RNG states must stay there; load_state_dict moves the rest.
    checkpoint = (
        load_checkpoint(checkpoint_dir / LAST_CHECKPOINT, "cpu")
        if (checkpoint_dir / LAST_CHECKPOINT).exists()
        else None
    )
    if checkpoint is not None and checkpoint["config"]["env_id"] != config.env_id:
        raise CheckpointError(
            f"{checkpoint['path']} belongs to env {checkpoint['config']['env_id']!r}, not {config.env_id!r}"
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
    if checkpoint is not None:
        check_compatible(checkpoint, config.algorithm, spaces)

    # -- build the agent, then restore it when resuming
    threads = (
        config.torch_threads
        if config.torch_threads is not None
        else (1 if device.type == "cpu" else None)
    )
    if threads is not None:
        torch.set_num_threads(threads)
    torch.manual_seed(config.seed)
    # One generator for the replay sampling and the warm-up actions.
    sampler = torch.Generator(device).manual_seed(config.seed + 1)
    algorithm = algorithm_cls(envs.obs_dim, envs.spec, config.algo, device, config.seed)
    if config.torch_compile:
        algorithm.compile()
    normalizer = RunningNormalizer(
        envs.obs_dim, clip=config.obs_clip, std_floor=config.obs_std_floor, device=device
    )
    buffer = ReplayBuffer(config.buffer_size, envs.obs_dim, envs.spec.continuous_dim, device)
    counters = {"env_steps": 0, "episodes": 0, "updates": 0, "best_score": -math.inf}
    min_buffer = config.batch_size
    if checkpoint is not None:
        try:
            algorithm.load_state_dict(checkpoint["algorithm_state"])
            normalizer.load_state_dict(checkpoint["normalizer"])
        except (RuntimeError, KeyError, ValueError) as err:  # e.g. other --algo.hidden-sizes
            raise CheckpointError(
                f"{checkpoint['path']} does not fit the requested networks: {err}"
            ) from None
        counters.update(checkpoint["counters"])
        torch.set_rng_state(checkpoint["rng"]["torch"])
        sampler.set_state(checkpoint["rng"]["sampler"])
        buffer_path = checkpoint_dir / BUFFER_FILE
        saved_buffer = None
        if buffer_path.exists():
            try:
                saved_buffer = torch.load(buffer_path, map_location=device, weights_only=True)
            except Exception as err:
                raise CheckpointError(
                    f"{buffer_path} is not a readable replay buffer: {err}"
                ) from None
        if saved_buffer is not None and saved_buffer.get("env_steps") == counters["env_steps"]:
            buffer.load_state_dict(saved_buffer["buffer"])
        else:
            min_buffer = max(config.batch_size, min(config.learning_starts, config.buffer_size))
        print(
            f"Resuming {run_dir} at env step {counters['env_steps']} (replay buffer {'restored' if len(buffer) else 'refilled'})"
        )

    run_dir.mkdir(parents=True, exist_ok=True)
    config_name = (
        "config.json" if checkpoint is None else f"config_resume_{counters['env_steps']}.json"
    )
    atomic_write_text(run_dir / config_name, json.dumps(config.to_dict(), indent=2) + "\n")
    # Rows after the restored step (or every row, when a run without checkpoint restarts) go.
    logger = MetricLogger(
        run_dir, tensorboard=config.tensorboard, resume_step=counters["env_steps"]
    )
    if checkpoint is None:
        logger.log_text("config", "```\n" + json.dumps(config.to_dict(), indent=2) + "\n```")

    def save(path: Path) -> None:
        payload = {
            "format_version": FORMAT_VERSION,
            "algorithm": config.algorithm,
            "config": config.to_dict(),
            "algorithm_state": algorithm.state_dict(),
            "normalizer": normalizer.state_dict(),
            "counters": dict(counters),
            "rng": {"torch": torch.get_rng_state(), "sampler": sampler.get_state()},
            "spaces": spaces,
            "versions": versions(),
        }
        atomic_torch_save(payload, path)
        if config.save_buffer and path.name == LAST_CHECKPOINT:
            atomic_torch_save(
                {"env_steps": counters["env_steps"], "buffer": buffer.state_dict()},
                checkpoint_dir / BUFFER_FILE,
            )

    def evaluate() -> dict[str, float]:
        started = time.perf_counter()
        result = evaluate_policy(
            algorithm,
            normalizer,
            eval_envs,
            config.eval_episodes,
            config.seed + EVAL_SEED_OFFSET,
            config.algo.gamma,
            config.bias_tail_tolerance,
        )
        metrics = result.to_metrics()
        score = result.success_rate if result.success_rate is not None else result.mean_return
        if score > counters["best_score"]:
            counters["best_score"] = float(score)
            save(checkpoint_dir / BEST_CHECKPOINT)
        # Evaluation time, so that training throughput can be told apart from it.
        metrics["time/eval_seconds"] = time.perf_counter() - started
        logger.log(counters["env_steps"], metrics)
        plots.plot_run(run_dir)  # after logging: the plots read this evaluation from the CSV
        return metrics

    # -- the loop
    num_envs, num_modes = envs.num_envs, envs.spec.num_modes
    obs = envs.reset(seed=config.seed + counters["env_steps"])
    # Without normalisation the statistics stay empty, which makes normalize() the identity.
    if config.normalize_observations:
        normalizer.update(obs)
    recent_success: deque[float] = deque(maxlen=100)
    pending_episodes: list[Any] = []
    pending_losses: dict[str, list[float]] = {}
    update_debt = 0.0
    last_eval: dict[str, float] = {}
    progress = None
    if config.progress_bar:
        from tqdm import tqdm

        progress = tqdm(
            total=config.total_env_steps,
            initial=counters["env_steps"],
            unit="step",
            dynamic_ncols=True,
        )
    interval_start, interval_steps, interval_updates = time.perf_counter(), 0, 0

    while counters["env_steps"] < config.total_env_steps:
        if counters["env_steps"] < config.learning_starts:
            a_d = torch.randint(num_modes, (num_envs,), generator=sampler, device=device)
            a_c = (
                torch.rand((num_envs, envs.spec.continuous_dim), generator=sampler, device=device)
                * 2.0
                - 1.0
            )
        else:
            a_d, a_c = algorithm.act(normalizer.normalize(obs))
        step = envs.step(a_d, a_c)
        buffer.add(obs, a_c, a_d, step.reward, step.next_obs, step.terminated)
        done = step.terminated | step.truncated
        if config.normalize_observations:
            normalizer.update(torch.cat([step.next_obs, step.obs[done]]))
        obs = step.obs
        before = counters["env_steps"]
        counters["env_steps"] += num_envs
        counters["episodes"] += len(step.episodes)
        pending_episodes += step.episodes
        recent_success.extend(float(e.success) for e in step.episodes if e.success is not None)

        if counters["env_steps"] >= config.learning_starts and len(buffer) >= min_buffer:
            update_debt += num_envs * config.replay_ratio
            while update_debt >= 1.0:
                batch = _normalized(buffer.sample(config.batch_size, sampler), normalizer)
                for name, value in algorithm.update(batch).items():
                    pending_losses.setdefault(name, []).append(value)
                counters["updates"] += 1
                interval_updates += 1
                update_debt -= 1.0
        interval_steps += num_envs

        if progress is not None:
            progress.update(num_envs)
            if step.episodes:
                postfix = {
                    "episodes": counters["episodes"],
                    "return": f"{step.episodes[-1].episode_return:.2f}",
                }
                if recent_success:
                    postfix["success"] = f"{sum(recent_success) / len(recent_success):.2f}"
                progress.set_postfix(postfix, refresh=False)

        if _crossed(before, counters["env_steps"], config.log_interval):
            elapsed = time.perf_counter() - interval_start
            metrics = {
                "time/env_steps_per_s": interval_steps / elapsed,
                "time/updates_per_s": interval_updates / elapsed,
                "train/episodes": counters["episodes"],
                "train/updates": counters["updates"],
                "train/buffer_size": len(buffer),
            }
            if pending_episodes:
                metrics["train/episode_return"] = sum(
                    e.episode_return for e in pending_episodes
                ) / len(pending_episodes)
                metrics["train/episode_length"] = sum(e.length for e in pending_episodes) / len(
                    pending_episodes
                )
                successes = [e.success for e in pending_episodes if e.success is not None]
                if successes:
                    metrics["train/success_rate"] = sum(successes) / len(successes)
                metrics |= episode_metrics.summary_metrics(pending_episodes, "train/")
            metrics |= {name: sum(values) / len(values) for name, values in pending_losses.items()}
            logger.log(counters["env_steps"], metrics)
            pending_episodes, pending_losses = [], {}
            interval_start, interval_steps, interval_updates = time.perf_counter(), 0, 0
        if (
            _crossed(before, counters["env_steps"], config.eval_interval)
            and counters["env_steps"] < config.total_env_steps
        ):
            last_eval = evaluate()
        if _crossed(before, counters["env_steps"], config.checkpoint_interval):
            save(checkpoint_dir / LAST_CHECKPOINT)

    if progress is not None:
        progress.close()
    last_eval = evaluate()
    save(checkpoint_dir / LAST_CHECKPOINT)
    logger.close()
    envs.close()
    eval_envs.close()
    return {
        "run_dir": str(run_dir),
        "env_steps": counters["env_steps"],
        "updates": counters["updates"],
        "episodes": counters["episodes"],
        **last_eval,
    }
