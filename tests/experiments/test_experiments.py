"""The experiment runner: grids refused before anything starts, a tiny grid through Ray, the report."""

from __future__ import annotations

import csv
import json
import math

import pytest

from hybrid_agents.experiments.__main__ import ExperimentArgs, build, main
from hybrid_agents.experiments.grids import EXPERIMENTS, PAPER_TABLE1, PROFILES
from hybrid_agents.experiments.report import success_table
from hybrid_agents.experiments.trials import ExperimentError

TOY = ["--tasks", "HybridToyReach-v0", "--arms", "none", "--splits", "none"]
TINY = '{"learning_starts": 100, "batch_size": 32, "log_interval": 100, "algo": {"hidden_sizes": [16, 16]}}'


@pytest.mark.parametrize(
    "argv, words",
    [
        (["tabel1"], ["tabel1", "table1", "bias"]),
        (["table1", "--profile", "huge"], ["huge", "paper", "cpu"]),
        (["bias", "--algorithms", "hybrid_td4"], ["hybrid_td4", "hybrid_td3", "hytqc"]),
        (["table1", "--arms", "ur6"], ["ur6", "uf850", "ur5e"]),
        (["table1", "--tasks", "HybridPik-v1"], ["HybridPik-v1"]),
        (["table1", "--splits", "test"], ["test", "train", "unseen"]),
        (["table1", *TOY[:2]], ["HybridToyReach-v0", "uf850", "--arms none"]),
        (["table1", *TOY[:4]], ["HybridToyReach-v0", "--splits none"]),
        (["table1", "--train-overrides", "{batch"], ["--train-overrides", "JSON"]),
        (["table1", "--train-overrides", '{"batch_size": 0}'], ["batch-size", "0"]),
        (["table1", "--train-overrides", '{"batch_sise": 8}'], ["batch_sise"]),
        (["table1", "--max-concurrent", "0"], ["--max-concurrent", "0"]),
        (["table1", *TOY, "--address", "127.0.0.1:9"], ["127.0.0.1:9", "cannot reach"]),
    ],
)
def test_bad_grids_are_refused_before_anything_runs(argv, words, capsys, tmp_path):
    assert main([*argv, "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    for word in words:
        assert word in err, (word, err)
    assert not (tmp_path / "trials").exists()


def test_grids_are_the_papers_and_share_trials():
    table1 = build(ExperimentArgs(name="table1", out="/x"))[1]
    assert len(table1) == 4 * 5 * 4  # tasks x arms x seeds; both splits evaluated per trial
    assert {t.splits for t in table1} == {("train", "unseen")}
    ids = [t.trial_id for t in table1]
    assert len(set(ids)) == len(ids)
    # boxplots and trajectories read the policies table1 trains: the same run folders.
    boxplots = {t.trial_id for t in build(ExperimentArgs(name="boxplots", out="/x"))[1]}
    trajectories = {t.trial_id for t in build(ExperimentArgs(name="trajectories", out="/x"))[1]}
    assert boxplots <= set(ids) and trajectories <= set(ids)
    assert PROFILES["paper"].total_env_steps == 45_000 * 100
    bias = build(ExperimentArgs(name="bias", seeds=(1,), out="/x"))[1]
    assert sorted({t.algorithm for t in bias}) == sorted(EXPERIMENTS["bias"].algorithms)


def test_table1_layout_puts_ours_beside_the_papers():
    experiment = EXPERIMENTS["table1"]
    summary = [
        {"algorithm": "hybrid_td3", "env_id": "HybridPick-v1", "robot": "kuka", "split": "unseen",
         "seeds": 2, "success_mean": 0.5, "success_std": 0.125, "return_mean": 1.0,
         "return_std": 0.0},
    ]  # fmt: skip
    table = success_table(experiment, summary)
    row = next(
        line for line in table.split("**unseen")[1].splitlines() if line.startswith("| kuka")
    )
    cells = [c.strip() for c in row.strip("|").split("|")]
    assert cells[2] == "50.00 ± 12.50 (n=2) [89.67 ± 1.89]"  # Pick column
    assert cells[1] == "- [94.00 ± 2.16]"  # Reach: no trial finished yet
    assert PAPER_TABLE1[("train", "uf850", "HybridPick-v1")] == (89.75, 4.66)


def test_a_tiny_grid_runs_on_ray_and_is_aggregated(tmp_path, capsys):
    argv = [
        "bias", *TOY, "--algorithms", "hybrid_td3", "ddpg", "--seeds", "1", "2",
        "--profile", "smoke", "--total-env-steps", "300", "--train-overrides", TINY,
        "--num-cpus", "2", "--out", str(tmp_path),
    ]  # fmt: skip
    assert main(argv) == 0
    out = capsys.readouterr().out
    assert "4/4 done" in out and "4/4 trials finished (0 before this run), 0 failed" in out
    results = []
    for trial in sorted((tmp_path / "trials").iterdir()):
        result = json.loads((trial / "result.json").read_text())
        assert result["env_steps"] == 300
        assert (trial / "run" / "checkpoints" / "last.pt").exists()
        results.append(result)
    assert len(results) == 4
    report = tmp_path / "report" / "bias"
    with open(report / "results.csv") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 4 and {r["split"] for r in rows} == {"default"}
    with open(report / "summary.csv") as f:
        summary = {r["algorithm"]: r for r in csv.DictReader(f)}
    for algorithm in ("hybrid_td3", "ddpg"):
        returns = [
            r["evaluations"]["default"]["mean_return"]
            for r in results
            if r["algorithm"] == algorithm
        ]
        assert int(summary[algorithm]["seeds"]) == 2
        assert math.isclose(float(summary[algorithm]["return_mean"]), sum(returns) / 2)
    text = (report / "report.md").read_text()
    assert (
        "4 of 4 trials finished" in text
        and "| ddpg | HybridToyReach-v0 | - | default | 2 |" in text
    )
    for figure in ("return_curves.png", "estimation_bias.png"):
        assert (report / figure).stat().st_size > 0 and figure in text

    # Rerunning resumes: every trial is finished, so nothing is trained and Ray is not started.
    assert main(argv) == 0
    assert "4/4 trials finished (4 before this run)" in capsys.readouterr().out


def test_dry_run_lists_trials_and_trains_nothing(tmp_path, capsys):
    assert (
        main(["table1", "--arms", "uf850", "--seeds", "1", "--dry-run", "--out", str(tmp_path)])
        == 0
    )
    lines = capsys.readouterr().out.splitlines()
    names = [
        f"pending hybrid_td3__{t}__uf850__seed1__cpu30k" for t in ("Reach", "Pick", "Move", "Put")
    ]
    # Reach trains with the class defaults; the multi-stage tasks are named by their preset.
    assert lines[0] == names[0] and len(lines) == 4
    assert all(line.startswith(name + "__preset") for line, name in zip(lines[1:], names[1:]))
    assert not (tmp_path / "trials").exists()


def test_build_refuses_with_experiment_error():
    with pytest.raises(ExperimentError, match="known: list, table1"):
        build(ExperimentArgs(name="nope"))
    with pytest.raises(ExperimentError, match="--seeds is empty"):
        build(ExperimentArgs(name="table1", seeds=()))


def test_a_trial_shared_by_grids_is_finished_only_on_every_split_asked(tmp_path):
    """boxplots evaluates the train split of a trial table1 also evaluates on unseen: a result
    with only the train split finishes the first grid's trial, not the second's."""
    (table1_trial,) = build(ExperimentArgs(name="table1", arms=("uf850",), seeds=(1,),
                                           tasks=("HybridPick-v1",), out=tmp_path))[1]  # fmt: skip
    (boxplots_trial,) = build(ExperimentArgs(name="boxplots", arms=("uf850",), seeds=(1,),
                                             tasks=("HybridPick-v1",), out=tmp_path))[1]  # fmt: skip
    assert table1_trial.folder == boxplots_trial.folder
    table1_trial.folder.mkdir(parents=True)
    table1_trial.result_path.write_text(json.dumps({"evaluations": {"train": {}}}))
    assert boxplots_trial.done() and not table1_trial.done()
    assert table1_trial.missing_splits() == ["unseen"]
