"""What the off-policy and the on-policy loop share: one run folder's life around the loop.

`train_run(config, run_type, loop)` is the skeleton of both loops' `train`: `open_run`
(everything that can fail on bad input, before the run folder is touched; resume from
checkpoints/last.pt) -> the run-folder lock -> `start_logging` -> the loop -> a final
`evaluate` -> checkpoints/last.pt. `Run` holds the state both loops have (envs, agent,
counters, logger); a loop's own state (a replay buffer and its sampler) lives in a subclass
that extends `restore`, `rng_states` and `save`. `evaluate` keeps checkpoints/best.pt,
`log_window` writes the train/ and time/ metrics of the steps since the last log line.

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
import warnings
from collections import deque
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TypeVar

import torch

from hybrid_agents.analysis import episode_metrics, plots
from hybrid_agents.envs.vector import (
    HybridVectorEnv,
    build_env_kwargs,
    make_vector_env,
    scoring_env_kwargs,
)
from hybrid_agents.training.agent import Agent, build_agent, load_agent_state
from hybrid_agents.training.checkpoint import (
    BEST_CHECKPOINT,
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


def warn_preset_switch(saved: dict[str, Any], config: TrainConfig) -> None:
    """A resume from another preset changes the settings the run learned with: say which."""
    saved_preset = saved.get("preset", "none")
    if saved_preset == config.preset:
        return
    requested = config.to_dict()
    skip = {"preset", "run_dir", "runs_root", "total_env_steps", "progress_bar", "algo"}
    changed = [k for k in requested if k not in skip and saved.get(k) != requested[k]]
    changed += [
        f"algo.{k}"
        for k, v in requested["algo"].items()
        if saved.get("algo", {}).get(k) != (list(v) if isinstance(v, tuple) else v)
    ]
    if changed:
        warnings.warn(
            f"resuming a run started from preset {saved_preset!r} with preset {config.preset!r}: "
            f"{', '.join(changed)} differ from the run's settings; add --preset {saved_preset} "
            "and the run's flags to keep them",
            stacklevel=2,
        )


# -- the run's state --------------------------------------------------------------------------


@dataclass
class Run:
    """The state of one training run that both loops have."""

    config: TrainConfig
    device: torch.device
    run_dir: Path
    envs: HybridVectorEnv
    eval_envs: HybridVectorEnv
    agent: Agent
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

    def restore(self, checkpoint: dict[str, Any]) -> None:
        """Continue from a checkpoint: the agent, the counters and the global torch RNG."""
        load_agent_state(self.agent, checkpoint)
        self.counters.update(checkpoint["counters"])
        torch.set_rng_state(checkpoint["rng"]["torch"])

    def rng_states(self) -> dict[str, Any]:
        """The RNG states a checkpoint keeps (a loop adds its own generators)."""
        return {"torch": torch.get_rng_state()}

    def save(self, path: Path) -> None:
        config, agent = self.config, self.agent
        payload = {
            "format_version": FORMAT_VERSION,
            "algorithm": config.algorithm,
            "config": config.to_dict(),
            "algorithm_state": agent.algorithm.state_dict(),
            "normalizer": agent.normalizer.state_dict(),
            "counters": dict(self.counters),
            "rng": self.rng_states(),
            "spaces": self.spaces,
            "versions": versions(),
        }
        atomic_torch_save(payload, path)


RunT = TypeVar("RunT", bound=Run)


def train_run(
    config: TrainConfig,
    run_type: type[RunT],
    loop: Callable[[RunT], None],
    before_loop: Callable[[RunT], None] | None = None,
) -> dict[str, Any]:
    """Train (or resume) one run with `loop`; returns a summary with the last evaluation's
    metrics. `before_loop` runs once the run folder is locked and logging (the demonstrations
    of the off-policy loop)."""
    with matmul_precision(config.matmul_precision):
        run = open_run(config, run_type)
        try:
            with RunFolderLock(run.run_dir), interrupts_as_exceptions():
                start_logging(run)
                if before_loop is not None:
                    before_loop(run)
                interrupted = False
                try:
                    loop(run)
                    run.last_eval = evaluate(run)
                except Interrupted as stop:
                    interrupted = True
                    print(
                        f"{stop}: saved {run.checkpoint_dir / LAST_CHECKPOINT} at env step "
                        f"{run.counters['env_steps']}; resume with the same command and "
                        f"--run-dir {run.run_dir}"
                    )
                run.save(run.checkpoint_dir / LAST_CHECKPOINT)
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


def open_run(config: TrainConfig, run_type: type[RunT]) -> RunT:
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
            saved_preset = checkpoint["config"].get("preset", "none")
            hint = (
                f"; the run started from preset {saved_preset!r}, so add --preset {saved_preset}"
                if saved_preset != config.preset
                else ""
            )
            raise CheckpointError(
                f"{checkpoint['path']} was trained on another env; a resume must not change "
                + ", ".join(f"{key} ({old!r} -> {new!r})" for key, (old, new) in changed.items())
                + hint
            )
        warn_preset_switch(checkpoint["config"], config)
    env_args = dict(
        env_kwargs=env_kwargs,
        device=device,
        sim_backend=config.sim_backend,
        vectorization=config.vectorization,
        max_episode_steps=config.max_episode_steps,
    )
    envs = make_vector_env(config.env_id, config.num_envs, **env_args)
    # Evaluations score as `hybrid_agents.evaluate` does: every failure ends the episode.
    env_args["env_kwargs"] = scoring_env_kwargs(env_kwargs)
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
    run = run_type(
        config=config, device=device, run_dir=run_dir, envs=envs, eval_envs=eval_envs,
        agent=agent, spaces=spaces, checkpoint=checkpoint,
    )  # fmt: skip
    if checkpoint is not None:
        try:
            run.restore(checkpoint)
        except Exception:
            run.close()
            raise
    return run


def start_logging(run: Run) -> None:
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


# -- the parts of a loop ------------------------------------------------------------------------


def evaluate(run: Run) -> dict[str, float]:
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
        run.save(run.checkpoint_dir / BEST_CHECKPOINT)
    # Evaluation time, so that training throughput can be told apart from it.
    metrics["time/eval_seconds"] = time.perf_counter() - started
    run.logger.log(counters["env_steps"], metrics)
    plots.plot_run(run.run_dir)  # after logging: the plots read this evaluation from the CSV
    return metrics


@dataclass
class Window:
    """What a loop gathers between two log lines."""

    started: float = field(default_factory=time.perf_counter)
    steps: int = 0
    updates: int = 0
    episodes: list[Any] = field(default_factory=list)
    losses: dict[str, list[float]] = field(default_factory=dict)
    env_seconds: float = 0.0
    """Wall time spent in the training envs' steps (the simulator, its checks and rewards)."""
    update_seconds: float = 0.0
    """Wall time spent in gradient updates (sampling, normalising and the algorithm's update)."""


