"""One trial of a grid: an ordinary training run folder, then the final evaluation on each split.

A trial's folder is `{out}/trials/{trial_id}/`: `run/` is the training run (metrics CSV,
TensorBoard, checkpoints; it resumes from `run/checkpoints/last.pt`), `result.json` is written
atomically once the final evaluations are done. A trial with a `result.json` is finished and is
never rerun, so rerunning an experiment resumes an interrupted sweep.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from hybrid_agents.experiments.grids import Budget, Experiment

RESULT_NAME = "result.json"


class ExperimentError(ValueError):
    """A grid or an option that cannot run; raised before anything starts."""


@dataclass(frozen=True)
class Trial:
    """What one trial trains and evaluates (picklable: Ray ships it to a worker)."""

    algorithm: str
    env_id: str
    robot: str | None
    seed: int
    profile: str
    budget: Budget
    splits: tuple[str | None, ...]
    train_overrides: dict
    out: str
    threads: int = 1

    @property
    def trial_id(self) -> str:
        task = self.env_id.split(":")[-1].removeprefix("Hybrid").split("-v")[0]
        name = f"{self.algorithm}__{task}__{self.robot or 'none'}__seed{self.seed}"
        name += f"__{self.profile}{_steps_label(self.budget.total_env_steps)}"
        if self.train_overrides:
            text = json.dumps(self.train_overrides, sort_keys=True)
            name += "__" + hashlib.sha1(text.encode()).hexdigest()[:8]
        # A task trained from a preset (hybrid_agents.training.presets) is named by it, so
        # trials of other settings (an older preset, the class defaults) are not taken for it.
        from hybrid_agents.training.presets import preset_fields

        preset = preset_fields(self.env_id)
        if self.train_overrides.get("preset", "task") == "task" and preset:
            text = json.dumps(preset, sort_keys=True)
            name += "__preset" + hashlib.sha1(text.encode()).hexdigest()[:6]
        return name

    @property
    def folder(self) -> Path:
        return Path(self.out) / "trials" / self.trial_id

    @property
    def run_dir(self) -> Path:
        return self.folder / "run"

    @property
    def result_path(self) -> Path:
        return self.folder / RESULT_NAME

    def done(self) -> bool:
        """Trained and evaluated on every split this grid asks for (another grid sharing the
        trial may have evaluated fewer)."""
        return not self.missing_splits()

    def missing_splits(self) -> list[str | None]:
        if not self.result_path.exists():
            return list(self.splits)
        evaluated = json.loads(self.result_path.read_text())["evaluations"]
        return [s for s in self.splits if (s or "default") not in evaluated]

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> Trial:
        data = dict(data)
        data["budget"] = Budget(**data["budget"])
        data["splits"] = tuple(data["splits"])
        return cls(**data)


def _steps_label(steps: int) -> str:
    for unit, size in (("M", 1_000_000), ("k", 1_000)):
        if steps >= size and steps % size == 0:
            return f"{steps // size}{unit}"
    return str(steps)


def expand(
    experiment: Experiment, profile: str, budget: Budget, out: str | Path, threads: int = 1
) -> list[Trial]:
    """Every trial of the grid, in a stable order (seed-major, so early seeds finish first)."""
    return [
        Trial(
            algorithm=algorithm,
            env_id=task,
            robot=arm,
            seed=seed,
            profile=profile,
            budget=budget,
            splits=experiment.splits,
            train_overrides=experiment.train_overrides,
            out=str(out),
            threads=threads,
        )  # fmt: skip
        for seed in experiment.seeds
        for task in experiment.tasks
        for arm in experiment.arms
        for algorithm in experiment.algorithms
    ]


def train_config(trial: Trial):
    """The TrainConfig of a trial's run: the task's defaults (hybrid_agents.training.presets),
    the budget, then the overrides (their env_kwargs merged over the task's)."""
    from hybrid_agents.training.presets import task_defaults

    overrides = dict(trial.train_overrides)
    algo_fields = dict(overrides.pop("algo", {}))
    if "hidden_sizes" in algo_fields:  # a JSON list
        algo_fields["hidden_sizes"] = tuple(algo_fields["hidden_sizes"])
    needs_split = any(split is not None for split in trial.splits)
    b = trial.budget
    return task_defaults(
        trial.env_id, robot=trial.robot, object_split="train" if needs_split else None,
        algorithm=trial.algorithm, seed=trial.seed, total_env_steps=b.total_env_steps,
        run_dir=str(trial.run_dir), eval_interval=b.eval_interval, eval_episodes=b.eval_episodes,
        checkpoint_interval=b.eval_interval, progress_bar=False, torch_threads=trial.threads,
        **overrides, algo=algo_fields,
    )  # fmt: skip


def validate(trials: list[Trial]) -> None:
    """Refuse a grid naming an unknown algorithm, task, arm or split, or a bad number."""
    from hybrid_agents.algorithms import ALGORITHMS
    from hybrid_agents.envs.vector import UnknownEnvError, ensure_registered, env_accepts_kwarg
    from hybrid_agents.training.validation import validate_train_config
    from maniskill_hybrid.objects.catalog import SPLITS
    from maniskill_hybrid.robots import resolve_robot

    for trial in trials:
        if trial.algorithm not in ALGORITHMS:
            raise ExperimentError(
                f"unknown algorithm {trial.algorithm!r} in the grid; known algorithms: "
                f"{', '.join(sorted(ALGORITHMS))}"
            )
        try:
            ensure_registered(trial.env_id)
        except UnknownEnvError as err:
            raise ExperimentError(f"unknown task in the grid: {err}") from None
        if trial.robot is not None and not env_accepts_kwarg(trial.env_id, "robot_uids"):
            raise ExperimentError(
                f"{trial.env_id} takes no robot, but the grid names arm {trial.robot!r}; "
                "use --arms none"
            )
        if any(s is not None for s in trial.splits) and not env_accepts_kwarg(
            trial.env_id, "object_split"
        ):
            raise ExperimentError(
                f"{trial.env_id} has no object splits, but the grid evaluates "
                f"{list(trial.splits)}; use --splits none"
            )
        if trial.robot is not None:
            try:
                resolve_robot(trial.robot)
            except ValueError as err:
                raise ExperimentError(f"unknown arm in the grid: {err}") from None
        for split in trial.splits:
            if split is not None and split not in SPLITS:
                raise ExperimentError(
                    f"unknown object split {split!r} in the grid; allowed: {', '.join(SPLITS)}"
                )
        try:
            validate_train_config(train_config(trial))
        except (TypeError, ValueError) as err:
            raise ExperimentError(f"trial {trial.trial_id}: {err}") from None


def run_trial(trial: Trial) -> dict[str, Any]:
    """Train (or resume) the trial's run, evaluate its last checkpoint on every split, and
    write result.json. A finished trial returns its result without running anything."""
    missing = trial.missing_splits()
    if not missing:
        return json.loads(trial.result_path.read_text())
    import torch

    from hybrid_agents.evaluate import EvaluateConfig, run_evaluation
    from hybrid_agents.training.checkpoint import atomic_write_text
    from hybrid_agents.training.off_policy import train

    torch.set_num_threads(trial.threads)
    started = time.time()
    if trial.result_path.exists():  # trained and evaluated by a grid with fewer splits
        result = json.loads(trial.result_path.read_text())
    else:
        summary = train(train_config(trial))
        if summary["interrupted"]:
            raise RuntimeError(f"trial {trial.trial_id} was interrupted at {summary['env_steps']}")
        result = {
            "trial_id": trial.trial_id, "algorithm": trial.algorithm, "env_id": trial.env_id,
            "robot": trial.robot, "seed": trial.seed, "profile": trial.profile,
            "env_steps": summary["env_steps"], "train_wall_s": time.time() - started,
            "evaluations": {},
        }  # fmt: skip
    evaluations, evaluation_started = result["evaluations"], time.time()
    for split in missing:
        report = run_evaluation(
            EvaluateConfig(
                checkpoint=str(trial.run_dir / "checkpoints" / "last.pt"),
                num_trials=trial.budget.final_trials, object_split=split,
            )
        )  # fmt: skip
        evaluations[split or "default"] = {
            "success_rate": report["success_rate"],
            "mean_return": report["mean_return"],
            "returns": [episode["return"] for episode in report["episodes"]],
            "bias": report["bias"],
            "funnel": report["funnel"],
            "success_by_category": report["success_by_category"],
            "report": report["output"],
        }
    result["evaluation_wall_s"] = result.get("evaluation_wall_s", 0.0) + (
        time.time() - evaluation_started
    )
    atomic_write_text(trial.result_path, json.dumps(result, indent=2) + "\n")
    return result
