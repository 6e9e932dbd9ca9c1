"""Per-task training defaults: the settings each task was measured to learn with.

`TrainConfig()`'s own defaults are the ones Reach and the toy envs learn with (one update per
env step, learning rates 1e-3). Pick, Move and Put learn with others (docs/benchmarks.md,
"Multi-stage tasks"): half an update per env step, learning rates 3e-4, LayerNorm critics,
exploratory modes held for 1..10 steps (1..50 more once an exploratory suction-on attaches),
the mode head kept out of saturation (`logit_saturation_penalty`), for Pick a wider, correlated
continuous exploration noise (for Put falling to the narrow one),
the level reward form (for Put with a larger success bonus and a charge on high let-gos), and contacts penalised instead of ending the episode (ending it made a
crash the cheapest early return, the "crash attractor").

`task_defaults(env_id)` is the config the trainer starts from for an env id (`--preset task`,
the default); every flag given on the command line overrides its field, and `--env-kwargs` is
merged key by key over the preset's env kwargs. `--preset none` starts from `TrainConfig()`.
The PyBullet twins (``pybullet/Hybrid*-v1``, not measured there) and ``module:Hybrid*-v1`` ids
get their task's preset too.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
from typing import Any, TypeVar, get_args

from hybrid_agents.algorithms.common import AlgorithmConfig
from hybrid_agents.envs.vector import build_env_kwargs
from hybrid_agents.training.config import Preset, TrainConfig

MULTI_STAGE: dict[str, Any] = {
    "total_env_steps": 500_000,
    "replay_ratio": 0.5,
    "eval_interval": 25_000,
    "eval_episodes": 20,
    "checkpoint_interval": 25_000,
    "hold_extension_flag": "stage_attached",
    "env_kwargs": {
        "reward_form": "level",
        "reward_weights": {"approach": 1, "transport": 2, "jerk": 5},
        "terminate_on": ["joint_limit", "object_out_of_workspace"],
    },
    "algo": {
        "actor_lr": 3e-4,
        "critic_lr": 3e-4,
        "critic_layer_norm": True,
        "mode_hold_steps": 10,
        "discrete_epsilon": 0.1,
        "hold_extension_steps": 50,
        "logit_saturation_penalty": 1.0,
    },
}
"""Move (and Pick's base): the settings of the Pick runs in docs/benchmarks.md."""

PICK: dict[str, Any] = {
    **MULTI_STAGE,
    "algo": {**MULTI_STAGE["algo"], "exploration_noise": 0.3, "exploration_noise_correlation": 0.9},
}
"""Pick: the multi-stage settings with wider, correlated continuous exploration noise (std 0.3,
AR(1) correlation 0.9). With 0.1 and independent draws the deterministic policy of some runs
stops a few centimetres short of its target and never learns the attach (0% and 41% at 500k
on seeds 1-2 of an AVX-512 machine, where the same settings gave 93-100% on four seeds of an
AVX2 one); the wide noise carries those seeds past it (docs/benchmarks.md, "Pick on the
AVX-512 machine"). Move keeps 0.1 (unmeasured with the wide noise); Put takes it falling."""

PUT: dict[str, Any] = {
    **MULTI_STAGE,
    "env_kwargs": {
        **MULTI_STAGE["env_kwargs"],
        "reward_weights": {
            **MULTI_STAGE["env_kwargs"]["reward_weights"],
            "success": 150,
            "drop": 20,
        },
    },
    "algo": {
        **MULTI_STAGE["algo"],
        "exploration_noise": 0.3,
        "exploration_noise_correlation": 0.9,
        "exploration_noise_end": 0.1,
        "exploration_noise_decay_updates": 100_000,
    },
}
"""Put: Pick's settings with a larger success bonus, a charge on high let-gos and Pick's wide
noise falling to the narrow one. Put succeeds only after a release, and with the level form's
bonus (31 a success after scaling) holding the target over the goal for ever (0.3 a step, 30
discounted) was worth nearly as much, so the policy held; 150 makes it 45. The `drop` term (2.0
after scaling for a let-go 10 cm up) took policies that dropped their targets from a few
centimetres to setting them down; the wide noise finds the targets, its fall to 0.1 over the
first 100k updates leaves the release to a narrow one. 78.0% on the train split and 82.5% on
unseen over seeds 1-4 at 500k, against 64.5 / 70.5% with the bonus alone (docs/benchmarks.md,
"The drop penalty with the falling noise", "... on fresh seeds 3 and 4, 500k"); 75.25 / 80.25%
over seeds 1-4 all on one (AVX-512) machine ("The preset on the AVX-512 machine, ...")."""

TASK_PRESETS: dict[str, dict[str, Any]] = {
    "HybridPick-v1": PICK,
    "HybridMove-v1": MULTI_STAGE,
    "HybridPut-v1": PUT,
}
"""Task id (without a ``pybullet/`` prefix) -> TrainConfig fields that differ from its defaults."""

PRESETS: tuple[str, ...] = get_args(Preset)
ArgsT = TypeVar("ArgsT")


def preset_fields(env_id: str) -> dict[str, Any]:
    """The fields the task preset of `env_id` sets ({} for tasks that use the class defaults)."""
    task = env_id.split(":")[-1].removeprefix("pybullet/")  # module:Env-vN and the twins too
    return TASK_PRESETS.get(task, {})


def task_defaults(env_id: str, preset: str = "task", **fields: Any) -> TrainConfig:
    """The TrainConfig a run on `env_id` starts from (`preset` "none": the class defaults), with
    `fields` set on top.

    `env_kwargs` in `fields` (a JSON string or a dict) is merged over the preset's; `algo`
    (an AlgorithmConfig or a dict of its fields) replaces the preset's algorithm settings
    field by field when a dict, wholesale when an AlgorithmConfig.
    """
    if preset not in PRESETS:
        raise ValueError(f"preset {preset!r} is not one of {', '.join(PRESETS)}")
    chosen = preset_fields(env_id) if preset == "task" else {}
    algo = fields.pop("algo", None)
    if isinstance(algo, AlgorithmConfig):
        algo_config = algo
    else:
        algo_config = AlgorithmConfig(**{**chosen.get("algo", {}), **(algo or {})})
    env_kwargs = merge_env_kwargs(chosen.get("env_kwargs", {}), fields.pop("env_kwargs", "{}"))
    loop = {k: v for k, v in chosen.items() if k not in ("algo", "env_kwargs")}
    loop.update(fields)
    return TrainConfig(
        env_id=env_id, preset=preset, env_kwargs=env_kwargs, algo=algo_config, **loop
    )


def merge_env_kwargs(base: dict[str, Any] | str, extra: dict[str, Any] | str) -> str:
    """JSON of `base` with the keys of `extra` put over it (either may be a JSON string)."""
    return json.dumps({**build_env_kwargs(None, None, base), **build_env_kwargs(None, None, extra)})


def config_from_cli(argv: list[str] | None = None) -> TrainConfig:
    """Parse a trainer command line over the defaults of its --env-id and --preset.

    Two passes: --env-id and --preset are read first, so that tyro's defaults (and `--help`)
    are the task's; then the flags given override those defaults, `--env-kwargs` key by key.
    """
    import sys

    import tyro

    argv = sys.argv[1:] if argv is None else argv
    env_id, preset = peek_env_and_preset(argv)
    default = task_defaults(env_id, preset)
    config = tyro.cli(TrainConfig, default=default, args=argv)
    if config.env_id != env_id or config.preset != preset:
        raise ValueError(
            f"could not read --env-id and --preset before parsing (read {env_id!r}, {preset!r}; "
            f"the full parse gave {config.env_id!r}, {config.preset!r}); write them as "
            "--env-id ID --preset NAME"
        )
    return dataclasses.replace(
        config, env_kwargs=merge_env_kwargs(default.env_kwargs, config.env_kwargs)
    )


def peek_env_and_preset(argv: list[str], default_env: str = TrainConfig.env_id) -> tuple[str, str]:
    """The --env-id and --preset of a command line, read before tyro builds the defaults."""
    parser = argparse.ArgumentParser(add_help=False, allow_abbrev=False)
    parser.add_argument("--env-id", "--env_id", default=default_env)
    parser.add_argument("--preset", default="task")
    known, _ = parser.parse_known_args(argv)
    if known.preset not in PRESETS:
        raise ValueError(f"--preset {known.preset!r} is not one of {', '.join(PRESETS)}")
    return known.env_id, known.preset


def benchmark_cli(cls: type[ArgsT]) -> ArgsT:
    """tyro.cli of a benchmark script's Args (fields env_id, preset, algo) over the defaults of
    the --env-id and --preset it is given, so its `--help` and runs use the task's settings."""
    import sys

    import tyro

    try:
        env_id, preset = peek_env_and_preset(sys.argv[1:], cls.env_id)
    except ValueError as err:
        raise SystemExit(f"error: {err}") from None
    default = cls(env_id=env_id, preset=preset, algo=task_defaults(env_id, preset).algo)
    return tyro.cli(cls, default=default)
