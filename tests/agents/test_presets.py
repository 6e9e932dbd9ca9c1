"""Per-task training defaults: what the trainer starts from for each task, and how flags win."""

from __future__ import annotations

import dataclasses
import json
import shlex
import shutil
from pathlib import Path

import pytest

from hybrid_agents import evaluate
from hybrid_agents.envs.vector import scoring_env_kwargs
from hybrid_agents.experiments.grids import PROFILES
from hybrid_agents.experiments.trials import Trial, train_config
from hybrid_agents.training.config import TrainConfig
from hybrid_agents.training.presets import config_from_cli, task_defaults

# The command of the Pick runs in docs/benchmarks.md ("Half an update per env step", contacts
# penalised, "Extended exploratory runs", "A saturation penalty on the mode head"), every
# setting spelled out: the preset must reproduce it.
MEASURED_PICK = (
    "--env-id HybridPick-v1 --robot uf850 --object-split train --total-env-steps 500000 "
    "--replay-ratio 0.5 --eval-interval 25000 --eval-episodes 20 --checkpoint-interval 25000 "
    "--algo.critic-layer-norm --algo.mode-hold-steps 10 --algo.discrete-epsilon 0.1 "
    "--hold-extension-flag stage_attached --algo.hold-extension-steps 50 "
    "--algo.logit-saturation-penalty 1 "
    "--algo.actor-lr 3e-4 --algo.critic-lr 3e-4 --env-kwargs "
    """'{"reward_form": "level", "reward_weights": {"approach": 1, "transport": 2, "jerk": 5}, """
    """"terminate_on": ["joint_limit", "object_out_of_workspace"]}'"""
)


def without_preset_tag(config: TrainConfig) -> dict:
    data = dataclasses.replace(config, preset="none").to_dict()
    data["env_kwargs"] = json.loads(data["env_kwargs"])
    return data


# The Put runs of docs/benchmarks.md ("The drop penalty with the falling noise"): Pick's command with
# the success and drop weights set, every reward weight spelled out (the dict replaces the
# preset's), and the wide noise falling to the narrow one.
MEASURED_PUT = MEASURED_PICK.replace('"jerk": 5}', '"jerk": 5, "success": 150, "drop": 20}') + (
    " --algo.exploration-noise 0.3 --algo.exploration-noise-correlation 0.9"
    " --algo.exploration-noise-end 0.1 --algo.exploration-noise-decay-updates 100000"
)
assert MEASURED_PUT != MEASURED_PICK

# Move keeps the command above; Pick adds the wide correlated noise of "Pick on the AVX-512
# machine" (docs/benchmarks.md), which took the seeds that froze there to 95% and 100%.
MEASURED_MOVE = MEASURED_PICK
MEASURED_PICK_WIDE = (
    f"{MEASURED_PICK} --algo.exploration-noise 0.3 --algo.exploration-noise-correlation 0.9"
)


@pytest.mark.parametrize(
    ("env_id", "measured"),
    [
        ("HybridPick-v1", MEASURED_PICK_WIDE),
        ("HybridMove-v1", MEASURED_MOVE),
        ("HybridPut-v1", MEASURED_PUT),
    ],
)
def test_multi_stage_preset_is_the_measured_command(env_id: str, measured: str) -> None:
    preset = config_from_cli(["--env-id", env_id, "--robot", "uf850", "--object-split", "train"])
    spelled_out = config_from_cli([*shlex.split(measured), "--preset", "none"])
    assert preset.preset == "task" and spelled_out.preset == "none"
    assert without_preset_tag(preset) == {
        **without_preset_tag(spelled_out),
        "env_id": env_id,
    }


def test_reach_and_toy_envs_keep_the_class_defaults() -> None:
    assert without_preset_tag(config_from_cli([])) == without_preset_tag(TrainConfig())
    toy = config_from_cli(["--env-id", "HybridToyReach-v0"])
    assert without_preset_tag(toy) == without_preset_tag(TrainConfig(env_id="HybridToyReach-v0"))


def test_flags_override_the_preset_field_by_field() -> None:
    config = config_from_cli(
        ["--env-id", "HybridPick-v1", "--replay-ratio", "1", "--algo.actor-lr", "1e-3"]
    )
    assert config.replay_ratio == 1.0 and config.algo.actor_lr == 1e-3
    assert config.algo.critic_lr == 3e-4 and config.algo.critic_layer_norm  # still the preset's
    assert config.total_env_steps == 500_000


def test_env_kwargs_are_merged_over_the_preset_key_by_key() -> None:
    config = config_from_cli(
        [
            "--env-id",
            "HybridPick-v1",
            "--env-kwargs",
            '{"action_space_format": "tuple", "reward_form": "paper"}',
        ]
    )
    kwargs = json.loads(config.env_kwargs)
    assert kwargs["action_space_format"] == "tuple" and kwargs["reward_form"] == "paper"
    assert kwargs["terminate_on"] == ["joint_limit", "object_out_of_workspace"]


