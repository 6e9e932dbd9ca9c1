"""Evaluate a checkpoint: `python -m hybrid_agents.evaluate --checkpoint runs/<run>`.

Runs the deterministic policy (a_d = argmax pi_d, a_c = mu(s)) for N trials (default 100,
the paper's) and writes a JSON with the success rate and its Wilson 95% interval, the mean
return and the critics' estimation bias (see hybrid_agents.training.rollouts), optionally with mp4
videos. `--object-split unseen` evaluates on the held-out objects of the robot tasks; the
split is passed to the env only when the env takes an `object_split` argument.
"""

from __future__ import annotations

import json
import math
import sys
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import tyro

from hybrid_agents.algorithms import get_algorithm
from hybrid_agents.envs.spaces import UnsupportedSpaceError
from hybrid_agents.envs.vector import (
    UnknownEnvError,
    build_env_kwargs,
    ensure_registered,
    env_accepts_kwarg,
    make_vector_env,
    scoring_env_kwargs,
)
from hybrid_agents.training.agent import restore_agent
from hybrid_agents.training.checkpoint import (
    CheckpointError,
    ResultWriteError,
    atomic_write_text,
    load_checkpoint,
)
from hybrid_agents.training.config import TrainConfig, resolve_device
from hybrid_agents.training.rollouts import evaluate_policy


@dataclass
class EvaluateConfig:
    """Evaluate a trained checkpoint over N trials."""

    checkpoint: str
    """A checkpoint file, or a run folder (uses its checkpoints/last.pt)."""
    num_trials: int = 100
    """Evaluation episodes (the paper reports 100 trials)."""
    object_split: str | None = None
    """Object split to evaluate on ("train" or "unseen"); default: the training run's. Ignored (with a warning) by envs without object_split."""
    num_envs: int = 1
    """Parallel evaluation envs."""
    seed: int = 1_000_000
    """Seed of the evaluation episodes (different from training seeds by default)."""
    device: str = "auto"
    """Torch device: auto, cpu, cuda, ..."""
    env_kwargs: str | None = None
    """Replace the training run's extra gym.make kwargs (a JSON object)."""
    env_id: str | None = None
    """Evaluate on another env with the same spaces; default: the training run's. E.g. the
    PyBullet twin of a SAPIEN task (pybullet/HybridReach-v1) for cross-simulator transfer."""
    video: bool = False
    """Record mp4 videos of the first 10 episodes (headless rgb_array rendering)."""
    video_dir: str | None = None
    """Folder of the videos; default: next to the output JSON."""
    output: str | None = None
    """Result JSON path; default {run}/eval/{checkpoint}__{split}__seed{seed}.json."""
    bias_tail_tolerance: float | None = None
    """Estimation bias tail tolerance (default: the training run's)."""
    scoring: Literal["paper", "training"] = "paper"
    """paper: every failure (contact, joint limit, object out of reach) ends the trial
    unsuccessfully, as the paper scores trials, also for runs trained with some of them only
    penalised (the env's terminate_on); training: the env terminates as it did in training."""


def _json_safe(value: Any) -> Any:
    """NaN/inf become null, so the file is strict JSON."""
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: _json_safe(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_json_safe(v) for v in value]
    return value


def _is_own_report(path: Path) -> bool:
    """An earlier result JSON of this command (the only file it may replace)."""
    try:
        report = json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, ValueError):
        return False
    return isinstance(report, dict) and {"checkpoint", "env_id", "num_episodes"} <= set(report)


def _env_tag(env_id: str, trained_id: str) -> str:
    """Part of the default output name: the evaluation env when it is not the training one."""
    return "" if env_id == trained_id else env_id.replace("/", "_") + "__"


def _validate(args: EvaluateConfig) -> None:
    for name, value in (("num-trials", args.num_trials), ("num-envs", args.num_envs)):
        if isinstance(value, bool) or not isinstance(value, int) or value < 1:
            raise ValueError(f"--{name} must be an integer >= 1, got {value!r}")
    tolerance = args.bias_tail_tolerance
    if tolerance is not None and not 0 < tolerance < 1:
        raise ValueError(f"--bias-tail-tolerance {tolerance!r} is outside the allowed range (0, 1)")