def log_window(run: Run, window: Window, extra: dict[str, float] | None = None) -> None:
    """Speed, counters, `extra` (the replay buffer's size), episode and loss means."""
    elapsed = time.perf_counter() - window.started
    metrics = {
        "time/env_steps_per_s": window.steps / elapsed,
        "time/updates_per_s": window.updates / elapsed,
        # Where the window's wall time went; the rest is acting, the replay buffer, logging
        # and the periodic evaluations and checkpoints.
        "time/env_fraction": window.env_seconds / elapsed,
        "time/update_fraction": window.update_seconds / elapsed,
        "train/episodes": run.counters["episodes"],
        "train/updates": run.counters["updates"],
        **(extra or {}),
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


def periodic_work(
    run: Run, window: Window, before: int, extra: dict[str, float] | None = None
) -> Window:
    """What the loops do after stepping the envs from env step `before`: log the window, then
    evaluate, then checkpoint, each when its interval was crossed (no evaluation at the last
    step: the run's end evaluates). Returns the window to go on filling (a fresh one after a
    log)."""
    config, now = run.config, run.counters["env_steps"]
    if crossed(before, now, config.log_interval):
        log_window(run, window, extra)
        window = Window()
    if crossed(before, now, config.eval_interval) and now < config.total_env_steps:
        run.last_eval = evaluate(run)
    if crossed(before, now, config.checkpoint_interval):
        run.save(run.checkpoint_dir / LAST_CHECKPOINT)
    return window


def crossed(before: int, after: int, interval: int) -> bool:
    """Whether the steps from `before` to `after` passed a multiple of `interval`."""
    return interval > 0 and after // interval > before // interval


# -- progress and interrupts --------------------------------------------------------------------


def progress_bar(config: TrainConfig, initial: int):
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


def show_progress(
    progress, num_envs: int, counters: dict, episodes: list, recent_success: deque
) -> None:
    progress.update(num_envs)
    if episodes:
        postfix = {"episodes": counters["episodes"], "return": f"{episodes[-1].episode_return:.2f}"}
        if recent_success:
            postfix["success"] = f"{sum(recent_success) / len(recent_success):.2f}"
        progress.set_postfix(postfix, refresh=False)


class Interrupted(Exception):
    """SIGINT or SIGTERM arrived during training."""


@contextmanager
def interrupts_as_exceptions() -> Iterator[None]:
    """Turn SIGINT and SIGTERM into `Interrupted` while training (main thread only)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def handler(signum, _frame):
        raise Interrupted(signal.Signals(signum).name)

    previous = {sig: signal.signal(sig, handler) for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield
    finally:
        for sig, old in previous.items():
            signal.signal(sig, old)