def test_preset_none_gives_the_class_defaults_for_pick() -> None:
    config = config_from_cli(["--env-id", "HybridPick-v1", "--preset", "none"])
    assert config == TrainConfig(env_id="HybridPick-v1")


def test_the_pybullet_twin_gets_its_tasks_preset() -> None:
    twin = task_defaults("pybullet/HybridPick-v1")
    assert twin.replay_ratio == 0.5 and "terminate_on" in json.loads(twin.env_kwargs)


def test_experiment_trials_start_from_the_task_preset(tmp_path: Path) -> None:
    trial = Trial(
        algorithm="hybrid_td3", env_id="HybridPut-v1", robot="uf850", seed=3, profile="smoke",
        budget=PROFILES["smoke"], splits=("train", "unseen"),
        train_overrides={"batch_size": 128, "algo": {"actor_lr": 1e-4}},
        out=str(tmp_path), threads=1,
    )  # fmt: skip
    config = train_config(trial)
    assert config.replay_ratio == 0.5 and config.algo.critic_layer_norm
    assert config.batch_size == 128 and config.algo.actor_lr == 1e-4
    assert config.total_env_steps == PROFILES["smoke"].total_env_steps


@pytest.mark.parametrize(("scoring", "kept"), [("paper", False), ("training", True)])
def test_evaluation_scores_every_failure_as_the_paper_unless_told(
    trained_run: Path, monkeypatch: pytest.MonkeyPatch, scoring: str, kept: bool
) -> None:
    """A run trained with some failures only penalised is evaluated with them terminating."""
    real_load = evaluate.load_checkpoint

    def trained_with_terminate_on(path, map_location):
        checkpoint = real_load(path, map_location)
        kwargs = {"terminate_on": ["joint_limit"], "max_steps": 20}
        checkpoint["config"]["env_kwargs"] = json.dumps(kwargs)
        return checkpoint

    built: dict = {}

    def capture(env_id, num_envs, env_kwargs, **_):
        built.update(env_kwargs)
        raise RuntimeError("built")

    monkeypatch.setattr(evaluate, "load_checkpoint", trained_with_terminate_on)
    monkeypatch.setattr(evaluate, "make_vector_env", capture)
    args = evaluate.EvaluateConfig(checkpoint=str(trained_run), scoring=scoring)
    with pytest.raises(RuntimeError, match="built"):
        evaluate.run_evaluation(args)
    assert ("terminate_on" in built) is kept and built["max_steps"] == 20


def test_scoring_kwargs_drop_only_terminate_on() -> None:
    kwargs = {"terminate_on": ["joint_limit"], "reward_form": "level"}
    assert scoring_env_kwargs(kwargs) == {"reward_form": "level"}
    assert kwargs["terminate_on"] == ["joint_limit"]  # the input is not changed


def test_a_resume_from_another_preset_names_the_settings_it_changes() -> None:
    from hybrid_agents.training.run import warn_preset_switch

    saved = TrainConfig(env_id="HybridPick-v1").to_dict()
    del saved["preset"]  # a config.json written before presets existed
    with pytest.warns(UserWarning, match="replay_ratio.*algo.actor_lr.*add --preset none"):
        warn_preset_switch(json.loads(json.dumps(saved)), task_defaults("HybridPick-v1"))


def test_experiment_trials_of_a_preset_task_are_named_by_it(tmp_path: Path) -> None:
    def trial(env_id: str, overrides: dict) -> Trial:
        return Trial(
            algorithm="hybrid_td3", env_id=env_id, robot="uf850", seed=1, profile="smoke",
            budget=PROFILES["smoke"], splits=("train",), train_overrides=overrides,
            out=str(tmp_path),
        )  # fmt: skip

    assert "__preset" in trial("HybridPick-v1", {}).trial_id
    assert "__preset" not in trial("HybridPick-v1", {"preset": "none"}).trial_id
    assert "__preset" not in trial("HybridReach-v1", {}).trial_id


def test_evaluate_refuses_a_terminate_on_it_would_drop(trained_run: Path) -> None:
    args = evaluate.EvaluateConfig(
        checkpoint=str(trained_run), env_kwargs='{"terminate_on": ["joint_limit"]}'
    )
    with pytest.raises(ValueError, match="add --scoring training"):
        evaluate.run_evaluation(args)


def test_the_training_rule_writes_a_report_of_its_own_name(
    trained_run: Path, tmp_path: Path
) -> None:
    run = tmp_path / "run"
    shutil.copytree(trained_run, run)
    paper = evaluate.run_evaluation(evaluate.EvaluateConfig(checkpoint=str(run), num_trials=2))
    training = evaluate.run_evaluation(
        evaluate.EvaluateConfig(checkpoint=str(run), num_trials=2, scoring="training")
    )
    assert Path(training["output"]).name.endswith("__scoring-training.json")
    assert Path(paper["output"]).exists() and paper["output"] != training["output"]
    assert json.loads(Path(training["output"]).read_text())["scoring"] == "training"