def run_evaluation(args: EvaluateConfig) -> dict[str, Any]:
    """Evaluate and write the result JSON; returns what was written."""
    _validate(args)
    checkpoint = load_checkpoint(args.checkpoint, "cpu")
    config = TrainConfig.from_dict(checkpoint["config"])
    get_algorithm(checkpoint["algorithm"])  # an unknown algorithm fails before the env is built
    device = resolve_device(args.device)
    env_id = args.env_id or config.env_id
    ensure_registered(env_id)
    env_kwargs = build_env_kwargs(
        config.robot, None, args.env_kwargs if args.env_kwargs is not None else config.env_kwargs
    )
    split = args.object_split if args.object_split is not None else config.object_split
    if split is not None:
        if env_accepts_kwarg(env_id, "object_split"):
            env_kwargs["object_split"] = split
        else:
            warnings.warn(
                f"{env_id} takes no object_split; evaluating without {split!r}", stacklevel=2
            )
            split = None
    trained_kwargs = build_env_kwargs(config.robot, config.object_split, config.env_kwargs)
    if args.scoring == "paper":
        if args.env_kwargs is not None and "terminate_on" in env_kwargs:
            raise ValueError(
                "--env-kwargs sets terminate_on, but --scoring paper (the default) ends a trial "
                "at every failure; add --scoring training to evaluate with that terminate_on"
            )
        env_kwargs = scoring_env_kwargs(env_kwargs)
        trained_kwargs = scoring_env_kwargs(trained_kwargs)  # the scoring rule is no transfer
    # Zero-shot transfer (another split, another robot) is allowed, and said so.
    transfer = {
        key: [trained_kwargs.get(key), env_kwargs.get(key)]
        for key in sorted(set(trained_kwargs) | set(env_kwargs))
        if trained_kwargs.get(key) != env_kwargs.get(key)
    }
    if env_id != config.env_id:
        transfer["env_id"] = [config.env_id, env_id]

    checkpoint_path = Path(checkpoint["path"])
    run_dir = (
        checkpoint_path.parent.parent
        if checkpoint_path.parent.name == "checkpoints"
        else checkpoint_path.parent
    )
    output = (
        Path(args.output)
        if args.output
        else run_dir
        / "eval"
        / f"{checkpoint_path.stem}__{_env_tag(env_id, config.env_id)}{split or 'default'}"
        f"__seed{args.seed}{'' if args.scoring == 'paper' else '__scoring-training'}.json"
    )
    if output.resolve() == checkpoint_path.resolve():
        raise ValueError(f"--output {output} would overwrite the checkpoint")
    if output.exists() and not _is_own_report(output):
        raise ValueError(
            f"--output {output} exists and is not an evaluation report of ours; refusing to overwrite it"
        )
    video_dir = (args.video_dir or str(output.with_suffix("")) + "_videos") if args.video else None

    env = make_vector_env(
        env_id, args.num_envs, env_kwargs, device=device, sim_backend=config.sim_backend,
        vectorization=config.vectorization, max_episode_steps=config.max_episode_steps,
        render_mode="rgb_array" if args.video else None, video_dir=video_dir,
    )  # fmt: skip
    try:
        agent = restore_agent(checkpoint, env.obs_dim, env.spec, device, args.seed)
        tolerance = (
            args.bias_tail_tolerance
            if args.bias_tail_tolerance is not None
            else config.bias_tail_tolerance
        )
        result = evaluate_policy(
            agent.algorithm,
            agent.normalizer,
            env,
            args.num_trials,
            args.seed,
            config.algo.gamma,
            tolerance,
        )
    finally:
        env.close()

    report = {
        "checkpoint": str(checkpoint_path),
        "env_id": env_id,
        "robot": config.robot,
        "object_split": split,
        "algorithm": checkpoint["algorithm"],
        "trained_env_steps": checkpoint["counters"]["env_steps"],
        "seed": args.seed,
        "gamma": config.algo.gamma,
        "bias_tail_tolerance": tolerance,
        "video_dir": video_dir,
        "scoring": args.scoring,
        "transfer": transfer,
        **result.to_dict(),
    }
    output.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_text(output, json.dumps(_json_safe(report), indent=2, allow_nan=False) + "\n")
    report["output"] = str(output)
    return report


def main(argv: list[str] | None = None) -> int:
    args = tyro.cli(EvaluateConfig, args=argv)
    try:
        report = run_evaluation(args)
    except (UnknownEnvError, UnsupportedSpaceError, CheckpointError, ValueError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    except ResultWriteError as err:
        print(f"error: {err}", file=sys.stderr)
        return 1
    rate, ci = report["success_rate"], report["success_ci95"]
    success = (
        f"success {rate:.1%} (95% CI {ci[0]:.1%}-{ci[1]:.1%})"
        if rate is not None
        else "no success signal"
    )
    bias = report["bias"]
    print(
        f"{report['env_id']} [{report['object_split'] or 'default split'}] {report['num_episodes']} trials: {success}, "
        f"return {report['mean_return']:.3f} +- {report['std_return']:.3f}, estimation bias {bias['estimation_bias']:.3f} "
        f"({int(bias['bias_pairs'])} pairs; bootstrapped {bias['estimation_bias_bootstrapped']:.3f})"
    )
    if report["transfer"]:
        changes = ", ".join(
            f"{k} {old!r} -> {new!r}" for k, (old, new) in report["transfer"].items()
        )
        print(f"zero-shot transfer: evaluated on another env than trained on ({changes})")
    by_category = report.get("success_by_category") or {}
    if by_category:
        cells = ", ".join(
            f"{name} {c['successes']}/{c['episodes']}" for name, c in by_category.items()
        )
        print(f"success per target category: {cells}")
    if report.get("funnel"):
        print("stage funnel: " + ", ".join(f"{k} {v:.0%}" for k, v in report["funnel"].items()))
    if report.get("outcomes"):
        print(
            "episodes ended by: " + ", ".join(f"{k} {v:.0%}" for k, v in report["outcomes"].items())
        )
    if report.get("mode_fractions"):
        shares = ", ".join(f"{k} {v:.0%}" for k, v in report["mode_fractions"].items())
        print(f"steps per discrete mode: {shares}")
    print(f"wrote {report['output']}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
